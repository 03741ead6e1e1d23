// Calibration-board sequences (for offline intrinsics): a chessboard held at varied poses over
// the ground patch, seen whole by every camera of the rig.
#pragma once

#include <vector>

#include "common/config/rig.pb.h"
#include "common/geometry.h"
#include "sim/render.h"

namespace asparagus::sim {

// Inner corners in the board frame (row-major: x fastest), metres, z = 0: the object points of
// cv::calibrateCamera.
std::vector<Eigen::Vector3d> BoardCorners(const Board& board);

// `count` board poses T_rig_board, face up over the patch (centre within 0.25 m x 0.2 m of the rig
// origin, 0.05-0.3 m above the ground, tilted up to 35 degrees, any rotation about its normal),
// each wholly above the ground and with every inner corner at least `margin_px` inside every camera's
// image. Deterministic in
// the seed. Throws std::runtime_error when no such pose is found (board too large for the rig).
std::vector<Pose3> BoardPoses(const config::Rig& rig, const Board& board, int count, uint64_t seed,
                              double margin_px = 20);

}  // namespace asparagus::sim
