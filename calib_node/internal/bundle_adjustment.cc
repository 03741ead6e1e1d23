#include "calib_node/internal/bundle_adjustment.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace asparagus::calib::internal {
namespace {

using Params = std::vector<std::array<double, 6>>;

struct ReprojectionCost {
  ReprojectionCost(const Eigen::Vector2d& n, double focal_px) : n_(n), f_(focal_px) {}
  // rig: T_rig_world; cam: T_cam_rig; point: p_world.
  template <class T>
  bool operator()(const T* rig, const T* cam, const T* point, T* residual) const {
    T p_rig[3], p_cam[3];
    ceres::AngleAxisRotatePoint(rig, point, p_rig);
    for (int i = 0; i < 3; ++i) p_rig[i] += rig[3 + i];
    ceres::AngleAxisRotatePoint(cam, p_rig, p_cam);
    for (int i = 0; i < 3; ++i) p_cam[i] += cam[3 + i];
    residual[0] = f_ * (p_cam[0] / p_cam[2] - n_.x());
    residual[1] = f_ * (p_cam[1] / p_cam[2] - n_.y());
    return true;
  }
  Eigen::Vector2d n_;
  double f_;
};

// Keeps the distance between two optical centres at the measured baseline (the only metric
// information of a full solve).
struct BaselineCost {
  BaselineCost(double baseline_m, double weight) : baseline_m_(baseline_m), weight_(weight) {}
  template <class T>
  bool operator()(const T* cam_a, const T* cam_b, T* residual) const {
    // Centre c = -R^T t, R^T being the rotation by the negated angle-axis.
    T ra[3] = {-cam_a[0], -cam_a[1], -cam_a[2]}, rb[3] = {-cam_b[0], -cam_b[1], -cam_b[2]};
    T ta[3] = {-cam_a[3], -cam_a[4], -cam_a[5]}, tb[3] = {-cam_b[3], -cam_b[4], -cam_b[5]};
    T ca[3], cb[3];
    ceres::AngleAxisRotatePoint(ra, ta, ca);
    ceres::AngleAxisRotatePoint(rb, tb, cb);
    const T d = ceres::sqrt((ca[0] - cb[0]) * (ca[0] - cb[0]) + (ca[1] - cb[1]) * (ca[1] - cb[1]) +
                            (ca[2] - cb[2]) * (ca[2] - cb[2]));
    residual[0] = weight_ * (d - baseline_m_);
    return true;
  }
  double baseline_m_, weight_;
};

// One residual per kept observation of a valid track at a posed instant; their count.
int AddReprojections(const Poses& start, const std::vector<double>& focal_px, int round, Params* rig,
                     Params* cam, std::vector<Track>* tracks, ceres::Problem* ba) {
  int residuals = 0;
  for (Track& track : *tracks) {
    if (!track.valid) continue;
    for (const Observation& o : track.obs) {
      if (!o.kept || !start.Posed(o.instant)) continue;
      auto* cost = new ceres::AutoDiffCostFunction<ReprojectionCost, 2, 6, 6, 3>(
          new ReprojectionCost(o.n, focal_px[static_cast<size_t>(o.camera)]));
      ceres::LossFunction* loss = round == 0 ? static_cast<ceres::LossFunction*>(new ceres::CauchyLoss(2.0))
                                             : new ceres::HuberLoss(1.0);
      ba->AddResidualBlock(cost, loss, (*rig)[static_cast<size_t>(o.instant)].data(),
                           (*cam)[static_cast<size_t>(o.camera)].data(), track.p_world.data());
      ++residuals;
    }
  }
  return residuals;
}

// Holds the world (or the problem has a free gauge), the held cameras, and for a full solve the
// scale by the baseline. Ceres aborts on a block that is not in the problem, hence the checks.
std::string HoldGauge(const Poses& start, const Gauge& gauge, const std::vector<std::string>& camera_ids,
                      Params* rig, Params* cam, ceres::Problem* ba) {
  // The world: the first instant's rig or, when none of its points survived, the first that has some.
  for (size_t t = static_cast<size_t>(start.first); t < rig->size(); ++t) {
    double* block = (*rig)[t].data();
    if (start.T_rig_world[t] && ba->HasParameterBlock(block)) {
      ba->SetParameterBlockConstant(block);
      break;
    }
  }
  const bool full = gauge.full();
  for (size_t c = 0; c < cam->size(); ++c) {
    double* block = (*cam)[c].data();
    if (!ba->HasParameterBlock(block)) continue;
    if (full ? c == 0 : gauge.held[c]) ba->SetParameterBlockConstant(block);
  }
  if (!full) return "";
  double* a = (*cam)[static_cast<size_t>(gauge.scale_a)].data();
  double* b = (*cam)[static_cast<size_t>(gauge.scale_b)].data();
  if (!ba->HasParameterBlock(a) || !ba->HasParameterBlock(b)) {
    return "scale cameras " + camera_ids[static_cast<size_t>(gauge.scale_a)] + ", " +
           camera_ids[static_cast<size_t>(gauge.scale_b)] + " are not both in the solve";
  }
  // 1e4 per metre: a 0.1 mm baseline error costs as much as a pixel.
  ba->AddResidualBlock(new ceres::AutoDiffCostFunction<BaselineCost, 1, 6, 6>(new BaselineCost(gauge.baseline_m, 1e4)),
                       nullptr, a, b);
  return "";
}

// Drops the observations beyond limit_px and the tracks left with fewer than 2 observations.
void DropOutliers(const Poses& start, const std::vector<double>& focal_px, const Params& rig, const Params& cam,
                  double limit_px, std::vector<Track>* tracks) {
  for (Track& track : *tracks) {
    if (!track.valid) continue;
    int kept = 0;
    for (Observation& o : track.obs) {
      if (!o.kept || !start.Posed(o.instant)) continue;
      const Pose3 T_cam_world = FromParams(cam[static_cast<size_t>(o.camera)]) * FromParams(rig[static_cast<size_t>(o.instant)]);
      const Eigen::Vector3d p = T_cam_world * track.p_world;
      const double err = p.z() <= 0 ? 1e9 : (p.head<2>() / p.z() - o.n).norm() * focal_px[static_cast<size_t>(o.camera)];
      if (err > limit_px) o.kept = false;
      if (o.kept) ++kept;
    }
    if (kept < 2) track.valid = false;
  }
}

}  // namespace

