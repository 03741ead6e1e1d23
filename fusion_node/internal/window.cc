#include "fusion_node/internal/window.h"

#include <Eigen/Dense>
#include <cmath>

#include "fusion_node/internal/arm_fit.h"
#include "fusion_node/internal/lines.h"

namespace asparagus::fusion::internal {

namespace {

// The point of own's line on the tile's blob nearest its near end, within half own's width.
bool StartOnBlob(const GroundTile& tile, const Arm& own, Eigen::Vector2d* x) {
  const double step = tile.grid.resolution_m_per_px;
  const int reach = static_cast<int>(std::lround(0.5 * own.width_m / step));
  for (int k = 0; k <= 2 * reach; ++k) {  // 0, +1, -1, +2, -2, ... pixels along own's line
    const double s = own.near_m + (k % 2 ? 1 : -1) * ((k + 1) / 2) * step;
    *x = own.centroid_m + s * own.axis;
    if (OnBlob(tile, *x, tile.working_threshold)) return true;
  }
  return false;
}

// The window line from the base `x` along camera `tile`'s ray.
Arm WindowArm(const GroundTile& tile, int camera, const Arm& own, const config::FusionHypotheses& o,
              const Eigen::Vector2d& x) {
  const Eigen::Vector2d nadir = tile.camera_position_rig.head<2>();
  Arm a;
  a.camera = camera;
  a.camera_rig = tile.camera_position_rig;
  a.axis = (x - nadir).normalized();
  const double half = 0.5 * o.window_length_m();
  a.centroid_m = x + half * a.axis;
  a.orientation_rad = std::atan2(a.axis.y(), a.axis.x());
  a.near_m = -half;
  a.far_m = half;
  // Its size is the arm's own (S and t weigh the spear's arm: as an end-merged blob's, it is
  // left out of them beside that arm); solid as the window's gates found it.
  a.area_m2 = own.area_m2;
  a.eccentricity = own.eccentricity;
  a.score = own.score;
  a.width_m = own.width_m;
  a.solidity = 1;
  a.truncated = true;
  a.end_merged = true;
  a.window = true;
  // Along the ray (the upright prior's direction, and its uncertainty).
  a.angle_variance_rad2 = o.upright_ray_sigma_rad() * o.upright_ray_sigma_rad();
  return a;
}

}  // namespace

bool WindowLine(const GroundTile& tile, int camera, const Arm& own, const config::FusionHypotheses& o, Arm* out) {
  const Eigen::Vector2d nadir = tile.camera_position_rig.head<2>();
  const double step = tile.grid.resolution_m_per_px;
  const double min_sin = std::sin(o.min_crossing_angle_rad());
  Eigen::Vector2d x;
  if (!StartOnBlob(tile, own, &x)) return false;
  // Rows of the window (one per pixel along the ray) that may hold no spear cell.
  const int rows = static_cast<int>(std::floor((o.window_length_m() - 0.003) / step + 1e-9)) + 1;
  const int may_miss = rows - static_cast<int>(std::ceil(o.window_min_coverage() * rows - 1e-9));
  // A solid bar's as wide as the arm times the ratio, and at most the window's own (cells piled
  // at its edges are two bars).
  const double max_sigma =
      std::min(o.window_max_width_ratio() * own.width_m, 2 * o.window_half_width_m()) / std::sqrt(12.0);
  // Samples across the ray every pixel, out to the half width either side.
  const int half_samples = static_cast<int>(std::floor(o.window_half_width_m() / step + 1e-9));
  for (int iteration = 0; iteration < 3; ++iteration) {
    const Eigen::Vector2d ray = (x - nadir).normalized();
    const Eigen::Vector2d across(-ray.y(), ray.x());
    double w = 0, wt = 0, wtt = 0, ws = 0, wss = 0, wst = 0;
    int missed = 0;
    // In pixels: one step along the ray per row, one across per sample.
    const Eigen::Vector2d start = tile.grid.ToPixel(x);
    for (int row = 0; row < rows; ++row) {
      const double s = 0.003 + row * step;
      const Eigen::Vector2d on_ray = start + (s / step) * ray;
      bool any = false;
      for (int j = -half_samples; j <= half_samples; ++j) {
        const Eigen::Vector2d p = on_ray + j * across;
        const int u = RoundToPixel(p.x()), v = RoundToPixel(p.y());
        if (u < 0 || v < 0 || u >= tile.probability.cols || v >= tile.probability.rows) continue;
        const int level = tile.probability.at<uint8_t>(v, u);
        if (level < tile.working_threshold) continue;
        any = true;
        const double t = j * step;
        w += level, wt += level * t, wtt += level * t * t;
        ws += level * s, wss += level * s * s, wst += level * s * t;
      }
      if (!any && ++missed > may_miss) return false;  // the cells cannot cover enough of it
    }
    if (w <= 0) return false;
    const double mt = wt / w, ms = ws / w;
    const double vt = wtt / w - mt * mt, vs = wss / w - ms * ms, cst = wst / w - ms * mt;
    if (!(vs > 0) || std::sqrt(std::max(vt, 0.0)) > max_sigma || std::abs(cst / vs) > o.window_max_slope())
      return false;
    const Eigen::Vector2d centre = x + mt * across;
    const double det = Cross(own.axis, ray);
    if (std::abs(det) < min_sin) return false;
    x = own.centroid_m + Cross(centre - own.centroid_m, ray) / det * own.axis;
  }
  *out = WindowArm(tile, camera, own, o, x);
  return true;
}

double WindowExtent(const GroundTile& tile, const config::FusionHypotheses& o, const Arm& line) {
  Arm walked = line;
  const double fraction = o.tip_threshold_fraction() > 0 ? o.tip_threshold_fraction() : 1;
  return FollowTip(tile, o, fraction, &walked) ? -1.0 : walked.far_m - walked.near_m;
}

}  // namespace asparagus::fusion::internal
