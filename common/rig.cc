#include "common/rig.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <set>

#include "common/config.h"

namespace asparagus {

void CheckRig(const config::Rig& rig, ConfigProblems& problems) {
  std::set<std::string> ids;
  for (const config::Camera& cam : rig.camera()) {
    if (!ids.insert(cam.id()).second) problems.Add(cam, "id", "camera id '" + cam.id() + "' is used twice");
    if (cam.source_case() == config::Camera::SOURCE_NOT_SET) {
      problems.Add(cam, "", "camera '" + cam.id() + "' needs a source: aravis { ... }, dataset { ... } or recording { ... }");
    }
    if (cam.has_aravis() && !cam.aravis().has_serial() && !cam.aravis().has_address()) {
      problems.Add(cam, "aravis", "give the camera's serial or address");
    }
    const config::Quaternion& q = cam.t_rig_cam().rotation();
    const double norm = std::sqrt(q.w() * q.w() + q.x() * q.x() + q.y() * q.y() + q.z() * q.z());
    if (std::abs(norm - 1) > 1e-6) {
      problems.Add(cam.t_rig_cam(), "rotation",
                   "quaternion must have unit norm, has " + std::to_string(norm));
    }
    const config::Intrinsics& k = cam.intrinsics();
    if (k.cx_px() < 0 || k.cx_px() > cam.width_px()) {
      problems.Add(k, "cx_px", "principal point must lie inside the image width " + std::to_string(cam.width_px()));
    }
    if (k.cy_px() < 0 || k.cy_px() > cam.height_px()) {
      problems.Add(k, "cy_px", "principal point must lie inside the image height " + std::to_string(cam.height_px()));
    }
    if (cam.t_rig_cam().translation_m().z() <= 0) {
      problems.Add(cam.t_rig_cam().translation_m(), "z", "camera must be above the ground (z > 0)");
    }
  }
  const config::GroundRegion& g = rig.ground_region();
  if (g.x_min_m() >= g.x_max_m()) problems.Add(g, "x_max_m", "must be greater than x_min_m");
  if (g.y_min_m() >= g.y_max_m()) problems.Add(g, "y_max_m", "must be greater than y_min_m");
  // Tiles span the region and its margin.
  const double margin = 2 * g.tile_margin_m();
  const double cells = (g.x_max_m() - g.x_min_m() + margin) * (g.y_max_m() - g.y_min_m() + margin) /
                       (g.resolution_m_per_px() * g.resolution_m_per_px());
  if (cells > 64e6) problems.Add(g, "resolution_m_per_px", "ground tiles (region and tile margin) would exceed 64 Mpx");
  const double longest = (std::max(g.x_max_m() - g.x_min_m(), g.y_max_m() - g.y_min_m()) + margin) / g.resolution_m_per_px();
  if (longest > 65535) {
    problems.Add(g, "resolution_m_per_px",
                 "ground tile side (region and tile margin) would exceed 65535 px (tiles' footprints are 16-bit)");
  }
  const config::HarvestWindow& w = rig.harvest_window();
  if (w.min_height_m() >= w.max_height_m()) problems.Add(w, "max_height_m", "must be greater than min_height_m");
}

config::Rig LoadRig(const std::string& path) {
  return LoadConfig<config::Rig>(path, &CheckRig);
}

CameraModel ToCameraModel(const config::Camera& camera) {
  CameraModel m;
  m.width_px = static_cast<int>(camera.width_px());
  m.height_px = static_cast<int>(camera.height_px());
  const config::Intrinsics& k = camera.intrinsics();
  m.fx_px = k.fx_px();
  m.fy_px = k.fy_px();
  m.cx_px = k.cx_px();
  m.cy_px = k.cy_px();
  for (int i = 0; i < 5 && i < k.distortion_size(); ++i) m.distortion[i] = k.distortion(i);
  return m;
}

Pose3 ToPose(const config::Pose& pose) {
  const config::Quaternion& q = pose.rotation();
  Pose3 T = Pose3::Identity();
  T.linear() = Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z()).normalized().toRotationMatrix();
  T.translation() << pose.translation_m().x(), pose.translation_m().y(), pose.translation_m().z();
  return T;
}

config::Pose ToConfigPose(const Pose3& T) {
  config::Pose pose;
  const Eigen::Quaterniond q(T.linear());
  pose.mutable_rotation()->set_w(q.w());
  pose.mutable_rotation()->set_x(q.x());
  pose.mutable_rotation()->set_y(q.y());
  pose.mutable_rotation()->set_z(q.z());
  pose.mutable_translation_m()->set_x(T.translation().x());
  pose.mutable_translation_m()->set_y(T.translation().y());
  pose.mutable_translation_m()->set_z(T.translation().z());
  return pose;
}

GroundGrid ToGroundGrid(const config::GroundRegion& r) {
  GroundGrid g;
  g.origin_x_m = r.x_min_m();
  g.origin_y_m = r.y_min_m();
  g.resolution_m_per_px = r.resolution_m_per_px();
  g.width_px = static_cast<int>(std::lround((r.x_max_m() - r.x_min_m()) / r.resolution_m_per_px()));
  g.height_px = static_cast<int>(std::lround((r.y_max_m() - r.y_min_m()) / r.resolution_m_per_px()));
  return g;
}

GroundGrid ToTileGrid(const config::GroundRegion& r) {
  return ToGroundGrid(r).Grown(static_cast<int>(std::lround(r.tile_margin_m() / r.resolution_m_per_px())));
}

config::Rig PerturbedRig(const config::Rig& truth, double rotation_deg, double translation_m, uint32_t seed) {
  std::mt19937 rng(seed);
  auto random_unit = [&rng]() {
    std::normal_distribution<double> g(0, 1);
    return Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
  };
  config::Rig out = truth;
  std::vector<Eigen::Vector3d> shifts;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int i = 0; i < truth.camera_size(); ++i) {
    shifts.push_back(translation_m * random_unit());
    mean += shifts.back();
  }
  mean /= truth.camera_size();
  for (int i = 0; i < truth.camera_size(); ++i) {
    Pose3 T = ToPose(truth.camera(i).t_rig_cam());
    constexpr double kDeg = M_PI / 180;
    const Eigen::Vector3d axis_angle = rotation_deg * kDeg * random_unit();
    if (axis_angle.norm() > 0) {
      T.linear() = T.linear() * Eigen::AngleAxisd(axis_angle.norm(), axis_angle.normalized()).toRotationMatrix();
    }
    Eigen::Vector3d shift = shifts[static_cast<size_t>(i)];
    shift.head<2>() -= mean.head<2>();
    T.translation() += shift;
    *out.mutable_camera(i)->mutable_t_rig_cam() = ToConfigPose(T);
  }
  return out;
}

}  // namespace asparagus
