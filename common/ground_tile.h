// The ground tile, one of the system's contracts (rt/asparagus/ground_tiles, GroundTile.idl): one
// camera's spear-probability map of one trigger instant, warped onto its part of the ground
// region. camera_node makes it, fusion_node fuses it; common/contract_msgs.h converts it.
#pragma once

#include <opencv2/core/mat.hpp>

#include <Eigen/Core>
#include <cstdint>
#include <string>

#include "common/geometry.h"
#include "common/time.h"

namespace asparagus {

struct GroundTile {
  std::string camera_id;
  // The camera trigger instant, shared by every camera of one instant, and the camera's frame
  // counter (for loss and order checks).
  TimeNs trigger_stamp_ns = 0;
  uint64_t frame_index = 0;
  // Version of the calibration the warp used (0: the nominal one of the rig config).
  uint32_t calibration_version = 0;
  // The part of the tile grid (the ground region and its tile margin) the tile covers, rig frame
  // (z = 0): pixel (u, v) is at grid.ToGround(u, v); on the region's lattice, inside it.
  GroundGrid grid;
  // The camera's optical centre, rig frame, metres (z: its height above the ground, > 0).
  Eigen::Vector3d camera_position_rig = Eigen::Vector3d::Zero();
  // CV_8UC1, grid.height_px rows x grid.width_px columns; 0 = no spear, 255 = spear
  // (camera_node/README.md); 0 where the camera does not see the ground.
  cv::Mat probability;
  // The pixels the camera sees (empty: every pixel); an arm that reaches past them is cut off.
  TileFootprint footprint;
  // The map level from which a pixel counts as spear: fusion segments the tile at it.
  uint8_t working_threshold = 128;
};

}  // namespace asparagus
