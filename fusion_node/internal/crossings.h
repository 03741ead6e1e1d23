// Pairs of arms that can share a base (HypothesisFinder's second stage): where two cameras' arms
// cross with both near ends there, and window lines for an arm that crosses no arm of a camera.
#pragma once

#include <Eigen/Core>
#include <utility>
#include <vector>

#include "fusion_node/fusion_node_config.pb.h"
#include "fusion_node/fusion_types.h"

namespace asparagus::fusion::internal {

struct Crossings {
  int num_arms = 0;  // arms the table covers (every arm, window lines included)
  std::vector<std::vector<int>> by_camera;  // usable arms per camera (no window lines)
  std::vector<int> edge;  // num_arms x num_arms: index into points, -1: no crossing
  std::vector<Eigen::Vector2d> points;  // rig frame, m
  std::vector<std::pair<int, int>> windows;  // (own arm, its window line)

  int Edge(int a, int b) const { return edge[static_cast<size_t>(a) * num_arms + b]; }
  bool empty() const { return points.empty() && windows.empty(); }
};

// Every pair of usable arms of two cameras whose lines cross (at no less than
// min_crossing_angle_rad) where each can have its base (OnArm). `num_cameras`: the instant's tiles.
Crossings FindCrossings(const std::vector<Arm>& arms, int num_cameras, const config::FusionHypotheses& o);

// For each usable arm (not split, not end-merged) and each other camera none of whose arms it
// crosses at its base: that camera's window line (WindowLine), appended to `arms` and paired with
// the arm in crossings->windows; the table grows to cover them.
void AddWindowLines(const Instant& instant, const config::FusionHypotheses& o, std::vector<Arm>* arms,
                    Crossings* crossings);

}  // namespace asparagus::fusion::internal
