// Offline intrinsics: a camera's pinhole model and distortion (OpenCV k1, k2, p1, p2, k3) from
// images of a chessboard, with its RMS reprojection error.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "calib_node/calibration.h"
#include "common/config/rig.pb.h"
#include "common/geometry.h"

namespace asparagus::calib {

struct Chessboard {
  int inner_cols = 9;       // inner corners along a row
  int inner_rows = 6;       // inner corners along a column
  double square_m = 0.025;  // side of a square, metres
};

struct IntrinsicsEstimate {
  CameraModel model;
  double rms_px = 0;      // RMS reprojection error of the detected corners
  int views_used = 0;     // images in which the whole board was found
};

struct IntrinsicsOptions {
  // Estimate k3 too. Off by default: board views seldom reach the image corners, where a free k3
  // bends the model (measured on the sim's board sequence, 1024 x 768: 2.8 px at the corners with
  // k3 free against 0.8 px with k3 = 0, same views); the rig's machine-vision lenses need k1, k2.
  bool estimate_k3 = false;
};

// 8-bit grey (or BGR) images of one camera, all of the same size. Fails naming the problem:
// mixed sizes, fewer than 3 images with the board found.
Result<IntrinsicsEstimate> EstimateIntrinsics(const std::vector<cv::Mat>& images,
                                              const Chessboard& board,
                                              const IntrinsicsOptions& options = {});

// Writes the estimate into the rig's camera `camera_id` (intrinsics and image size); false when
// the rig has no such camera.
bool WriteIntrinsics(const IntrinsicsEstimate& estimate, const std::string& camera_id,
                     config::Rig* rig);

}  // namespace asparagus::calib
