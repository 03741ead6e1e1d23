#include "calib_node/ground_plane.h"

#include <Eigen/Dense>
#include <cmath>
#include <random>

namespace asparagus::calib {

double PlaneDistance(const GroundPlane& plane, const Eigen::Vector3d& p) {
  return (p.z() - plane.a * p.x() - plane.b * p.y() - plane.c) /
         std::sqrt(plane.a * plane.a + plane.b * plane.b + 1);
}

GroundPlane LeastSquaresPlane(const std::vector<Eigen::Vector3d>& points,
                              const std::vector<int>& subset) {
  // Centred, so that the normal equations stay well conditioned far from the origin.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int i : subset) mean += points[static_cast<size_t>(i)];
  mean /= static_cast<double>(subset.size());
  Eigen::Matrix3d AtA = Eigen::Matrix3d::Zero();
  Eigen::Vector3d Atz = Eigen::Vector3d::Zero();
  for (int i : subset) {
    const Eigen::Vector3d d = points[static_cast<size_t>(i)] - mean;
    const Eigen::Vector3d row(d.x(), d.y(), 1);
    AtA += row * row.transpose();
    Atz += row * d.z();
  }
  const Eigen::Vector3d x = AtA.ldlt().solve(Atz);
  return {x(0), x(1), mean.z() + x(2) - x(0) * mean.x() - x(1) * mean.y()};
}

Result<PlaneFit> FitGroundPlane(const std::vector<Eigen::Vector3d>& points, double inlier_m,
                                int iterations, uint32_t seed) {
  const int n = static_cast<int>(points.size());
  if (n < 3) {
    return Result<PlaneFit>::Failure("ground plane: " + std::to_string(n) +
                                     " points, need at least 3");
  }
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> pick(0, n - 1);
  auto inliers_of = [&](const GroundPlane& plane) {
    std::vector<int> in;
    for (int i = 0; i < n; ++i) {
      if (std::abs(PlaneDistance(plane, points[static_cast<size_t>(i)])) < inlier_m) in.push_back(i);
    }
    return in;
  };
  std::vector<int> best;
  for (int it = 0; it < iterations; ++it) {
    const Eigen::Vector3d& p0 = points[static_cast<size_t>(pick(rng))];
    const Eigen::Vector3d& p1 = points[static_cast<size_t>(pick(rng))];
    const Eigen::Vector3d& p2 = points[static_cast<size_t>(pick(rng))];
    const Eigen::Vector3d normal = (p1 - p0).cross(p2 - p0);
    // Degenerate samples, and planes closer to vertical than 45 degrees, are not ground.
    if (normal.norm() < 1e-12 || std::abs(normal.z()) < 0.7 * normal.norm()) continue;
    const GroundPlane plane{-normal.x() / normal.z(), -normal.y() / normal.z(),
                            p0.z() + (normal.x() * p0.x() + normal.y() * p0.y()) / normal.z()};
    std::vector<int> in = inliers_of(plane);
    if (in.size() > best.size()) best = std::move(in);
  }
  if (best.size() < 3) {
    return Result<PlaneFit>::Failure("ground plane: no plane through 3 of " + std::to_string(n) +
                                     " points");
  }
  PlaneFit fit;
  fit.inliers = best;
  for (int round = 0; round < 2; ++round) {
    fit.plane = LeastSquaresPlane(points, fit.inliers);
    std::vector<int> in = inliers_of(fit.plane);
    if (in.size() < 3) break;
    fit.inliers = std::move(in);
  }
  double sum = 0;
  for (int i : fit.inliers) sum += std::pow(PlaneDistance(fit.plane, points[static_cast<size_t>(i)]), 2);
  fit.residual_rms_m = std::sqrt(sum / static_cast<double>(fit.inliers.size()));
  return fit;
}

}  // namespace asparagus::calib
