// The frame type every capture source (Aravis camera, dataset replay) hands to the camera library.
#pragma once

#include <opencv2/core/mat.hpp>

#include <cstdint>
#include <string>

#include "common/config/rig.pb.h"
#include "common/time.h"

namespace asparagus {

struct Frame {
  std::string camera_id;
  // The common trigger instant of this frame (same value across the rig's cameras for one
  // instant), nanoseconds.
  TimeNs trigger_stamp_ns = 0;
  // The source's frame counter (GigE Vision block id, or the dataset's frame index).
  uint64_t frame_index = 0;
  config::PixelFormat pixel_format = config::PIXEL_FORMAT_UNSPECIFIED;
  // Raw pixels as the camera sent them: CV_8UC1 for BAYER_RG8 and MONO8, CV_8UC3 in R, G, B
  // order for RGB8.
  cv::Mat raw;
};

}  // namespace asparagus
