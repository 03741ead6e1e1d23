// The camera library's tile as the DDS message rt/asparagus/ground_tiles carries.
#pragma once

#include "asparagus_msgs/msg/GroundTile.h"
#include "camera_node/tile.h"

namespace asparagus::camera {

asparagus_msgs::msg::GroundTile ToMsg(const Tile& tile);

}  // namespace asparagus::camera
