#include "fusion_node/internal/lines.h"

#include <Eigen/Geometry>
#include <utility>

namespace asparagus::fusion::internal {

bool FarRaysMeet(const Arm& a, const Arm& b, double tolerance) {
  const Arm* whole = &a;
  const Arm* other = &b;
  if (whole->truncated) std::swap(whole, other);
  if (whole->truncated) return false;
  auto ray = [](const Arm& x) {
    const Eigen::Vector2d f = x.centroid_m + x.far_m * x.axis;
    return Eigen::Vector3d(Eigen::Vector3d(f.x(), f.y(), 0) - x.camera_rig);
  };
  const Eigen::Vector3d dw = ray(*whole), dot = ray(*other);
  const Eigen::Vector3d& cw = whole->camera_rig;
  const Eigen::Vector3d& co = other->camera_rig;
  if (!other->truncated) {
    const Eigen::Vector3d n = dw.cross(dot);
    if (!(n.norm() > 1e-9 * dw.norm() * dot.norm())) return false;  // parallel: no one apex
    return std::abs((co - cw).dot(n)) <= tolerance * n.norm();
  }
  // Where the whole arm's ray crosses the plane of the cut arm's camera and line.
  const Eigen::Vector3d n = Eigen::Vector3d(other->axis.x(), other->axis.y(), 0).cross(dot);
  const double t = n.dot(co - cw) / n.dot(dw);
  if (!(t > 0 && t <= 1)) return false;
  const Eigen::Vector3d x = cw + t * dw;
  if (!(x.z() < co.z() - 1e-3)) return false;
  const Eigen::Vector3d ground = co + (x - co) * (co.z() / (co.z() - x.z()));
  return (ground.head<2>() - other->centroid_m).dot(other->axis) >= other->far_m - tolerance;
}

bool OnBlob(const GroundTile& tile, const Eigen::Vector2d& x, int threshold) {
  const Eigen::Vector2i px = tile.grid.NearestPixel(x);
  const int u = px.x(), v = px.y();
  for (int dv = -1; dv <= 1; ++dv) {
    for (int du = -1; du <= 1; ++du) {
      const int uu = u + du, vv = v + dv;
      if (uu < 0 || vv < 0 || uu >= tile.probability.cols || vv >= tile.probability.rows) continue;
      if (tile.probability.at<uint8_t>(vv, uu) >= threshold) return true;
    }
  }
  return false;
}

}  // namespace asparagus::fusion::internal
