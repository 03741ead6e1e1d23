#include "calib_node/test/synthetic.h"

#include <cmath>

#include "common/config.h"
#include "common/rig.h"

namespace asparagus::calib::test {
namespace {
constexpr double kDeg = M_PI / 180;

Eigen::Matrix3d SmallRotation(const Eigen::Vector3d& axis_angle) {
  if (axis_angle.norm() == 0) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(axis_angle.norm(), axis_angle.normalized()).toRotationMatrix();
}

Eigen::Vector3d RandomUnit(std::mt19937& rng) {
  std::normal_distribution<double> g(0, 1);
  return Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
}
}  // namespace

config::Rig TrueRig(int width_px, int height_px) {
  config::Rig rig;
  const double azimuths[] = {-150, -90, -30};
  for (int i = 0; i < 3; ++i) {
    config::Camera* c = rig.add_camera();
    c->set_id("cam" + std::to_string(i));
    c->mutable_dataset()->set_path(".");
    c->mutable_dataset()->set_realtime(false);
    c->set_width_px(static_cast<uint32_t>(width_px));
    c->set_height_px(static_cast<uint32_t>(height_px));
    c->set_pixel_format(config::MONO8);
    auto* k = c->mutable_intrinsics();
    k->set_fx_px(0.68 * width_px);
    k->set_fy_px(0.68 * width_px);
    k->set_cx_px(0.5 * (width_px - 1) + 3.2);
    k->set_cy_px(0.5 * (height_px - 1) - 2.1);
    for (double d : {-0.08, 0.03, 4e-4, -3e-4, 0.0}) k->add_distortion(d);
    const double a = azimuths[i] * kDeg;
    const Eigen::Vector3d eye(0.45 * std::cos(a), 0.45 * std::sin(a), 0.6);
    *c->mutable_t_rig_cam() = ToConfigPose(LookAt(eye, Eigen::Vector3d::Zero()));
  }
  auto* region = rig.mutable_ground_region();
  region->set_x_min_m(-0.5);
  region->set_x_max_m(0.5);
  region->set_y_min_m(-0.4);
  region->set_y_max_m(0.4);
  region->set_resolution_m_per_px(0.001);
  rig.mutable_harvest_window()->set_min_height_m(0.2);
  rig.mutable_harvest_window()->set_max_height_m(0.25);
  rig.mutable_cutter()->set_x_m(-0.8);
  rig.mutable_cutter()->set_cut_height_m(0.02);
  rig.mutable_cutter()->set_cycle_time_s(0.3);
  rig.set_trigger_rate_hz(55);
  return rig;
}

std::vector<Pose3> KnockedPoses(const config::Rig& truth, const SceneOptions& o) {
  std::vector<Pose3> poses;
  std::mt19937 rng(o.seed + 1000);
  const Eigen::Vector3d axis = RandomUnit(rng), dir = RandomUnit(rng);
  for (const config::Camera& c : truth.camera()) {
    Pose3 T = ToPose(c.t_rig_cam());
    if (c.id() == o.knocked) {
      T.linear() = T.linear() * SmallRotation(o.knock_deg * kDeg * axis);
      T.translation() += o.knock_m * dir;
    }
    poses.push_back(T);
  }
  return poses;
}

std::vector<InstantFeatures> MakeInstants(const config::Rig& truth, const SceneOptions& o) {
  std::mt19937 rng(o.seed);
  const double step_m = o.speed_m_per_s / o.feature_rate_hz;
  const double length_m = 1.4 + step_m * o.num_instants;
  std::uniform_real_distribution<double> ux(-0.7, -0.7 + length_m), uy(-0.55, 0.55), u01(0, 1);
  std::uniform_int_distribution<int> byte(0, 255), bit(0, 255);
  std::normal_distribution<double> noise(0, o.pixel_noise_px);

  // The field: ground points, and spears (vertical segments) with points along them.
  std::vector<Eigen::Vector3d> points;
  if (!o.spears_only) {
    for (int i = 0; i < static_cast<int>(o.ground_points_per_m * length_m); ++i) points.emplace_back(ux(rng), uy(rng), 0);
  }
  const int spears = std::max(1, o.spear_points / 10);
  for (int s = 0; s < spears; ++s) {
    const double x = ux(rng), y = uy(rng) * 0.6, h = 0.05 + 0.2 * u01(rng);
    for (int k = 0; k < o.spear_points / spears; ++k) points.emplace_back(x, y, 0.005 + h * u01(rng));
  }
  std::vector<std::array<uint8_t, 32>> descriptors(points.size());
  for (auto& d : descriptors) {
    for (auto& b : d) b = static_cast<uint8_t>(byte(rng));
  }

  const std::vector<Pose3> knocked = KnockedPoses(truth, o);
  std::vector<InstantFeatures> out;
  for (int t = 0; t < o.num_instants; ++t) {
    const double s = t / o.feature_rate_hz;
    Pose3 T_field_rig = Pose3::Identity();
    // A wobble of period 4 instants, so that over whole periods the ground is on average where
    // the true rig frame puts it (a calibration can only find the mean ground).
    const double phase = M_PI / 2 * t;
    T_field_rig.translation() << o.speed_m_per_s * s, 0, o.heave_m * std::sin(phase + 0.5);
    T_field_rig.linear() = SmallRotation(
        Eigen::Vector3d(o.wobble_rad * std::sin(phase), o.wobble_rad * std::cos(phase), 0));
    InstantFeatures instant;
    instant.stamp_ns = FromSeconds(s);
    for (int c = 0; c < truth.camera_size(); ++c) {
      const config::Camera& camera = truth.camera(c);
      bool silent = false;
      for (const std::string& id : o.silent) silent = silent || id == camera.id();
      if (silent) continue;
      const CameraModel model = ToCameraModel(camera);
      const Pose3 T_rig_cam = (o.knock_instant >= 0 && t >= o.knock_instant)
                                  ? knocked[static_cast<size_t>(c)]
                                  : ToPose(camera.t_rig_cam());
      const Pose3 T_cam_field = (T_field_rig * T_rig_cam).inverse();
      CameraFeatures f;
      f.camera_id = camera.id();
      f.stamp_ns = instant.stamp_ns;
      f.image_width_px = model.width_px;
      f.image_height_px = model.height_px;
      std::vector<std::array<uint8_t, 32>> rows;
      for (size_t i = 0; i < points.size(); ++i) {
        const auto px = model.Project(T_cam_field * points[i]);
        if (!px) continue;
        const Eigen::Vector2d p = *px + Eigen::Vector2d(noise(rng), noise(rng));
        if (!model.InImage(p)) continue;
        f.keypoints.push_back({static_cast<float>(p.x()), static_cast<float>(p.y()), 31, 0, 1});
        auto d = descriptors[i];
        for (int k = 0; k < o.flipped_bits; ++k) {
          const int b = bit(rng);
          d[static_cast<size_t>(b / 8)] ^= static_cast<uint8_t>(1u << (b % 8));
        }
        rows.push_back(d);
      }
      std::uniform_real_distribution<double> uu(0, model.width_px - 1), uv(0, model.height_px - 1);
      for (int k = 0; k < o.clutter_features; ++k) {
        f.keypoints.push_back({static_cast<float>(uu(rng)), static_cast<float>(uv(rng)), 31, 0, 1});
        std::array<uint8_t, 32> d;
        for (auto& b : d) b = static_cast<uint8_t>(byte(rng));
        rows.push_back(d);
      }
      f.descriptors = cv::Mat(static_cast<int>(rows.size()), 32, CV_8UC1);
      for (size_t r = 0; r < rows.size(); ++r) {
        std::copy(rows[r].begin(), rows[r].end(), f.descriptors.ptr<uint8_t>(static_cast<int>(r)));
      }
      instant.cameras.push_back(std::move(f));
    }
    out.push_back(std::move(instant));
  }
  return out;
}

config::CalibSolveOptions TestSolveOptions() {
  return ParseConfig<config::CalibSolveOptions>(R"pb(
    instants_per_solve: 4
    match_ratio: 0.8
    epipolar_threshold_px: 1.5
    min_pair_matches: 30
    outlier_threshold_px: 2.0
    max_reprojection_rms_px: 1.0
    max_plane_residual_mm: 2.0
    min_points: 300
    min_points_per_camera: 150
    min_ground_points: 200
    min_ground_fraction: 0.6
    ground_inlier_mm: 3
    ground_ransac_iterations: 300
    scale_camera_a: "cam0"
    scale_camera_b: "cam2"
    min_heading_travel_m: 0.2
    max_jump_m: 0.02
    max_jump_deg: 3
    sustain_solves: 3
    max_from_nominal_m: 0.05
    max_from_nominal_deg: 5
    drift_threshold_px: 1.5
    drift_confirm_instants: 2
    recovery_instants: 2
    max_solver_iterations: 50
  )pb", "test options");
}

Errors Compare(const Calibration& calibration, const config::Rig& truth,
               const std::vector<Pose3>* true_poses) {
  Errors e;
  for (int i = 0; i < truth.camera_size(); ++i) {
    const Pose3 T_true = true_poses ? (*true_poses)[static_cast<size_t>(i)] : ToPose(truth.camera(i).t_rig_cam());
    const CameraPose* est = calibration.Find(truth.camera(i).id());
    const auto [dp, dr] = PoseDifference(est->T_rig_cam, T_true);
    e.position_m = std::max(e.position_m, dp);
    e.rotation_rad = std::max(e.rotation_rad, dr);
    // The ground in the camera frame: true z = 0 vs the calibration's plane.
    const Eigen::Vector3d n_true = T_true.linear().transpose() * Eigen::Vector3d::UnitZ();
    const double h_true = T_true.translation().z();
    const GroundPlane& g = calibration.ground_plane;
    const Eigen::Vector3d n_rig = Eigen::Vector3d(-g.a, -g.b, 1).normalized();
    const Eigen::Vector3d n_est = est->T_rig_cam.linear().transpose() * n_rig;
    const double h_est = n_rig.dot(est->T_rig_cam.translation()) - g.c * n_rig.z();
    e.normal_rad = std::max(e.normal_rad, std::acos(std::clamp(n_true.dot(n_est), -1.0, 1.0)));
    e.height_m = std::max(e.height_m, std::abs(h_est - h_true));
  }
  return e;
}

}  // namespace asparagus::calib::test
