#include "calib_node/calibrator.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "calib_node/feature_check.h"
#include "calib_node/internal/matching.h"
#include "common/rig.h"

namespace asparagus::calib {
namespace {

std::string Num(double v, int precision) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(precision);
  s << v;
  return s.str();
}

constexpr double kDeg = M_PI / 180;

}  // namespace

Calibrator::Calibrator(const config::Rig& rig, const config::CalibSolveOptions& options,
                       std::optional<Calibration> start)
    : options_(options), cameras_(CamerasOf(rig)) {
  for (const config::Camera& camera : rig.camera()) {
    nominal_.push_back(ToPose(camera.t_rig_cam()));
    nominal_centroid_xy_ += nominal_.back().translation().head<2>();
  }
  nominal_centroid_xy_ /= static_cast<double>(nominal_.size());
  scale_a_ = cameras_.Index(options.scale_camera_a());
  scale_b_ = cameras_.Index(options.scale_camera_b());
  if (scale_a_ < 0 || scale_b_ < 0 || scale_a_ == scale_b_) {
    throw std::invalid_argument("calib options: scale cameras '" + options.scale_camera_a() +
                                "', '" + options.scale_camera_b() +
                                "' must be two different cameras of the rig");
  }
  baseline_m_ = options.has_baseline_m()
                    ? options.baseline_m()
                    : (nominal_[static_cast<size_t>(scale_a_)].translation() -
                       nominal_[static_cast<size_t>(scale_b_)].translation()).norm();
  current_ = start ? *start : NominalCalibration(rig);
  if (current_.version > 0) pool_.push_back(current_);
  diagnostics_.state = current_.version == 0 ? "calibrating" : "monitoring";
}

Update Calibrator::Reject(std::string reason) {
  ++diagnostics_.rejections;
  diagnostics_.last_rejection = reason;
  return {Update::Kind::kRejected, std::move(reason)};
}

void Calibrator::WatchDrift(const InstantFeatures& instant) {
  std::vector<Pose3> poses;
  for (const std::string& id : cameras_.ids) poses.push_back(current_.Find(id)->T_rig_cam);
  diagnostics_.last_epipolar = internal::EpipolarErrors(cameras_, poses, instant, options_);
  // The suspect: the one camera in every pair above the threshold, with some pair below it
  // (so that a rig-wide change is not blamed on one camera).
  const int n = static_cast<int>(cameras_.ids.size());
  std::vector<int> high(static_cast<size_t>(n), 0), low(static_cast<size_t>(n), 0);
  bool any_low = false;
  for (const PairError& e : diagnostics_.last_epipolar) {
    const bool bad = e.median_px > options_.drift_threshold_px();
    auto& v = bad ? high : low;
    ++v[static_cast<size_t>(e.camera_a)];
    ++v[static_cast<size_t>(e.camera_b)];
    any_low = any_low || !bad;
  }
  int suspect = -1;
  for (int c = 0; c < n; ++c) {
    if (high[static_cast<size_t>(c)] > 0 && low[static_cast<size_t>(c)] == 0 && any_low) {
      suspect = suspect < 0 ? c : -2;  // two candidates: not attributable
    }
  }
  if (suspect < 0) {
    suspect_ = -1;
    suspect_instants_.clear();
    return;
  }
  if (suspect != suspect_) suspect_instants_.clear();
  suspect_ = suspect;
  suspect_instants_.push_back(instant);
  if (suspect_instants_.size() >= options_.drift_confirm_instants()) {
    recovering_ = suspect_;
    diagnostics_.state = "recovering " + cameras_.ids[static_cast<size_t>(recovering_)];
    // The instants before the knock disagree with the ones after it.
    buffer_ = suspect_instants_;
    suspect_instants_.clear();
    suspect_ = -1;
  }
}

