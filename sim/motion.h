// The rig's motion over the bed and the cameras' true poses, per trigger instant.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "common/config/rig.pb.h"
#include "common/geometry.h"
#include "common/time.h"

namespace asparagus::sim {

// From time_s on, the rig's speed ramps linearly to speed_mps over MotionOptions::ramp_s.
struct SpeedChange {
  double time_s = 0;
  double speed_mps = 0;
};

// From time_s on, camera `camera` is knocked: its true pose becomes T_rig_cam * delta, delta
// rotating by rotation_deg (about the camera's x, y, z axes, applied in that order) and
// translating by translation_m (camera frame). Knocks of one camera accumulate.
struct Knock {
  int camera = 0;
  double time_s = 0;
  Eigen::Vector3d rotation_deg = Eigen::Vector3d::Zero();
  Eigen::Vector3d translation_m = Eigen::Vector3d::Zero();
};

struct MotionOptions {
  double speed_mps = 1.5;  // 0 (static rig) .. 2.5
  std::vector<SpeedChange> speed_changes;
  double ramp_s = 0.5;
  // Rig start position along the bed (field x of the rig origin at frame 0).
  double start_x_m = 0;
  // Bumps: smooth random height, pitch and roll changes of the rig (amplitudes are peaks).
  bool bumps = false;
  double bump_height_m = 0.005;
  double bump_angle_deg = 0.7;
  std::vector<Knock> knocks;
  // Each camera independently drops each frame with this probability; plus explicit drops.
  double drop_probability = 0;
  struct Drop {
    int camera = 0;
    int64_t frame_index = 0;
  };
  std::vector<Drop> drops;
  // Stamp of frame 0.
  TimeNs start_stamp_ns = 1'700'000'000 * kNsPerSecond;

  std::string Problems(int num_cameras) const;  // empty when usable
};

// One trigger instant.
struct FrameState {
  int64_t index = 0;
  TimeNs stamp_ns = 0;
  double time_s = 0;       // since frame 0
  Pose3 T_field_rig = Pose3::Identity();
  std::vector<Pose3> T_rig_cam;  // true, per camera (rig order)
  std::vector<bool> delivered;   // false: dropped
  std::optional<Pose3> T_rig_board;  // calibration-board sequences only
};

// Frames 0..num_frames-1 at the rig's trigger rate. Deterministic in (rig, options, seed). Throws
// std::invalid_argument naming the problem.
std::vector<FrameState> MakeFrames(const config::Rig& rig, const MotionOptions& options, int64_t num_frames,
                                   uint64_t seed);

// Trigger stamp of frame `index`: start + round(index * 1e9 / rate) (no accumulated rounding).
TimeNs TriggerStamp(TimeNs start_ns, double rate_hz, int64_t index);

}  // namespace asparagus::sim
