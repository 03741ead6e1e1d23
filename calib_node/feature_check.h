// The checks of a camera's features as they arrive at calib_node (rt/asparagus/calib_features),
// before they are trusted: every problem named, so that the node can drop and count the message.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "calib_node/solver.h"
#include "common/features.h"

namespace asparagus::calib {

// What a features message says of its descriptors, checked before its bytes are read.
struct DescriptorEncoding {
  std::string type;         // must be "orb"
  uint32_t bytes = 0;       // per keypoint; must be 32
  size_t keypoints = 0;
  size_t data_bytes = 0;    // must be keypoints * bytes
};

// The problem of a features message's camera and descriptors, or empty.
std::string CheckEncoding(const std::string& camera_id, const DescriptorEncoding& encoding, const RigCameras& cameras);
// The problem of one camera's features, or empty: an unknown camera, descriptors that are not one
// 32-byte ORB row per keypoint, an image size unlike the rig's, a keypoint that is not finite or
// outside the image (one NaN would poison the undistortion and the bundle adjustment).
std::string CheckFeatures(const CameraFeatures& features, const RigCameras& cameras);

}  // namespace asparagus::calib