Update Calibrator::AddInstant(const InstantFeatures& raw) {
  InstantFeatures instant;
  instant.stamp_ns = raw.stamp_ns;
  for (const CameraFeatures& f : raw.cameras) {
    std::string problem = CheckFeatures(f, cameras_);
    if (!problem.empty()) {
      ++diagnostics_.dropped_features;
      diagnostics_.last_dropped_reason = std::move(problem);
      continue;
    }
    instant.cameras.push_back(f);
  }

  if (current_.version > 0 && recovering_ < 0) {
    WatchDrift(instant);
    if (recovering_ >= 0) {
      if (buffer_.size() >= std::max(options_.recovery_instants(), 1u)) return SolveBuffered(recovering_);
      return {};
    }
  }
  buffer_.push_back(instant);
  if (recovering_ >= 0) {
    if (buffer_.size() >= options_.recovery_instants()) return SolveBuffered(recovering_);
  } else if (buffer_.size() >= options_.instants_per_solve()) {
    return SolveBuffered(-1);
  }
  return {};
}

SolveProblem Calibrator::Problem(int recover_camera) const {
  SolveProblem problem;
  problem.cameras = cameras_;
  for (const std::string& id : cameras_.ids) problem.prior_T_rig_cam.push_back(current_.Find(id)->T_rig_cam);
  problem.held.assign(cameras_.ids.size(), recover_camera >= 0);
  if (recover_camera >= 0) problem.held[static_cast<size_t>(recover_camera)] = false;
  problem.scale_a = scale_a_;
  problem.scale_b = scale_b_;
  problem.baseline_m = baseline_m_;
  problem.centroid_xy_m = nominal_centroid_xy_;
  return problem;
}

std::optional<std::string> Calibrator::SilentCamera(const std::vector<InstantFeatures>& instants,
                                                    int recover_camera) const {
  for (size_t c = 0; c < cameras_.ids.size(); ++c) {
    int with_features = 0;
    for (const InstantFeatures& i : instants) {
      for (const CameraFeatures& f : i.cameras) {
        if (f.camera_id == cameras_.ids[c] && !f.keypoints.empty()) ++with_features;
      }
    }
    if (with_features == 0 && (recover_camera < 0 || static_cast<int>(c) == recover_camera)) {
      return "camera '" + cameras_.ids[c] + "' sent no features in " + std::to_string(instants.size()) + " instants";
    }
  }
  return std::nullopt;
}

Update Calibrator::SolveBuffered(int recover_camera) {
  const SolveProblem problem = Problem(recover_camera);
  const TimeNs stamp = buffer_.back().stamp_ns;
  std::vector<InstantFeatures> instants;
  instants.swap(buffer_);
  // Every camera must take part in a full solve; one that sent nothing cannot be calibrated.
  if (auto silent = SilentCamera(instants, recover_camera)) return Reject(*silent + "; calibration kept");
  const Result<Solution> solved = Solve(problem, instants, options_);
  if (!solved.ok()) return Reject(solved.reason() + "; calibration kept");
  if (auto problem_text = Check(solved.value())) return Reject(*problem_text + "; calibration kept");
  return Accept(solved.value(), stamp, recover_camera);
}

Update Calibrator::Accept(const Solution& s, TimeNs stamp, int recover_camera) {
  Calibration next;
  next.version = current_.version + 1;
  next.stamp_ns = stamp;
  next.cameras = s.cameras;
  // A knock moves one camera, not the ground under the held ones: the recovery's few instants
  // would only add noise to the full solve's ground (measured: 0.20 deg, 1.6 mm from 3 instants).
  next.ground_plane = recover_camera >= 0 ? current_.ground_plane : s.ground_plane;
  next.quality = s.quality;
  // The solves since a change of the rig (a knock, a sustained jump) are averaged.
  if (recover_camera >= 0 || accepted_jump_) pool_.clear();
  pool_.push_back(next);
  while (pool_.size() > std::max(options_.average_solves(), 1u)) pool_.erase(pool_.begin());
  if (pool_.size() > 1) {
    const Calibration mean = MeanCalibration(pool_);
    next.cameras = mean.cameras;
    next.ground_plane = mean.ground_plane;
  }
  current_ = next;
  pending_.reset();
  pending_count_ = 0;
  recovering_ = -1;
  ++diagnostics_.accepted;
  diagnostics_.state = "monitoring";
  return {Update::Kind::kAccepted,
          "calibration " + std::to_string(next.version) + ": reprojection " +
              Num(s.quality.reprojection_rms_px, 2) + " px, plane " +
              Num(s.quality.plane_residual_mm, 2) + " mm, " + std::to_string(s.quality.points_used) +
              " points (" + std::to_string(s.quality.ground_points) + " ground)" +
              (pool_.size() > 1 ? ", mean of " + std::to_string(pool_.size()) + " solves" : "")};
}

