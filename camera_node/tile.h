// The library's ground tile: one camera's probability map on its part of the ground region.
// The executable converts it to asparagus_msgs::msg::GroundTile.
#pragma once

#include <opencv2/core/mat.hpp>

#include <Eigen/Core>
#include <cstdint>
#include <string>

#include "common/geometry.h"
#include "common/time.h"

namespace asparagus::camera {

struct Tile {
  std::string camera_id;
  // The frame's trigger instant and counter (Frame).
  TimeNs trigger_stamp_ns = 0;
  uint64_t frame_index = 0;
  // Version of the calibration the warp used (0: nominal from the rig config).
  uint32_t calibration_version = 0;
  // The part of the tile grid (the ground region and its tile margin) this tile covers (rig
  // frame, z = 0): pixel (u, v) is at grid.ToGround(u, v); same lattice as the region.
  GroundGrid grid;
  // Camera optical centre in the rig frame, metres (z: height above the ground).
  Eigen::Vector3d camera_position_rig = Eigen::Vector3d::Zero();
  // CV_8UC1, grid.height_px x grid.width_px; 0 = no spear, 255 = spear (camera_node/README.md);
  // 0 where the camera does not see the ground.
  cv::Mat data;
  // The pixels of `data` the camera sees.
  TileFootprint footprint;
  // The map's working threshold (level counted as spear).
  int working_threshold = 128;
};

}  // namespace asparagus::camera
