// Tests of a point against an arm's line: can it be the arm's base, how far off is it in the
// line's variance, where do two lines cross (HypothesisFinder's crossings and candidates).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>

#include "fusion_node/fusion_node_config.pb.h"
#include "fusion_node/fusion_types.h"
#include "fusion_node/internal/arm_fit.h"

namespace asparagus::fusion::internal {

// How much ground the unmarked lowest part of a stem based at `x` hides before the arm's near end.
inline double HiddenBase(const Arm& a, const Eigen::Vector2d& x, const config::FusionHypotheses& o) {
  const double z = a.camera_rig.z(), h = std::min(o.hidden_base_height_m(), 0.5 * z);
  return h * (x - a.camera_rig.head<2>()).norm() / (z - h);
}

// Whether `x` can be the base of the spear whose arm this is: on its line, at its near end.
inline bool OnArm(const Arm& a, const Eigen::Vector2d& x, const config::FusionHypotheses& o) {
  const Eigen::Vector2d d = x - a.centroid_m;
  const double s = d.dot(a.axis);
  return std::abs(Cross(a.axis, d)) <= o.max_line_distance_m() &&
         s >= a.near_m - o.base_before_near_m() - HiddenBase(a, x, o) && s <= a.near_m + o.base_after_near_m();
}

// Whether `x` can be the base of a spear whose arm merged into this blob behind a nearer spear
// on the same ray from the camera: on its line, anywhere along it. A blob refit to its near part
// (end_merged) has the nearer spear's line, which the farther base can lie beside (lab: 7.5 mm to over 1 cm):
// there, on the blob, within half its width of that line.
inline bool InsideArm(const Arm& a, const Eigen::Vector2d& x, const config::FusionHypotheses& o) {
  const Eigen::Vector2d d = x - a.centroid_m;
  const double s = d.dot(a.axis);
  const double across = a.end_merged ? std::max(o.max_line_distance_m(), 0.5 * a.width_m) : o.max_line_distance_m();
  return std::abs(Cross(a.axis, d)) <= across && s >= a.near_m && s <= a.far_m;
}

// Whether the rays from two cameras through their arms' far ends meet, within `tolerance`, at
// one apex. An arm cut off by the edge of sight (truncated) ends short of its apex: the other's
// ray, seen from its camera, must then land on its line at or beyond the cut. Both cut: no apex
// shows, so no (a candidate judges such a pair by its arms' solidity instead).
bool FarRaysMeet(const Arm& a, const Arm& b, double tolerance);

// Variance of the arm's line across itself at `x`: the offset at the centroid plus the
// direction's error (DirectionWithPrior) over the lever to `x`.
inline double LineVariance(const Arm& a, const Eigen::Vector2d& x, const config::FusionHypotheses& o) {
  const double s = (x - a.centroid_m).dot(a.axis);
  return o.line_offset_sigma_m() * o.line_offset_sigma_m() + s * s * a.angle_variance_rad2;
}

// The arm's line's squared distance from `x` in its own variance there (one degree of freedom).
inline double LineChi2(const Arm& a, const Eigen::Vector2d& x, const config::FusionHypotheses& o) {
  const double d = Cross(a.axis, x - a.centroid_m);
  return d * d / LineVariance(a, x, o);
}

// Whether two arms' lines cross at under the angle whose sine is `min_sin` (Intersect's test).
inline bool Parallel(const Arm& a, const Arm& b, double min_sin) { return std::abs(Cross(a.axis, b.axis)) < min_sin; }

// Where two arms' lines cross; false when they are Parallel.
inline bool Intersect(const Arm& a, const Arm& b, double min_sin, Eigen::Vector2d* x) {
  if (Parallel(a, b, min_sin)) return false;
  const double det = Cross(a.axis, b.axis);
  const double t = Cross(b.centroid_m - a.centroid_m, b.axis) / det;
  *x = a.centroid_m + t * a.axis;
  return true;
}

// Whether the tile's pixel nearest `x`, or one of its 8 neighbours, is at or above `threshold`.
bool OnBlob(const GroundTile& tile, const Eigen::Vector2d& x, int threshold);

}  // namespace asparagus::fusion::internal