std::optional<std::string> Calibrator::CheckQuality(const Solution& s) const {
  const Quality& q = s.quality;
  if (q.points_used < static_cast<int>(options_.min_points())) {
    return "only " + std::to_string(q.points_used) + " points (need " +
           std::to_string(options_.min_points()) + ")";
  }
  for (const CameraPose& c : s.cameras) {
    if (c.observations < static_cast<int>(options_.min_points_per_camera())) {
      return "camera '" + c.camera_id + "' sees only " + std::to_string(c.observations) +
             " points (need " + std::to_string(options_.min_points_per_camera()) + ")";
    }
  }
  if (q.ground_points < static_cast<int>(options_.min_ground_points()) ||
      q.ground_points < options_.min_ground_fraction() * q.points_used) {
    return "only " + std::to_string(q.ground_points) + " of " + std::to_string(q.points_used) +
           " points on a ground plane (need " + std::to_string(options_.min_ground_points()) +
           " and " + Num(100 * options_.min_ground_fraction(), 0) + "%)";
  }
  if (q.reprojection_rms_px > options_.max_reprojection_rms_px()) {
    return "reprojection RMS " + Num(q.reprojection_rms_px, 2) + " px above " +
           Num(options_.max_reprojection_rms_px(), 2) + " px";
  }
  if (q.plane_residual_mm > options_.max_plane_residual_mm()) {
    return "ground plane residual " + Num(q.plane_residual_mm, 2) + " mm above " +
           Num(options_.max_plane_residual_mm(), 2) + " mm";
  }
  return std::nullopt;
}

std::optional<std::string> Calibrator::Check(const Solution& s) {
  accepted_jump_ = false;
  if (auto problem = CheckQuality(s)) return problem;
  const bool first = current_.version == 0;
  const double limit_m = first ? options_.max_from_nominal_m() : options_.max_jump_m();
  const double limit_rad = (first ? options_.max_from_nominal_deg() : options_.max_jump_deg()) * kDeg;
  std::string jump;
  for (const CameraPose& c : s.cameras) {
    const auto [dp, dr] = PoseDifference(c.T_rig_cam, current_.Find(c.camera_id)->T_rig_cam);
    if (dp > limit_m || dr > limit_rad) {
      jump = "camera '" + c.camera_id + "' moved " + Num(dp * 1e3, 1) + " mm, " +
             Num(dr / kDeg, 2) + " deg from " + (first ? "the nominal pose" : "the current calibration") +
             " (limit " + Num(limit_m * 1e3, 1) + " mm, " + Num(limit_rad / kDeg, 2) + " deg)";
      break;
    }
  }
  if (jump.empty()) return std::nullopt;
  if (first) return jump;
  // Beyond a knock: only a change that several solves in a row agree on is believed.
  bool agrees = pending_.has_value();
  for (size_t i = 0; agrees && i < s.cameras.size(); ++i) {
    const auto [dp, dr] = PoseDifference(s.cameras[i].T_rig_cam, pending_->cameras[i].T_rig_cam);
    agrees = dp <= 0.5 * limit_m && dr <= 0.5 * limit_rad;
  }
  pending_count_ = agrees ? pending_count_ + 1 : 1;
  pending_ = s;
  if (pending_count_ >= static_cast<int>(options_.sustain_solves())) {
    accepted_jump_ = true;
    return std::nullopt;
  }
  return jump + ", " + std::to_string(pending_count_) + " of " +
         std::to_string(options_.sustain_solves()) + " agreeing solves";
}

}  // namespace asparagus::calib