std::array<double, 6> ToParams(const Pose3& T) {
  const Eigen::AngleAxisd aa(T.linear());
  const Eigen::Vector3d r = aa.axis() * aa.angle();
  return {r.x(), r.y(), r.z(), T.translation().x(), T.translation().y(), T.translation().z()};
}

Pose3 FromParams(const std::array<double, 6>& p) {
  const Eigen::Vector3d r(p[0], p[1], p[2]);
  Pose3 T = Pose3::Identity();
  if (r.norm() > 0) T.linear() = Eigen::AngleAxisd(r.norm(), r.normalized()).toRotationMatrix();
  T.translation() << p[3], p[4], p[5];
  return T;
}

bool Gauge::full() const { return std::none_of(held.begin(), held.end(), [](bool h) { return h; }); }

Result<Adjusted> BundleAdjust(const Poses& start, const std::vector<double>& focal_px, const Gauge& gauge,
                              const std::vector<std::string>& camera_ids, const config::CalibSolveOptions& options,
                              std::vector<Track>* tracks) {
  using R = Result<Adjusted>;
  Params cam(start.T_cam_rig.size()), rig(start.T_rig_world.size());
  for (size_t c = 0; c < cam.size(); ++c) cam[c] = ToParams(start.T_cam_rig[c]);
  for (size_t t = 0; t < rig.size(); ++t) {
    if (start.T_rig_world[t]) rig[t] = ToParams(*start.T_rig_world[t]);
  }
  for (int round = 0; round < 3; ++round) {
    ceres::Problem ba;
    if (AddReprojections(start, focal_px, round, &rig, &cam, tracks, &ba) == 0) {
      return R::Failure("no triangulated points to adjust");
    }
    const std::string problem = HoldGauge(start, gauge, camera_ids, &rig, &cam, &ba);
    if (!problem.empty()) return R::Failure(problem);
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::SPARSE_SCHUR;
    so.max_num_iterations = static_cast<int>(options.max_solver_iterations());
    so.num_threads = 1;
    so.function_tolerance = 1e-9;
    so.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(so, &ba, &summary);
    if (!summary.IsSolutionUsable()) return R::Failure("bundle adjustment failed: " + summary.BriefReport());
    const double limit_px = round == 0 ? 4 * options.outlier_threshold_px() : options.outlier_threshold_px();
    DropOutliers(start, focal_px, rig, cam, limit_px, tracks);
  }
  Adjusted adjusted;
  for (const auto& p : cam) adjusted.T_cam_rig.push_back(FromParams(p));
  adjusted.T_rig_world.resize(rig.size());
  for (size_t t = 0; t < rig.size(); ++t) {
    if (start.T_rig_world[t]) adjusted.T_rig_world[t] = FromParams(rig[t]);
  }
  return adjusted;
}

double Reprojection::RmsPx(int camera) const {
  const size_t c = static_cast<size_t>(camera);
  return count[c] ? std::sqrt(sum_sq_px2[c] / count[c]) : 0;
}

double Reprojection::TotalRmsPx() const {
  double total_sq = 0;
  int total = 0;
  for (size_t c = 0; c < count.size(); ++c) {
    total_sq += sum_sq_px2[c];
    total += count[c];
  }
  return total ? std::sqrt(total_sq / total) : 0;
}

Reprojection MeasureReprojection(const Adjusted& adjusted, const std::vector<double>& focal_px,
                                 const std::vector<Track>& tracks) {
  Reprojection r;
  r.sum_sq_px2.assign(adjusted.T_cam_rig.size(), 0);
  r.count.assign(adjusted.T_cam_rig.size(), 0);
  for (const Track& track : tracks) {
    if (!track.valid) continue;
    for (const Observation& o : track.obs) {
      const auto& T_rig_world = adjusted.T_rig_world[static_cast<size_t>(o.instant)];
      if (!o.kept || !T_rig_world) continue;
      const Pose3 T_cam_world = adjusted.T_cam_rig[static_cast<size_t>(o.camera)] * *T_rig_world;
      const Eigen::Vector3d p = T_cam_world * track.p_world;
      const double e2 = ((p.head<2>() / p.z() - o.n) * focal_px[static_cast<size_t>(o.camera)]).squaredNorm();
      r.sum_sq_px2[static_cast<size_t>(o.camera)] += e2;
      ++r.count[static_cast<size_t>(o.camera)];
    }
  }
  return r;
}

}  // namespace asparagus::calib::internal
