#include "fusion_node/test/ray_scene.h"

#include <algorithm>
#include <cmath>

namespace asparagus::fusion::testing {

std::vector<RayCamera> ArcCameras(int n, double height_m, double radius_m, double center_deg,
                                  double step_deg) {
  std::vector<RayCamera> cameras;
  for (int i = 0; i < n; ++i) {
    const double az = (center_deg + (i - (n - 1) / 2.0) * step_deg) * M_PI / 180.0;
    cameras.push_back({"cam" + std::to_string(i),
                       Eigen::Vector3d(radius_m * std::cos(az), radius_m * std::sin(az), height_m)});
  }
  return cameras;
}

GroundGrid DefaultRegion(double resolution_m_per_px) {
  GroundGrid g;
  g.resolution_m_per_px = resolution_m_per_px;
  g.width_px = static_cast<int>(std::lround(1.0 / resolution_m_per_px));
  g.height_px = static_cast<int>(std::lround(0.8 / resolution_m_per_px));
  g.origin_x_m = -0.5 + 0.5 * resolution_m_per_px;
  g.origin_y_m = -0.4 + 0.5 * resolution_m_per_px;
  return g;
}

Stem UprightSpear(const Eigen::Vector2d& base, double height_m, double radius_m) {
  return {Eigen::Vector3d(base.x(), base.y(), 0), Eigen::Vector3d(base.x(), base.y(), height_m),
          radius_m, 0.02};
}

Stem LeaningSpear(const Eigen::Vector2d& base, double length_m, double lean_rad, double azimuth_rad,
                  double radius_m) {
  const Eigen::Vector3d dir(std::sin(lean_rad) * std::cos(azimuth_rad),
                            std::sin(lean_rad) * std::sin(azimuth_rad), std::cos(lean_rad));
  const Eigen::Vector3d b(base.x(), base.y(), 0);
  return {b, b + length_m * dir, radius_m, 0.02};
}

Stem LyingSpear(const Eigen::Vector2d& butt, double length_m, double azimuth_rad, double radius_m) {
  const Eigen::Vector3d b(butt.x(), butt.y(), radius_m);
  return {b, b + length_m * Eigen::Vector3d(std::cos(azimuth_rad), std::sin(azimuth_rad), 0),
          radius_m, 0.02};
}

std::vector<Stem> WeedTuft(const Eigen::Vector2d& base, uint64_t seed) {
  std::vector<Stem> blades;
  uint64_t s = seed * 0x9E3779B97F4A7C15ull + 1;
  auto next = [&s]() {
    s ^= s << 13;
    s ^= s >> 7;
    s ^= s << 17;
    return static_cast<double>(s >> 11) * (1.0 / 9007199254740992.0);
  };
  const int n = 4 + static_cast<int>(next() * 4);
  for (int i = 0; i < n; ++i) {
    const double lean = 0.2 + 0.6 * next();
    const double az = 2 * M_PI * next();
    const Eigen::Vector2d at = base + 0.01 * Eigen::Vector2d(next() - 0.5, next() - 0.5);
    Stem blade = LeaningSpear(at, 0.05 + 0.1 * next(), lean, az, 0.0012);
    blade.taper_m = 0.03;
    blades.push_back(blade);
  }
  return blades;
}

namespace {

// Closest points of segments p0 + s (p1 - p0) and q0 + t (q1 - q0), s, t in [0, 1]
// (Ericson, Real-Time Collision Detection 5.1.9); returns the squared distance.
double SegmentDistance2(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                        const Eigen::Vector3d& q0, const Eigen::Vector3d& q1, double* t_out) {
  const Eigen::Vector3d d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  const double c = d1.dot(r), b = d1.dot(d2), denom = a * e - b * b;
  double s = denom > 1e-18 ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
  double t = (b * s + f) / e;
  if (t < 0) {
    t = 0;
    s = std::clamp(-c / a, 0.0, 1.0);
  } else if (t > 1) {
    t = 1;
    s = std::clamp((b - c) / a, 0.0, 1.0);
  }
  *t_out = t;
  return (p0 + s * d1 - (q0 + t * d2)).squaredNorm();
}

bool Hits(const Eigen::Vector3d& camera, const Eigen::Vector3d& ground, const Stem& stem) {
  double t = 0;
  const double d2 = SegmentDistance2(camera, ground, stem.base, stem.tip, &t);
  const double length = (stem.tip - stem.base).norm();
  const double from_tip = (1 - t) * length;
  const double r = from_tip < stem.taper_m ? stem.radius_m * from_tip / stem.taper_m : stem.radius_m;
  return d2 < r * r;
}

}  // namespace

GroundTile RenderTile(const RayCamera& camera, const std::vector<Stem>& stems,
                      const GroundGrid& region, TimeNs stamp_ns) {
  GroundTile tile;
  tile.camera_id = camera.id;
  tile.trigger_stamp_ns = stamp_ns;
  tile.grid = region;
  tile.camera_position_rig = camera.position_rig;
  tile.probability = cv::Mat::zeros(region.height_px, region.width_px, CV_8UC1);
  const Eigen::Vector3d& c = camera.position_rig;
  const double res = region.resolution_m_per_px;
  for (const Stem& stem : stems) {
    // The stem's shadow lies within the hull of its (radius-padded) end points' projections.
    Eigen::Vector2d lo(1e9, 1e9), hi(-1e9, -1e9);
    for (const Eigen::Vector3d& p : {stem.base, stem.tip}) {
      for (int k = 0; k < 5; ++k) {
        Eigen::Vector3d q = p;
        if (k > 0) q += stem.radius_m * Eigen::Vector3d(k == 1 ? 1 : k == 2 ? -1 : 0, k == 3 ? 1 : k == 4 ? -1 : 0, 0);
        const double scale = c.z() / std::max(c.z() - q.z(), 1e-3);
        const Eigen::Vector2d g = c.head<2>() + (q.head<2>() - c.head<2>()) * scale;
        lo = lo.cwiseMin(g).cwiseMin(q.head<2>());
        hi = hi.cwiseMax(g).cwiseMax(q.head<2>());
      }
    }
    const Eigen::Vector2d plo = region.ToPixel(lo), phi = region.ToPixel(hi);
    const int u0 = std::max(0, static_cast<int>(std::floor(plo.x())) - 3);
    const int v0 = std::max(0, static_cast<int>(std::floor(plo.y())) - 3);
    const int u1 = std::min(region.width_px - 1, static_cast<int>(std::ceil(phi.x())) + 3);
    const int v1 = std::min(region.height_px - 1, static_cast<int>(std::ceil(phi.y())) + 3);
    for (int v = v0; v <= v1; ++v) {
      uint8_t* row = tile.probability.ptr<uint8_t>(v);
      for (int u = u0; u <= u1; ++u) {
        const Eigen::Vector2d g = region.ToGround(Eigen::Vector2d(u, v));
        int hits = 0;
        for (int k = 0; k < 4; ++k) {
          const Eigen::Vector2d sub = g + res * Eigen::Vector2d((k & 1) ? 0.25 : -0.25, (k & 2) ? 0.25 : -0.25);
          hits += Hits(c, Eigen::Vector3d(sub.x(), sub.y(), 0), stem) ? 1 : 0;
        }
        row[u] = std::max<uint8_t>(row[u], static_cast<uint8_t>(std::min(255, hits * 64)));
      }
    }
  }
  return tile;
}

Instant RenderInstant(const std::vector<RayCamera>& cameras, const std::vector<Stem>& stems,
                      const GroundGrid& region, TimeNs stamp_ns) {
  Instant instant;
  instant.stamp_ns = stamp_ns;
  for (const RayCamera& c : cameras) instant.tiles.push_back(RenderTile(c, stems, region, stamp_ns));
  return instant;
}

}  // namespace asparagus::fusion::testing
