// Sparse image features for online calibration: what camera_node extracts at a low rate and
// sends on rt/asparagus/calib_features (idl/asparagus_msgs/msg/CalibFeatures.idl), as a library
// type; the executables convert.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "common/config/features.pb.h"
#include "common/time.h"

namespace asparagus {

struct Keypoint {
  // Position in the raw (distorted) image, pixels; the centre of the top-left pixel is (0, 0).
  float x_px = 0;
  float y_px = 0;
  float size_px = 0;
  float angle_rad = 0;
  float response = 0;
};

// One camera's features at one trigger instant.
struct CameraFeatures {
  std::string camera_id;
  TimeNs stamp_ns = 0;  // the trigger instant
  int image_width_px = 0;
  int image_height_px = 0;
  std::vector<Keypoint> keypoints;
  // keypoints.size() rows of 32 bytes (ORB), CV_8UC1.
  cv::Mat descriptors;
};

// The features of every camera that sent some for one trigger instant.
struct InstantFeatures {
  TimeNs stamp_ns = 0;
  std::vector<CameraFeatures> cameras;
};

// ORB keypoints and descriptors of a raw image (8-bit grey; a Bayer mosaic may be passed as is,
// ORB sees it as grey texture, but a demosaiced grey image gives better matches), spread over a
// grid so that every part of the image contributes. Throws std::invalid_argument for an empty or
// non-8-bit-single-channel image.
CameraFeatures ExtractFeatures(const cv::Mat& grey, const std::string& camera_id, TimeNs stamp_ns,
                               const config::CalibFeatureOptions& options);

}  // namespace asparagus
