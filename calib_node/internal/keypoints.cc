#include "calib_node/internal/keypoints.h"

#include <cmath>
#include <cstdlib>

namespace asparagus::calib::internal {

Eigen::Vector2d OrbPixel(const Keypoint& k, int width_px, int height_px) {
  const double level_f = std::log(k.size_px / 31.0) / std::log(1.2);
  const int level = static_cast<int>(std::lround(level_f));
  if (level <= 0 || level > 16 || std::abs(level_f - level) > 0.05 || width_px <= 0 || height_px <= 0) {
    return {k.x_px, k.y_px};
  }
  const float scale = std::pow(1.2f, static_cast<float>(level));  // ORB's float factor
  double x = k.x_px / scale, y = k.y_px / scale;
  auto level_size = [](int full, int l) { return l == 0 ? full : std::round(full / std::pow(1.2, l)); };
  for (int l = level; l >= 1; --l) {
    x = (x + 0.5) * (level_size(width_px, l - 1) / level_size(width_px, l)) - 0.5;
    y = (y + 0.5) * (level_size(height_px, l - 1) / level_size(height_px, l)) - 0.5;
  }
  return {x, y};
}

std::vector<Eigen::Vector2d> Normalise(const CameraFeatures& f, const CameraModel& m) {
  std::vector<Eigen::Vector2d> out;
  out.reserve(f.keypoints.size());
  for (const Keypoint& k : f.keypoints) {
    const Eigen::Vector2d px = OrbPixel(k, f.image_width_px, f.image_height_px);
    out.push_back(m.Undistort({(px.x() - m.cx_px) / m.fx_px, (px.y() - m.cy_px) / m.fy_px}));
  }
  return out;
}

double FocalPx(const CameraModel& m) { return 0.5 * (m.fx_px + m.fy_px); }

}  // namespace asparagus::calib::internal
