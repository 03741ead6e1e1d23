// Geometry shared by all nodes: rigid poses, the camera model and the ground-plane homography.
//
// Frames (see common/FRAMES.md): rig (fixed to the harvester; origin on the ground below it, x along
// travel, z up and orthogonal to the ground), field (fixed to the ground), camera (OpenCV: x right,
// y down, z along the optical axis). T_a_b is the pose of frame b in frame a: p_a = T_a_b * p_b.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace asparagus {

using Pose3 = Eigen::Isometry3d;

// Pinhole camera with OpenCV's radial-tangential distortion (k1, k2, p1, p2, k3). Pixel centres are
// at integer coordinates, (0, 0) being the centre of the top-left pixel.
struct CameraModel {
  int width_px = 0;
  int height_px = 0;
  double fx_px = 0;
  double fy_px = 0;
  double cx_px = 0;
  double cy_px = 0;
  std::array<double, 5> distortion{};  // k1, k2, p1, p2, k3

  Eigen::Matrix3d K() const;
  // Distorts a normalised image point (x/z, y/z).
  Eigen::Vector2d Distort(const Eigen::Vector2d& normalised) const;
  // Inverse of Distort, by fixed-point iteration (converges for the moderate distortion of
  // machine-vision lenses; tested to 1e-9 within the image).
  Eigen::Vector2d Undistort(const Eigen::Vector2d& distorted) const;
  // The pixel of a camera-frame point, with distortion; nullopt for points at or behind z = 0.
  std::optional<Eigen::Vector2d> Project(const Eigen::Vector3d& p_cam) const;
  // Unit ray in the camera frame through a (distorted) pixel.
  Eigen::Vector3d Ray(const Eigen::Vector2d& pixel) const;
  bool InImage(const Eigen::Vector2d& pixel) const;
};

// Paper, procedure 2: with P = K T_cam_rig (3x4), H = [p1 p2 p4] maps a ground point (x, y, 1) of
// the rig frame (metres, z = 0) to the homogeneous undistorted pixel it is seen at.
Eigen::Matrix3d GroundToImageHomography(const Eigen::Matrix3d& K, const Pose3& T_rig_cam);

// Paper's T_G: for the plane z = a x + b y + c fitted in some frame f, the pose T_g_f that maps
// f-frame points into frame g, whose z axis is the plane's upward normal and whose origin is the
// plane point below f's origin (along the normal); g's x axis is f's x axis projected on the plane.
Pose3 GroundAlignment(double a, double b, double c);

// std::lround's rounding (ties away from zero) without its library call, for pixel indices: exact,
// as v - trunc(v) is; -2^30, outside every image (and safe to offset), for NaN or beyond 2^30.
inline int RoundToPixel(double v) {
  if (!(std::abs(v) < 1073741824.0)) return -1073741824;
  const int i = static_cast<int>(v);
  const double f = v - i;
  return i + (f >= 0.5) - (f <= -0.5);
}

// The sampling of a ground rectangle as an image: pixel (u, v) has its centre at
// x = origin_x_m + u * resolution, y = origin_y_m + v * resolution (rig frame, z = 0).
struct GroundGrid {
  double origin_x_m = 0;
  double origin_y_m = 0;
  double resolution_m_per_px = 0.001;
  int width_px = 0;
  int height_px = 0;

  // Maps homogeneous ground-image pixels (u, v, 1) to ground points (x, y, 1), metres.
  Eigen::Matrix3d PixelToGround() const;
  Eigen::Vector2d ToGround(const Eigen::Vector2d& pixel) const;
  // Inline: fusion samples tiles at millions of ground points a second.
  Eigen::Vector2d ToPixel(const Eigen::Vector2d& ground_m) const {
    return {(ground_m.x() - origin_x_m) / resolution_m_per_px, (ground_m.y() - origin_y_m) / resolution_m_per_px};
  }
  // The pixel nearest the ground point, ties away from zero (RoundToPixel of ToPixel): a point
  // exactly half a pixel before pixel 0 gives -1, though Contains counts it in.
  Eigen::Vector2i NearestPixel(const Eigen::Vector2d& ground_m) const {
    const Eigen::Vector2d p = ToPixel(ground_m);
    return {RoundToPixel(p.x()), RoundToPixel(p.y())};
  }
  // The same pixels with `margin_px` more on every side.
  GroundGrid Grown(int margin_px) const;
  // Whether the ground point lies in one of the grid's pixels (each spans half a pixel either
  // side of its centre).
  bool Contains(const Eigen::Vector2d& ground_m) const;
};

// Pixels begin <= u < end of row v of an image.
struct PixelSpan {
  uint16_t v = 0, begin = 0, end = 0;
  bool operator==(const PixelSpan& o) const { return v == o.v && begin == o.begin && end == o.end; }
};

// The pixels of a tile (a GroundGrid's) that its camera sees, as spans in row order and left to
// right (a lens's barrel distortion bows the footprint's edges inward: a row can have two).
// Empty: every pixel. The rest of the tile is 0 for want of sight, not for want of a spear.
struct TileFootprint {
  std::vector<PixelSpan> spans;

  bool whole() const { return spans.empty(); }
  // Empty when it fits a tile of `grid` (spans inside it, non-empty, in order, not overlapping);
  // otherwise the problem.
  std::string Problem(const GroundGrid& grid) const;
};

// Quaternion-free helpers for tests and configs: a rotation that makes the camera look from
// `eye` toward `target` (both rig frame), with the image's "down" as close to -z as possible.
Pose3 LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target);

}  // namespace asparagus
