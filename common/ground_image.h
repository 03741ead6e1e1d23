// The fused ground image, one of the system's contracts (rt/asparagus/ground_image,
// sensor_msgs/Image mono8): the probability map of one trigger instant fused over the ground
// region. fusion_node makes it, tracker_node follows the ground's flow in it (ego-motion);
// common/contract_msgs.h converts it.
#pragma once

#include <opencv2/core/mat.hpp>

#include "common/geometry.h"
#include "common/time.h"

namespace asparagus {

struct GroundImage {
  // CV_8UC1, grid.height_px rows x grid.width_px columns; pixel (u, v) is at grid.ToGround({u, v}).
  cv::Mat image;
  // The ground rectangle the image samples, rig frame (z = 0): the rig config's ground region. Not
  // in the message: its reader takes it from its own rig config.
  GroundGrid grid;
  TimeNs trigger_stamp_ns = 0;  // the instant of the tiles fused into it
};

}  // namespace asparagus
