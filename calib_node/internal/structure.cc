#include "calib_node/internal/structure.h"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <opencv2/calib3d.hpp>

#include "calib_node/internal/bundle_adjustment.h"

namespace asparagus::calib::internal {
namespace {

constexpr double kInitMaxPx = 60;  // the prior may be a degree or more off
constexpr int kMinPnpPoints = 12;

// The instant's rig pose from the camera whose PnP (RANSAC, 10 px) on the valid tracks has the
// most inliers; *inliers is that count (0: none posed it).
std::optional<Pose3> PoseByPnp(const std::vector<Track>& tracks, int instant, const Poses& poses,
                               const std::vector<double>& focal_px, int* inliers_out) {
  std::optional<Pose3> pose;
  int best_inliers = 0;
  for (int c = 0; c < static_cast<int>(poses.T_cam_rig.size()); ++c) {
    std::vector<cv::Point3d> object;
    std::vector<cv::Point2d> image;
    for (const Track& track : tracks) {
      if (!track.valid) continue;
      for (const Observation& o : track.obs) {
        if (o.instant == instant && o.camera == c) {
          object.emplace_back(track.p_world.x(), track.p_world.y(), track.p_world.z());
          image.emplace_back(o.n.x(), o.n.y());
        }
      }
    }
    if (object.size() < static_cast<size_t>(kMinPnpPoints)) continue;
    cv::Mat rvec, tvec;
    std::vector<int> inliers;
    cv::setRNGSeed(1);
    if (!cv::solvePnPRansac(object, image, cv::Mat::eye(3, 3, CV_64F), cv::Mat(), rvec, tvec, false, 200,
                            10.0 / focal_px[static_cast<size_t>(c)], 0.999, inliers, cv::SOLVEPNP_EPNP)) {
      continue;
    }
    if (static_cast<int>(inliers.size()) <= best_inliers) continue;
    best_inliers = static_cast<int>(inliers.size());
    const std::array<double, 6> p = {rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2),
                                     tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)};
    pose = poses.T_cam_rig[static_cast<size_t>(c)].inverse() * FromParams(p);
  }
  *inliers_out = best_inliers;
  return pose;
}

// The ground moved by the cameras' median shift (the rig's yaw change is negligible between
// instants); the bundle adjustment refines it.
Pose3 PoseByShift(const Pose3& T_rig_world_before, std::vector<Eigen::Vector2d>* shifts) {
  auto& s = *shifts;
  std::sort(s.begin(), s.end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() < b.x(); });
  Pose3 T_next_prev = Pose3::Identity();
  T_next_prev.translation().head<2>() = s[s.size() / 2];
  return T_next_prev * T_rig_world_before;
}

}  // namespace

std::optional<Eigen::Vector3d> Triangulate(const std::vector<Observation>& obs,
                                           const std::vector<Pose3>& T_cam_world,
                                           const std::vector<double>& focal, double max_px) {
  if (obs.size() < 2) return std::nullopt;
  Eigen::MatrixXd A(2 * obs.size(), 4);
  for (size_t i = 0; i < obs.size(); ++i) {
    const Eigen::Matrix<double, 3, 4> P = T_cam_world[i].matrix().topRows<3>();
    A.row(static_cast<Eigen::Index>(2 * i)) = obs[i].n.x() * P.row(2) - P.row(0);
    A.row(static_cast<Eigen::Index>(2 * i + 1)) = obs[i].n.y() * P.row(2) - P.row(1);
  }
  const Eigen::Vector4d h = Eigen::JacobiSVD<Eigen::MatrixXd>(A, Eigen::ComputeFullV).matrixV().col(3);
  if (std::abs(h(3)) < 1e-12) return std::nullopt;
  const Eigen::Vector3d p = h.head<3>() / h(3);
  // Enough parallax between the most distant rays (1 degree), else depth is unreliable.
  double max_angle = 0;
  std::vector<Eigen::Vector3d> rays;
  for (size_t i = 0; i < obs.size(); ++i) {
    const Eigen::Vector3d p_cam = T_cam_world[i] * p;
    if (p_cam.z() <= 0) return std::nullopt;
    if ((p_cam.head<2>() / p_cam.z() - obs[i].n).norm() * focal[i] > max_px) return std::nullopt;
    rays.push_back(T_cam_world[i].linear().transpose() * obs[i].n.homogeneous().normalized());
  }
  for (size_t i = 0; i < rays.size(); ++i) {
    for (size_t j = i + 1; j < rays.size(); ++j) {
      max_angle = std::max(max_angle, std::acos(std::clamp(rays[i].dot(rays[j]), -1.0, 1.0)));
    }
  }
  if (max_angle < 1.0 * M_PI / 180) return std::nullopt;
  return p;
}

void TriangulateTracks(const Poses& poses, const std::vector<double>& focal_px, double max_px,
                       std::vector<Track>* tracks) {
  for (Track& track : *tracks) {
    std::vector<Observation> obs;
    std::vector<Pose3> T_cam_world;
    std::vector<double> f;
    for (const Observation& o : track.obs) {
      if (!o.kept || !poses.Posed(o.instant)) continue;
      obs.push_back(o);
      T_cam_world.push_back(poses.T_cam_rig[static_cast<size_t>(o.camera)] *
                            *poses.T_rig_world[static_cast<size_t>(o.instant)]);
      f.push_back(focal_px[static_cast<size_t>(o.camera)]);
    }
    const auto p = Triangulate(obs, T_cam_world, f, max_px);
    track.valid = p.has_value();
    if (p) track.p_world = *p;
  }
}

Result<Poses> InitialPoses(const Images& images, const std::vector<Pose3>& prior_T_rig_cam,
                           const std::vector<double>& focal_px, MatchGraph* graph,
                           const std::vector<std::optional<Pose3>>* initial, std::vector<Track>* tracks) {
  Poses poses;
  for (const Pose3& T_rig_cam : prior_T_rig_cam) poses.T_cam_rig.push_back(T_rig_cam.inverse());
  const int num_instants = images.instants();
  poses.T_rig_world.resize(static_cast<size_t>(num_instants));
  poses.first = images.FirstWithFeatures();
  if (poses.first < 0) return Result<Poses>::Failure("no camera sent features");
  const size_t first = static_cast<size_t>(poses.first);
  poses.T_rig_world[first] = Pose3::Identity();
  if (initial && (*initial)[first]) {
    for (size_t t = first; t < poses.T_rig_world.size(); ++t) poses.T_rig_world[t] = (*initial)[t];
  }
  TriangulateTracks(poses, focal_px, kInitMaxPx, tracks);
  for (int t = poses.first + 1; t < num_instants; ++t) {
    if (poses.Posed(t)) continue;  // from the earlier pass
    const size_t ti = static_cast<size_t>(t);
    int inliers = 0;
    const std::optional<Pose3> by_pnp = PoseByPnp(*tracks, t, poses, focal_px, &inliers);
    if (by_pnp) poses.T_rig_world[ti] = by_pnp;
    if (inliers < kMinPnpPoints && poses.Posed(t - 1) && !graph->shifts[ti - 1].empty()) {
      poses.T_rig_world[ti] = PoseByShift(*poses.T_rig_world[ti - 1], &graph->shifts[ti - 1]);
      inliers = kMinPnpPoints;
    }
    if (inliers >= kMinPnpPoints) TriangulateTracks(poses, focal_px, kInitMaxPx, tracks);
  }
  return poses;
}

}  // namespace asparagus::calib::internal
