#include "common/geometry.h"

#include <cmath>

namespace asparagus {

Eigen::Matrix3d CameraModel::K() const {
  Eigen::Matrix3d k;
  k << fx_px, 0, cx_px, 0, fy_px, cy_px, 0, 0, 1;
  return k;
}

Eigen::Vector2d CameraModel::Distort(const Eigen::Vector2d& n) const {
  const auto [k1, k2, p1, p2, k3] = distortion;
  const double x = n.x(), y = n.y();
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
  return {x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x),
          y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y};
}

Eigen::Vector2d CameraModel::Undistort(const Eigen::Vector2d& d) const {
  Eigen::Vector2d n = d;
  for (int i = 0; i < 50; ++i) {
    const Eigen::Vector2d err = Distort(n) - d;
    n -= err;
    if (err.squaredNorm() < 1e-24) break;
  }
  return n;
}

std::optional<Eigen::Vector2d> CameraModel::Project(const Eigen::Vector3d& p_cam) const {
  if (p_cam.z() <= 0) return std::nullopt;
  const Eigen::Vector2d d = Distort(p_cam.head<2>() / p_cam.z());
  return Eigen::Vector2d(fx_px * d.x() + cx_px, fy_px * d.y() + cy_px);
}

Eigen::Vector3d CameraModel::Ray(const Eigen::Vector2d& pixel) const {
  const Eigen::Vector2d d((pixel.x() - cx_px) / fx_px, (pixel.y() - cy_px) / fy_px);
  return Undistort(d).homogeneous().normalized();
}

bool CameraModel::InImage(const Eigen::Vector2d& p) const {
  return p.x() >= -0.5 && p.y() >= -0.5 && p.x() < width_px - 0.5 && p.y() < height_px - 0.5;
}

Eigen::Matrix3d GroundToImageHomography(const Eigen::Matrix3d& K, const Pose3& T_rig_cam) {
  const Eigen::Matrix<double, 3, 4> P = K * T_rig_cam.inverse().matrix().topRows<3>();
  Eigen::Matrix3d H;
  H << P.col(0), P.col(1), P.col(3);
  return H;
}

Pose3 GroundAlignment(double a, double b, double c) {
  // Plane: a x + b y - z + c = 0, upward normal n = (-a, -b, 1) / |.|.
  const Eigen::Vector3d n = Eigen::Vector3d(-a, -b, 1).normalized();
  Eigen::Vector3d x_axis = Eigen::Vector3d::UnitX() - n.x() * n;
  x_axis.normalize();
  const Eigen::Vector3d y_axis = n.cross(x_axis);
  Eigen::Matrix3d R_f_g;
  R_f_g << x_axis, y_axis, n;
  // The plane point below f's origin along the normal: origin + s n with n.(s n) ... on the plane.
  // Signed distance of f's origin above the plane is -c * n.z(); step down by it along n.
  const Eigen::Vector3d origin_f = -(-c * n.z()) * n;
  Pose3 T_f_g = Pose3::Identity();
  T_f_g.linear() = R_f_g;
  T_f_g.translation() = origin_f;
  return T_f_g.inverse();
}

Eigen::Matrix3d GroundGrid::PixelToGround() const {
  Eigen::Matrix3d A;
  A << resolution_m_per_px, 0, origin_x_m, 0, resolution_m_per_px, origin_y_m, 0, 0, 1;
  return A;
}

Eigen::Vector2d GroundGrid::ToGround(const Eigen::Vector2d& p) const {
  return {origin_x_m + p.x() * resolution_m_per_px, origin_y_m + p.y() * resolution_m_per_px};
}

GroundGrid GroundGrid::Grown(int m) const {
  GroundGrid g = *this;
  g.origin_x_m -= m * resolution_m_per_px;
  g.origin_y_m -= m * resolution_m_per_px;
  g.width_px += 2 * m;
  g.height_px += 2 * m;
  return g;
}

bool GroundGrid::Contains(const Eigen::Vector2d& ground_m) const {
  const Eigen::Vector2d px = ToPixel(ground_m);
  return px.x() >= -0.5 && px.y() >= -0.5 && px.x() < width_px - 0.5 && px.y() < height_px - 0.5;
}

std::string TileFootprint::Problem(const GroundGrid& grid) const {
  for (size_t i = 0; i < spans.size(); ++i) {
    const PixelSpan& s = spans[i];
    const bool outside = s.v >= grid.height_px || s.end > grid.width_px || s.begin >= s.end;
    const bool disordered =
        i > 0 && (s.v < spans[i - 1].v || (s.v == spans[i - 1].v && s.begin < spans[i - 1].end));
    if (!outside && !disordered) continue;
    const std::string which = "footprint span " + std::to_string(i) + " (row " + std::to_string(s.v) +
                              ", pixels " + std::to_string(s.begin) + ".." + std::to_string(s.end) + ")";
    if (outside) {
      return which + " is empty or outside the " + std::to_string(grid.width_px) + "x" +
             std::to_string(grid.height_px) + " tile";
    }
    return which + " is out of order or overlaps the one before";
  }
  return "";
}

Pose3 LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target) {
  const Eigen::Vector3d z = (target - eye).normalized();
  // Image x to the right of the view, image y pointing down (toward -z of the rig).
  Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ());
  if (x.norm() < 1e-9) x = Eigen::Vector3d::UnitY().cross(z);  // looking straight down
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Pose3 T_rig_cam = Pose3::Identity();
  T_rig_cam.linear() << x, y, z;
  T_rig_cam.translation() = eye;
  return T_rig_cam;
}

}  // namespace asparagus
