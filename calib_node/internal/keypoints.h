// Internal to asparagus_calib: keypoints as the solve uses them (where ORB found them, undistorted).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "common/features.h"
#include "common/geometry.h"

namespace asparagus::calib::internal {

// Where, in the full image, ORB found a keypoint. OpenCV's ORB scales the coordinates of a
// keypoint found on pyramid level l by 1.2^l, but the level images are resized (each from the
// previous, to round(size / 1.2^l), pixel centres aligned) so the true position differs: by
// -0.1 px at level 1 up to about +-0.7 px across the image at level 3 on a 1024 px width. The
// level shows in the keypoint's size (31 px patch times 1.2^l, common/features.cc); measured
// against sim truth (lab preset), this took the mean cross-camera residual from -0.14 px to
// 0.00 px, and the camera heights, all 0.8-2 mm low over six starts, to within 1.4 mm of both
// signs. A keypoint whose size is not of that form is taken as it is.
Eigen::Vector2d OrbPixel(const Keypoint& k, int width_px, int height_px);

// Undistorted normalised coordinates (x/z, y/z) of every keypoint.
std::vector<Eigen::Vector2d> Normalise(const CameraFeatures& f, const CameraModel& m);

// The mean of fx and fy: pixels per unit of normalised coordinates.
double FocalPx(const CameraModel& m);

}  // namespace asparagus::calib::internal
