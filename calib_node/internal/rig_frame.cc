#include "calib_node/internal/rig_frame.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <string>

#include "calib_node/ground_plane.h"

namespace asparagus::calib::internal {
namespace {

// Per instant, the indices (into `points`) of the valid tracks' points with a kept observation then.
std::vector<std::vector<int>> PointsByInstant(const std::vector<Track>& tracks, size_t num_instants,
                                              std::vector<Eigen::Vector3d>* points) {
  std::vector<std::vector<int>> by_instant(num_instants);
  for (const Track& track : tracks) {
    if (!track.valid) continue;
    const int i = static_cast<int>(points->size());
    points->push_back(track.p_world);
    std::vector<bool> seen(num_instants, false);
    for (const Observation& o : track.obs) {
      if (o.kept) seen[static_cast<size_t>(o.instant)] = true;
    }
    for (size_t t = 0; t < num_instants; ++t) {
      if (seen[t]) by_instant[t].push_back(i);
    }
  }
  return by_instant;
}

GroundPlane ToPlane(const Eigen::Vector3d& n, double d) { return {-n.x() / n.z(), -n.y() / n.z(), -d / n.z()}; }

}  // namespace

Result<InstantGrounds> FitInstantGrounds(const Adjusted& adjusted, const std::vector<Track>& tracks,
                                         const config::CalibSolveOptions& options) {
  std::vector<Eigen::Vector3d> points;
  const std::vector<std::vector<int>> by_instant = PointsByInstant(tracks, adjusted.T_rig_world.size(), &points);
  InstantGrounds out;
  Eigen::Vector3d n_sum = Eigen::Vector3d::Zero();
  double d_sum = 0, residual_sq = 0;
  int residual_count = 0;
  std::vector<bool> on_ground(points.size(), false);
  size_t most_seen = 0;
  std::string failure;
  const size_t min_points = options.min_instant_ground_points();
  for (size_t t = 0; t < by_instant.size(); ++t) {
    const std::vector<int>& seen = by_instant[t];
    if (!adjusted.T_rig_world[t]) continue;
    most_seen = std::max(most_seen, seen.size());
    if (seen.size() < min_points) continue;
    std::vector<Eigen::Vector3d> p_rig;
    for (int i : seen) p_rig.push_back(*adjusted.T_rig_world[t] * points[static_cast<size_t>(i)]);
    const auto fit = FitGroundPlane(p_rig, options.ground_inlier_mm() * 1e-3,
                                    static_cast<int>(options.ground_ransac_iterations()));
    if (!fit.ok()) {
      failure = fit.reason();
      continue;
    }
    if (fit.value().inliers.size() < min_points) {
      failure = "ground plane: at most " + std::to_string(fit.value().inliers.size()) + " of " +
                std::to_string(seen.size()) + " points of one instant on a plane (need " +
                std::to_string(min_points) + ")";
      continue;
    }
    const GroundPlane& g = fit.value().plane;
    for (int k : fit.value().inliers) {
      on_ground[static_cast<size_t>(seen[static_cast<size_t>(k)])] = true;
      residual_sq += std::pow(PlaneDistance(g, p_rig[static_cast<size_t>(k)]), 2);
      ++residual_count;
    }
    const Eigen::Vector3d n = Eigen::Vector3d(-g.a, -g.b, 1).normalized();
    n_sum += n;
    d_sum += -g.c * n.z();  // n . p + d = 0
    out.instants.push_back(static_cast<int>(t));
  }
  if (out.instants.empty()) {
    if (failure.empty()) {
      failure = "ground plane: only " + std::to_string(most_seen) + " triangulated points at the best-seen instant (need " +
                std::to_string(min_points) + ")";
    }
    return Result<InstantGrounds>::Failure(failure);
  }
  out.ground_points = static_cast<int>(std::count(on_ground.begin(), on_ground.end(), true));
  out.plane_residual_mm = std::sqrt(residual_sq / residual_count) * 1e3;
  out.normal = n_sum.normalized();
  out.d = d_sum / n_sum.norm();  // the mean plane, rescaled to a unit normal
  out.plane = ToPlane(out.normal, out.d);
  return out;
}

OutputFrame DeriveOutputFrame(const Adjusted& adjusted, const InstantGrounds& grounds, bool full,
                              const Eigen::Vector2d& centroid_xy_m, const config::CalibSolveOptions& options) {
  OutputFrame out;
  const auto T_rig_world = [&](int t) -> const Pose3& { return *adjusted.T_rig_world[static_cast<size_t>(t)]; };
  const Pose3 T_world_first = T_rig_world(grounds.instants.front()).inverse();
  const Pose3 T_world_last = T_rig_world(grounds.instants.back()).inverse();
  const Eigen::Vector3d travel_world = T_world_last.translation() - T_world_first.translation();
  out.travel_m = travel_world.norm();
  if (!full) return out;
  Eigen::Vector3d travel_s = Eigen::Vector3d::Zero();
  for (int t : grounds.instants) travel_s += T_rig_world(t).linear() * travel_world;
  travel_s /= static_cast<double>(grounds.instants.size());
  const Pose3 T_g_s = GroundAlignment(grounds.plane.a, grounds.plane.b, grounds.plane.c);
  Pose3 T_yaw = Pose3::Identity();
  const Eigen::Vector3d travel_g = T_g_s.linear() * travel_s;
  if (travel_g.head<2>().norm() >= options.min_heading_travel_m()) {
    T_yaw.linear() = Eigen::AngleAxisd(-std::atan2(travel_g.y(), travel_g.x()), Eigen::Vector3d::UnitZ()).toRotationMatrix();
  }
  out.T_out_s = T_yaw * T_g_s;
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
  for (const Pose3& T_cam_s : adjusted.T_cam_rig) centroid += (out.T_out_s * T_cam_s.inverse()).translation().head<2>();
  centroid /= static_cast<double>(adjusted.T_cam_rig.size());
  Pose3 T_shift = Pose3::Identity();
  T_shift.translation().head<2>() = centroid_xy_m - centroid;
  out.T_out_s = T_shift * out.T_out_s;
  return out;
}

Solution Express(const Adjusted& adjusted, const InstantGrounds& grounds, const OutputFrame& frame,
                 const Reprojection& reprojection, const std::vector<std::string>& camera_ids, int points_used) {
  Solution solution;
  solution.quality.points_used = points_used;
  solution.quality.reprojection_rms_px = reprojection.TotalRmsPx();
  solution.quality.ground_points = grounds.ground_points;
  solution.quality.plane_residual_mm = grounds.plane_residual_mm;
  const Pose3& T_out_s = frame.T_out_s;
  for (size_t c = 0; c < camera_ids.size(); ++c) {
    CameraPose pose;
    pose.camera_id = camera_ids[c];
    pose.T_rig_cam = T_out_s * adjusted.T_cam_rig[c].inverse();
    pose.observations = reprojection.count[c];
    pose.reprojection_rms_px = reprojection.RmsPx(static_cast<int>(c));
    solution.cameras.push_back(pose);
  }
  const Eigen::Vector3d n_out = T_out_s.linear() * grounds.normal;
  const double d_out = grounds.d - n_out.dot(T_out_s.translation());
  solution.ground_plane = ToPlane(n_out, d_out);
  solution.posed_instants = grounds.instants;
  for (int t : grounds.instants) solution.T_rig_world.push_back(T_out_s * *adjusted.T_rig_world[static_cast<size_t>(t)]);
  solution.travel_m = frame.travel_m;
  return solution;
}

}  // namespace asparagus::calib::internal
