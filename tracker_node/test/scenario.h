// Test inputs for the tracker until the simulator (sim/) can drive it: a ground-truth set of
// spears in the field frame, the rig's motion over them, and per trigger instant the hypotheses
// fusion would give (seeded noise of fusion's size), odometry and, optionally, a fused ground
// image (a seeded soil texture warped to the rig's pose, with the spears' arms drawn on top).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <optional>
#include <random>
#include <vector>

#include "common/geometry.h"
#include "common/time.h"
#include "tracker_node/tracker.h"

namespace asparagus::tracker::testing {

struct SpearTruth {
  int id = 0;
  Eigen::Vector2d base_field = Eigen::Vector2d::Zero();  // m
  double height_m = 0;
};

// `count` spears from field x = x_start on, gaps uniform in [min_gap, max_gap] along x, y uniform
// in [-y_half, y_half], heights uniform in [min_height, max_height].
std::vector<SpearTruth> RandomRow(uint64_t seed, int count, double x_start_m, double min_gap_m, double max_gap_m,
                                  double y_half_m, double min_height_m, double max_height_m);

struct ScenarioOptions {
  uint64_t seed = 1;
  double frame_rate_hz = 55;
  double speed_m_s = 1.5;
  // A change of speed: from speed_m_s to speed_after_m_s, linearly over speed_ramp_s from
  // speed_change_at_s on (no change when speed_after_m_s < 0).
  double speed_after_m_s = -1;
  double speed_change_at_s = 0;
  double speed_ramp_s = 0.2;
  // Lateral sway of the rig, m amplitude, Hz.
  double sway_m = 0.004;
  double sway_hz = 0.7;
  // Rig pose at the first frame: x along the row.
  double start_x_m = 0;
  int frames = 100;
  // Ground region (rig frame) where hypotheses are produced.
  double view_x_min_m = -0.5, view_x_max_m = 0.5, view_y_min_m = -0.4, view_y_max_m = 0.4;
  // Fusion's noise: base sigma per axis, height sigma.
  double base_sigma_m = 0.0015;
  double height_sigma_m = 0.004;
  double detection_probability = 0.97;
  double clutter_per_frame = 0.5;  // Poisson mean; clutter is short-lived
  // Frames (indices) that never reach the tracker.
  std::vector<int> dropped_frames;
  // Spear id -> frames [first, first + count) without a hypothesis.
  std::map<int, std::pair<int, int>> hidden;
  bool odometry = true;
  double odometry_sigma_m_s = 0.01;
  // Render a fused ground image per frame (1 mm, the view's size) for LK ego-motion.
  bool ground_images = false;
};

struct ScenarioFrame {
  int index = 0;
  Pose3 T_field_rig = Pose3::Identity();  // truth, in the scenario's field frame
  Eigen::Vector2d velocity_rig_m_s = Eigen::Vector2d::Zero();
  StepInput input;
  std::vector<int> truth_ids;  // spear id per hypothesis, -1 for clutter
};

class Scenario {
 public:
  Scenario(const ScenarioOptions& options, std::vector<SpearTruth> spears);
  int frames() const { return options_.frames; }
  bool Dropped(int index) const;
  // Frame `index` (deterministic: every frame has its own seeded generator).
  ScenarioFrame Frame(int index) const;
  // Truth rig pose and speed along x at a frame.
  Pose3 TruePose(int index) const;
  double Speed(double t_s) const;
  const std::vector<SpearTruth>& spears() const { return spears_; }
  const ScenarioOptions& options() const { return options_; }
  GroundGrid Grid() const;

 private:
  cv::Mat RenderGround(const Pose3& T_field_rig, const std::vector<Eigen::Vector2d>& spears_rig,
                       const std::vector<double>& heights) const;
  ScenarioOptions options_;
  std::vector<SpearTruth> spears_;
  std::vector<double> x_at_frame_;
  cv::Mat texture_;  // soil over the whole run, 1 mm, field frame
  Eigen::Vector2d texture_origin_m_ = Eigen::Vector2d::Zero();
};

// A seeded soil-like texture (blurred noise, values 20..180, below the spear threshold).
cv::Mat SoilTexture(uint64_t seed, int width_px, int height_px);

}  // namespace asparagus::tracker::testing
