#include "fusion_node/internal/arm_fit.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace asparagus::fusion::internal {

CellGrid CellsOf(const GroundTile& tile, int b) {
  CellGrid g;
  g.res = tile.grid.resolution_m_per_px;
  g.cell = g.res * b;
  g.origin = Eigen::Vector2d(tile.grid.origin_x_m + 0.5 * (b - 1) * g.res, tile.grid.origin_y_m + 0.5 * (b - 1) * g.res);
  g.nadir = tile.camera_position_rig.head<2>();
  return g;
}

double RayAngle(const Eigen::Vector2d& axis, const Eigen::Vector2d& centroid, const Eigen::Vector2d& nadir) {
  const Eigen::Vector2d ray = centroid - nadir;
  return ray.norm() > 1e-9 ? std::acos(std::clamp(axis.dot(ray.normalized()), -1.0, 1.0)) : M_PI;
}

void DirectionWithPrior(const Eigen::Vector2d& nadir, const config::FusionHypotheses& o, double fit_length_m, Arm* a) {
  const double length = std::max(fit_length_m > 0 ? fit_length_m : a->far_m - a->near_m, 0.1 * o.arm_length_mean_m());
  const double ratio = o.arm_length_mean_m() / length;
  const double fit = o.line_angle_sigma_rad() * o.line_angle_sigma_rad() * ratio * ratio * ratio;
  a->angle_variance_rad2 = fit;
  const Eigen::Vector2d ray = a->centroid_m - nadir;
  const double prior = o.upright_ray_sigma_rad() * o.upright_ray_sigma_rad();
  if (prior <= 0 || ray.norm() < 1e-9) return;
  const Eigen::Vector2d r = ray.normalized();
  const double delta = std::atan2(a->axis.x() * r.y() - a->axis.y() * r.x(), a->axis.dot(r));
  if (delta * delta > 9 * (fit + prior)) return;
  const double turn = delta * fit / (fit + prior);
  const double c = std::cos(turn), s = std::sin(turn);
  a->axis = Eigen::Vector2d(c * a->axis.x() - s * a->axis.y(), s * a->axis.x() + c * a->axis.y());
  a->orientation_rad = std::atan2(a->axis.y(), a->axis.x());
  a->ray_angle_rad = std::abs(delta - turn);
  a->angle_variance_rad2 = fit * prior / (fit + prior);
}

bool FollowTip(const GroundTile& tile, const config::FusionHypotheses& o, double threshold_fraction, Arm* arm) {
  const double res = tile.grid.resolution_m_per_px;
  const cv::Mat& p = tile.probability;
  const Eigen::Vector2d normal(-arm->axis.y(), arm->axis.x());
  const int max_gap = static_cast<int>(std::lround(o.tip_max_gap_m() / res));
  auto in_tile = [&](const Eigen::Vector2d& x) {
    const Eigen::Vector2i px = tile.grid.NearestPixel(x);
    return px.x() >= 1 && px.y() >= 1 && px.x() < p.cols - 1 && px.y() < p.rows - 1;
  };
  auto level = [&](const Eigen::Vector2d& x) {
    const Eigen::Vector2i px = tile.grid.NearestPixel(x);
    return static_cast<int>(p.at<uint8_t>(px.y(), px.x()));
  };
  const double level_sum = 3 * threshold_fraction * tile.working_threshold;
  // The head lies within the stem's width, not always on the fitted line (a long arm's head was
  // 2-3 px beside it): three samples centred anywhere across that width. The band's ends outside
  // the tile cut the walk; the samples beside the line are read only where the line's fail.
  const double length = arm->far_m - arm->near_m;
  const double half_width = length > 0 ? 0.5 * arm->area_m2 / length : 0;
  const int reach = std::max(0, static_cast<int>(std::lround(half_width / res)) - 1);
  const Eigen::Vector2d band = (reach + 1) * res * normal;
  auto three = [&](const Eigen::Vector2d& c) { return level(c) + level(c + res * normal) + level(c - res * normal); };
  bool outside = false;
  double last = arm->far_m;
  int gap = 0;
  for (double s = arm->far_m; gap <= max_gap; s += res) {
    const Eigen::Vector2d x = arm->centroid_m + s * arm->axis;
    outside = !in_tile(x + band) || !in_tile(x - band);
    if (outside) break;
    int sum = three(x);
    for (int j = 1; j <= reach && sum < level_sum; ++j) {
      sum = std::max({sum, three(x + (j * res) * normal), three(x - (j * res) * normal)});
    }
    if (sum >= level_sum) {
      last = s + 0.5 * res;
      gap = 0;
    } else {
      ++gap;
    }
  }
  arm->far_m = std::max(arm->far_m, last);
  return outside;
}

void FinishArm(const GroundTile& tile, const config::FusionHypotheses& o, double sigma_minor_m, Arm* arm) {
  const double blob_length = arm->far_m - arm->near_m;
  if (o.tip_threshold_fraction() > 0 && FollowTip(tile, o, o.tip_threshold_fraction(), arm)) arm->truncated = true;
  const double length = arm->far_m - arm->near_m;
  arm->width_m = arm->area_m2 / length;
  arm->solidity = arm->area_m2 / blob_length / (std::sqrt(12.0) * sigma_minor_m + 1e-12);
  arm->usable = length >= o.min_arm_length_m() && arm->width_m >= o.min_arm_width_m() &&
                arm->solidity >= o.min_arm_solidity() && arm->ray_angle_rad <= o.max_ray_angle_rad();
}

bool RefitLine(const Moments& q, const CellGrid& cells, Geometry* g, Arm* arm) {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(q.Covariance());
  if (eig.eigenvalues()(1) < 4 * std::max(eig.eigenvalues()(0), 0.0)) return false;
  Eigen::Vector2d axis = eig.eigenvectors().col(1);
  if (axis.dot(g->axis) < 0) axis = -axis;
  g->c = q.Centroid();
  g->axis = axis;
  arm->centroid_m = cells.origin + g->c * cells.cell;
  arm->axis = axis;
  arm->orientation_rad = std::atan2(axis.y(), axis.x());
  arm->ray_angle_rad = RayAngle(axis, arm->centroid_m, cells.nadir);
  return true;
}

}  // namespace asparagus::fusion::internal
