// The track, one of the system's contracts (rt/asparagus/tracks, TrackArray.idl): tracker_node's
// live tracks after each step, for monitoring; common/contract_msgs.h converts them.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "common/geometry.h"
#include "common/harvest_target.h"
#include "common/time.h"

namespace asparagus {

// Values of Track_Constants.
enum class TrackState : uint8_t { kTentative = 0, kConfirmed = 1, kDecided = 2 };

// One Kalman track of a spear (the paper's state x, y, l).
struct Track {
  uint64_t id = 0;
  TrackState state = TrackState::kTentative;
  // The base on the ground, field and rig frames, metres, and its covariance, field axes, m^2.
  Eigen::Vector2d base_field = Eigen::Vector2d::Zero();
  Eigen::Vector2d base_rig = Eigen::Vector2d::Zero();
  Eigen::Matrix2d base_covariance_m2 = Eigen::Matrix2d::Zero();
  double stem_length_m = 0;
  double stem_length_variance_m2 = 0;
  // Frames with an associated hypothesis, and consecutive frames without one.
  int associated_frames = 0;
  int missed_frames = 0;
  Decision decision = Decision::kNone;  // once kDecided
};

// The live tracks after one step.
struct TrackArray {
  TimeNs trigger_stamp_ns = 0;
  Pose3 T_field_rig = Pose3::Identity();  // the rig's pose in the field frame at the instant
  std::vector<Track> tracks;
};

}  // namespace asparagus
