#include "sim/render.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <functional>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "common/rig.h"
#include "sim/random.h"
#include "sim/soil.h"

namespace asparagus::sim {
namespace {

using Eigen::Vector3d;

constexpr int kTile = 16;
constexpr double kNoHit = std::numeric_limits<double>::infinity();

inline float Smoothstep(float a, float b, float x) {
  const float t = std::clamp((x - a) / (b - a), 0.0f, 1.0f);
  return t * t * (3 - 2 * t);
}

// A primitive ready for intersection: axis p0 + s a, s in [0, length], radius r0 + slope * s.
struct Prim {
  Vector3d p0, a, e1, e2;
  double length, r0, slope;
  bool cap0, cap1;
  Part part;
  int object;
  double s_offset;  // axial distance of p0 from the object's base (negative below the ground)
};

struct Hit {
  double t = kNoHit;
  int prim = -1;
  bool board = false;
  Vector3d normal;
  double s = 0;  // axial position on the primitive
};

// Nearest intersection of o + t d (t > 0, t < hit.t) with the cone and its caps.
inline void Intersect(const Prim& p, const Vector3d& o, const Vector3d& d, int index, Hit& hit) {
  const Vector3d w = o - p.p0;
  const double wa = w.dot(p.a), da = d.dot(p.a);
  const Vector3d wp = w - wa * p.a, dp = d - da * p.a;
  const double rr = p.r0 + p.slope * wa;
  const double A = dp.squaredNorm() - p.slope * p.slope * da * da;
  const double B = 2 * (wp.dot(dp) - p.slope * da * rr);
  const double C = wp.squaredNorm() - rr * rr;
  double roots[2];
  int n = 0;
  if (std::abs(A) > 1e-14) {
    const double disc = B * B - 4 * A * C;
    if (disc >= 0) {
      const double sq = std::sqrt(disc);
      const double q = B < 0 ? -0.5 * (B - sq) : -0.5 * (B + sq);  // stable form
      roots[0] = q / A;
      roots[1] = q != 0 ? C / q : roots[0];
      if (roots[0] > roots[1]) std::swap(roots[0], roots[1]);
      n = 2;
    }
  } else if (std::abs(B) > 1e-18) {
    roots[0] = -C / B;
    n = 1;
  }
  for (int i = 0; i < n; ++i) {
    const double t = roots[i];
    if (t <= 1e-9 || t >= hit.t) continue;
    const double s = wa + t * da;
    if (s < 0 || s > p.length || p.r0 + p.slope * s < 0) continue;
    const Vector3d perp = w + t * d - s * p.a;
    const double pn = perp.norm();
    if (pn < 1e-12) continue;
    hit.t = t;
    hit.prim = index;
    hit.board = false;
    hit.s = s;
    hit.normal = (perp / pn - p.slope * p.a).normalized();
    break;
  }
  for (int end = 0; end < 2; ++end) {
    if (!(end == 0 ? p.cap0 : p.cap1) || std::abs(da) < 1e-12) continue;
    const double s = end == 0 ? 0 : p.length;
    const double t = (s - wa) / da;
    if (t <= 1e-9 || t >= hit.t) continue;
    const double r = p.r0 + p.slope * s;
    if ((w + t * d - s * p.a).squaredNorm() > r * r) continue;
    hit.t = t;
    hit.prim = index;
    hit.board = false;
    hit.s = s;
    hit.normal = end == 0 ? -p.a : p.a;
  }
}

// Fraction of a unit disk with coordinate below x.
inline double DiskBelow(double x) {
  if (x <= -1) return 0;
  if (x >= 1) return 1;
  return 0.5 + (x * std::sqrt(1 - x * x) + std::asin(x)) / M_PI;
}

// Closest points of segments p + u (q - p) and a + s (b - a), u, s in [0, 1] (Ericson, 5.1.9).
inline double SegmentDistance(const Vector3d& p, const Vector3d& q, const Vector3d& a, const Vector3d& b,
                              double& u, double& s) {
  const Vector3d d1 = q - p, d2 = b - a, r = p - a;
  const double A = d1.squaredNorm(), E = d2.squaredNorm(), F = d2.dot(r);
  const double C = d1.dot(r), B = d1.dot(d2);
  const double denom = A * E - B * B;
  u = denom > 1e-18 ? std::clamp((B * F - C * E) / denom, 0.0, 1.0) : 0.0;
  s = (B * u + F) / E;
  if (s < 0) {
    s = 0;
    u = std::clamp(-C / A, 0.0, 1.0);
  } else if (s > 1) {
    s = 1;
    u = std::clamp((B - C) / A, 0.0, 1.0);
  }
  return (p + u * d1 - (a + s * d2)).norm();
}

struct FrameLamp {
  Vector3d position, down;
  float rgb[3];  // colour x power x flicker x normalisation
  double radius;
};

struct ShadowEntry {
  int prim;
  int lamp;
  // The shadow's core on the ground (the axis projected from the lamp's centre) and its
  // half-width including the penumbra: points farther away are lit.
  float g0[2], g1[2];
  float half_width;
};

// What one Render call knows about the light: lamps in the field frame and the shadow casters
// binned by the ground cells their shadows may fall on.
struct FrameLight {
  std::vector<FrameLamp> lamps;
  float ambient[3];
  float leak_rgb[3] = {0, 0, 0};
  Vector3d leak_dir_field;
  float sun_rgb[3] = {0, 0, 0};
  Vector3d sun_dir_field;  // toward the sun
  Pose3 T_rig_field;
  // Shadow grid over the ground around the rig.
  double grid_x0 = 0, grid_y0 = 0, cell = 0.02;
  int grid_w = 0, grid_h = 0;
  std::vector<int> cell_start;  // CSR, grid_w * grid_h + 1
  std::vector<ShadowEntry> entries;
};

struct Candidate {
  int object;  // -1: the board
  int u0, v0, u1, v1;
};

struct CameraData {
  CameraModel model;
  config::PixelFormat format;
  std::vector<float> nx, ny;  // undistorted normalised coordinates of each pixel centre
};

// What every pixel of one camera's frame shares while it is shaded.
struct ShadeView {
  ShadeView(const CameraData& c, const FrameLight& l) : cam(c), light(l) {}
  const CameraData& cam;
  const FrameLight& light;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  // T_field_cam's rotation
  Vector3d o = Vector3d::Zero();                    // and the camera centre, field frame
  std::optional<Pose3> T_field_board;               // the board's pose, when the frame has one
  Vector3d board_n = Vector3d(0, 0, 1), board_o = Vector3d::Zero();
  double exposure = 0, vig_power = 0, pixel_angle = 0;
  uint64_t noise_base = 0;
};

void ForRows(int rows, int threads, const std::function<void(int)>& body) {
  if (threads <= 1) {
    for (int r = 0; r < rows; ++r) body(r);
    return;
  }
  std::atomic<int> next{0};
  std::vector<std::thread> pool;
  for (int i = 0; i < threads; ++i) {
    pool.emplace_back([&] {
      for (int r = next++; r < rows; r = next++) body(r);
    });
  }
  for (std::thread& t : pool) t.join();
}

}  // namespace

double SrgbEncode(double linear) {
  const double v = std::clamp(linear, 0.0, 1.0);
  return v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1 / 2.4) - 0.055;
}

std::array<double, 3> ColourTemperature(double kelvin) {
  // Tanner Helland's fit of the Planckian locus in sRGB, linearised.
  const double t = std::clamp(kelvin, 1000.0, 40000.0) / 100;
  double r, g, b;
  if (t <= 66) {
    r = 255;
    g = 99.4708025861 * std::log(t) - 161.1195681661;
    b = t <= 19 ? 0 : 138.5177312231 * std::log(t - 10) - 305.0447927307;
  } else {
    r = 329.698727446 * std::pow(t - 60, -0.1332047592);
    g = 288.1221695283 * std::pow(t - 60, -0.0755148492);
    b = 255;
  }
  auto lin = [](double c) {
    const double v = std::clamp(c, 0.0, 255.0) / 255;
    return v <= 0.04045 ? v / 12.92 : std::pow((v + 0.055) / 1.055, 2.4);
  };
  std::array<double, 3> rgb{lin(r), lin(g), lin(b)};
  const double y = 0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2];
  for (double& c : rgb) c /= y;
  return rgb;
}

std::string RenderOptions::Problems() const {
  std::ostringstream out;
  if (aa_per_axis < 1 || aa_per_axis > 16) out << "aa_per_axis must be 1..16, is " << aa_per_axis << "\n";
  if (threads < 0) out << "threads must be >= 0\n";
  if (!(sensor.exposure > 0)) out << "exposure must be > 0\n";
  if (!(sensor.dn_per_electron >= 0) || !(sensor.read_noise_dn >= 0)) out << "noise parameters must be >= 0\n";
  if (!(lighting.colour_temperature_k >= 1000 && lighting.colour_temperature_k <= 40000)) {
    out << "colour_temperature_k must be 1000..40000\n";
  }
  if (!(lighting.sun >= 0) || !(lighting.sun_period_m > 0) || !(lighting.sun_band_m >= 0)) {
    out << "sun must be >= 0, sun_period_m > 0 and sun_band_m >= 0\n";
  }
  if (sensor.jpeg_quality < 0 || sensor.jpeg_quality > 100) out << "jpeg_quality must be 0..100\n";
  if (!lighting.unlit && lighting.lamps.empty()) out << "need at least one lamp\n";
  for (const Lamp& l : lighting.lamps) {
    if (!(l.position_rig.z() > 0.45)) out << "lamps must be more than 0.45 m above the ground (objects reach 0.4 m)\n";
    if (!(l.power > 0) || !(l.radius_m >= 0)) out << "lamp power must be > 0 and radius >= 0\n";
  }
  if (board && (board->inner_cols < 2 || board->inner_rows < 2 || !(board->square_m > 0))) {
    out << "board needs at least 2x2 inner corners and square_m > 0\n";
  }
  return out.str();
}

struct Renderer::Impl {
  Scene scene;
  RenderOptions options;
  Soil soil;
  std::vector<Prim> prims;
  std::vector<std::pair<int, int>> object_prims;  // [first, end) per object
  std::vector<int> by_x;                          // object indices sorted by bounds centre x
  std::vector<double> sorted_x;
  std::vector<CameraData> cameras;
  std::array<double, 3> lamp_rgb, daylight_rgb, sun_rgb;
  double lamp_norm = 1;
  int threads = 1;

  Impl(const Scene& s, const RenderOptions& o)
      : scene(s), options(o), soil(s.options.soil, s.seed) {}

  FrameLight Light(const FrameState& frame) const;
  // One camera's rows of tiles `row_tile`: each pixel's colour (supersampled near an object),
  // exposed into `raw`, and its object's label (when `labels` is not empty).
  void Shade(const CameraData& cam, const Pose3& T_field_cam, const FrameLight& light,
             const std::vector<Candidate>& candidates, const FrameState& frame, int camera, int row_tile,
             const std::vector<std::vector<int>>& tiles, int tiles_x, cv::Mat& raw, cv::Mat& labels) const;
  // Shade's stages.
  ShadeView View(const CameraData& cam, const Pose3& T_field_cam, const FrameLight& light, const FrameState& frame,
                 int camera) const;
  Hit Trace(const ShadeView& view, const std::vector<int>& here, const Vector3d& d) const;
  bool NearAnObject(const ShadeView& view, const std::vector<int>& here, const Vector3d& d) const;
  void Supersample(const ShadeView& view, const std::vector<int>& here, int u, int v, float rgb[3]) const;
  void Expose(const ShadeView& view, const float rgb[3], int u, int v, cv::Mat& raw) const;
  void Radiance(const Vector3d& o, const Vector3d& d, const Hit& hit, const FrameLight& light,
                const std::optional<Pose3>& T_field_board, float out[3]) const;
  void Ground(const Vector3d& o, const Vector3d& d, const FrameLight& light, float out[3]) const;
  void Irradiance(const Vector3d& p, const Vector3d& n, const FrameLight& light, bool shadows, float out[3]) const;
  void ObjectAlbedo(const Prim& p, const Hit& hit, const Vector3d& point, float out[3]) const;
};

FrameLight Renderer::Impl::Light(const FrameState& frame) const {
  const LightingOptions& L = options.lighting;
  FrameLight light;
  light.T_rig_field = frame.T_field_rig.inverse();
  const uint64_t seed = options.noise_seed;
  for (size_t k = 0; k < L.lamps.size(); ++k) {
    FrameLamp lamp;
    lamp.position = frame.T_field_rig * L.lamps[k].position_rig;
    lamp.down = frame.T_field_rig.linear() * Vector3d(0, 0, -1);
    const double flicker = 1 + L.flicker * HashNormal(Hash(seed, 0x6c616d70ull, frame.index, k));
    for (int c = 0; c < 3; ++c) lamp.rgb[c] = static_cast<float>(lamp_rgb[c] * L.lamps[k].power * lamp_norm * flicker);
    lamp.radius = L.lamps[k].radius_m;
    light.lamps.push_back(lamp);
  }
  for (int c = 0; c < 3; ++c) light.ambient[c] = static_cast<float>(L.ambient * lamp_rgb[c]);
  if (L.daylight_leak > 0) {
    const double var = 1 + 0.1 * HashNormal(Hash(seed, 0x646179ull, frame.index));
    for (int c = 0; c < 3; ++c) light.leak_rgb[c] = static_cast<float>(L.daylight_leak * daylight_rgb[c] * var);
    light.leak_dir_field = frame.T_field_rig.linear() * Vector3d(0, 1, 0.6).normalized();
  }
  if (L.sun > 0) {
    const double el = L.sun_elevation_deg * M_PI / 180, az = L.sun_azimuth_deg * M_PI / 180;
    light.sun_dir_field = Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
    for (int c = 0; c < 3; ++c) light.sun_rgb[c] = static_cast<float>(L.sun * sun_rgb[c]);
  }
  if (!L.shadows || L.unlit) return light;

  // Shadow casters: primitives of objects near the rig, binned by the ground cells that their
  // shadow (projected from each lamp, widened by the penumbra) may cover.
  const Vector3d rig = frame.T_field_rig.translation();
  light.grid_x0 = rig.x() - 2;
  light.grid_y0 = rig.y() - 2;
  light.grid_w = light.grid_h = static_cast<int>(4 / light.cell);
  struct Box {
    int x0, y0, x1, y1;
    ShadowEntry entry;
  };
  std::vector<Box> boxes;
  const auto lo = std::lower_bound(sorted_x.begin(), sorted_x.end(), rig.x() - 1.6) - sorted_x.begin();
  const auto hi = std::upper_bound(sorted_x.begin(), sorted_x.end(), rig.x() + 1.6) - sorted_x.begin();
  for (auto i = lo; i < hi; ++i) {
    const int obj = by_x[i];
    if (std::abs(scene.objects[obj].bounds_field.center().y() - rig.y()) > 1.6) continue;
    for (int pi = object_prims[obj].first; pi < object_prims[obj].second; ++pi) {
      const Prim& p = prims[pi];
      const double r = std::max(p.r0, p.r0 + p.slope * p.length);
      const Vector3d ends[2] = {p.p0, p.p0 + p.length * p.a};
      for (size_t k = 0; k < light.lamps.size(); ++k) {
        const FrameLamp& lamp = light.lamps[k];
        double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9, top = 0, spread = 1;
        ShadowEntry entry{pi, static_cast<int>(k), {0, 0}, {0, 0}, 0};
        for (int end = 0; end < 2; ++end) {
          const Vector3d& e = ends[end];
          const double ez = std::clamp(e.z(), 0.0, lamp.position.z() - 0.03);
          const double ef = lamp.position.z() / (lamp.position.z() - ez);
          float* g = end == 0 ? entry.g0 : entry.g1;
          g[0] = static_cast<float>(lamp.position.x() + (e.x() - lamp.position.x()) * ef);
          g[1] = static_cast<float>(lamp.position.y() + (e.y() - lamp.position.y()) * ef);
          for (int corner = 0; corner < 8; ++corner) {
            const Vector3d c = e + Vector3d(corner & 1 ? r : -r, corner & 2 ? r : -r, corner & 4 ? r : -r);
            const double z = std::clamp(c.z(), 0.0, lamp.position.z() - 0.03);
            top = std::max(top, z);
            const double f = lamp.position.z() / (lamp.position.z() - z);
            spread = std::max(spread, f);
            const double gx = lamp.position.x() + (c.x() - lamp.position.x()) * f;
            const double gy = lamp.position.y() + (c.y() - lamp.position.y()) * f;
            x0 = std::min({x0, gx, c.x()});
            x1 = std::max({x1, gx, c.x()});
            y0 = std::min({y0, gy, c.y()});
            y1 = std::max({y1, gy, c.y()});
          }
        }
        const double pad = lamp.radius * top / (lamp.position.z() - top) + 0.005;
        entry.half_width = static_cast<float>(r * spread + pad);
        const int cx0 = std::max(0, static_cast<int>((x0 - pad - light.grid_x0) / light.cell));
        const int cy0 = std::max(0, static_cast<int>((y0 - pad - light.grid_y0) / light.cell));
        const int cx1 = std::min(light.grid_w - 1, static_cast<int>((x1 + pad - light.grid_x0) / light.cell));
        const int cy1 = std::min(light.grid_h - 1, static_cast<int>((y1 + pad - light.grid_y0) / light.cell));
        if (cx0 > cx1 || cy0 > cy1) continue;
        boxes.push_back({cx0, cy0, cx1, cy1, entry});
      }
    }
  }
  light.cell_start.assign(light.grid_w * light.grid_h + 1, 0);
  for (const Box& b : boxes) {
    for (int y = b.y0; y <= b.y1; ++y) {
      for (int x = b.x0; x <= b.x1; ++x) ++light.cell_start[y * light.grid_w + x + 1];
    }
  }
  for (size_t i = 1; i < light.cell_start.size(); ++i) light.cell_start[i] += light.cell_start[i - 1];
  light.entries.resize(light.cell_start.back());
  std::vector<int> fill(light.cell_start.begin(), light.cell_start.end() - 1);
  for (const Box& b : boxes) {
    for (int y = b.y0; y <= b.y1; ++y) {
      for (int x = b.x0; x <= b.x1; ++x) light.entries[fill[y * light.grid_w + x]++] = b.entry;
    }
  }
  return light;
}

void Renderer::Impl::Irradiance(const Vector3d& p, const Vector3d& n, const FrameLight& light, bool shadows,
                                float out[3]) const {
  double vis[16];
  const size_t n_lamps = std::min<size_t>(light.lamps.size(), 16);
  std::fill(vis, vis + n_lamps, 1.0);
  if (shadows && !light.entries.empty()) {
    const int cx = static_cast<int>(std::floor((p.x() - light.grid_x0) / light.cell));
    const int cy = static_cast<int>(std::floor((p.y() - light.grid_y0) / light.cell));
    if (cx >= 0 && cy >= 0 && cx < light.grid_w && cy < light.grid_h) {
      const int cell = cy * light.grid_w + cx;
      for (int e = light.cell_start[cell]; e < light.cell_start[cell + 1]; ++e) {
        const ShadowEntry& entry = light.entries[e];
        if (entry.lamp >= static_cast<int>(n_lamps) || vis[entry.lamp] <= 0) continue;
        {
          const float ex = entry.g1[0] - entry.g0[0], ey = entry.g1[1] - entry.g0[1];
          const float px = static_cast<float>(p.x()) - entry.g0[0], py = static_cast<float>(p.y()) - entry.g0[1];
          const float len2 = ex * ex + ey * ey;
          const float t = len2 > 0 ? std::clamp((px * ex + py * ey) / len2, 0.0f, 1.0f) : 0.0f;
          const float dx = px - t * ex, dy = py - t * ey;
          if (dx * dx + dy * dy > entry.half_width * entry.half_width) continue;
        }
        const FrameLamp& lamp = light.lamps[entry.lamp];
        const Prim& q = prims[entry.prim];
        double u, s;
        const double dist = SegmentDistance(p, lamp.position, q.p0, q.p0 + q.length * q.a, u, s);
        if (u <= 1e-6) continue;
        const double r = q.r0 + q.slope * s * q.length;
        // Seen from p, the occluder is a strip [dist - r, dist + r] across the lamp's disk,
        // whose radius at the occluder's distance is u * radius.
        const double beta = std::max(1e-5, lamp.radius * u);
        const double covered = DiskBelow((dist + r) / beta) - DiskBelow((dist - r) / beta);
        vis[entry.lamp] *= 1 - std::clamp(covered, 0.0, 1.0);
      }
    }
  }
  float e[3] = {light.ambient[0], light.ambient[1], light.ambient[2]};
  // Single precision is plenty for shading (positions stay double).
  const Eigen::Vector3f nf = n.cast<float>();
  for (size_t k = 0; k < n_lamps; ++k) {
    const FrameLamp& lamp = light.lamps[k];
    const Eigen::Vector3f l = (lamp.position - p).cast<float>();
    const float d2 = l.squaredNorm(), inv = 1.0f / std::sqrt(d2);
    const float cos_in = nf.dot(l) * inv, cos_emit = -lamp.down.cast<float>().dot(l) * inv;
    if (cos_in <= 0 || cos_emit <= 0) continue;
    const float f = static_cast<float>(vis[k]) * cos_in * cos_emit / d2;
    for (int c = 0; c < 3; ++c) e[c] += f * lamp.rgb[c];
  }
  if (light.leak_rgb[1] > 0) {
    const double y_rig = (light.T_rig_field * p).y();
    const LightingOptions& L = options.lighting;
    const float w = Smoothstep(static_cast<float>(L.daylight_edge_y_m - L.daylight_reach_m),
                               static_cast<float>(L.daylight_edge_y_m), static_cast<float>(y_rig));
    const float f = w * static_cast<float>(std::max(0.0, n.dot(light.leak_dir_field)));
    for (int c = 0; c < 3; ++c) e[c] += f * light.leak_rgb[c];
  }
  if (light.sun_rgb[1] > 0) {
    const LightingOptions& L = options.lighting;
    const double phase = p.x() / L.sun_period_m - std::floor(p.x() / L.sun_period_m);
    const float half = static_cast<float>(0.5 * L.sun_band_m / L.sun_period_m);
    const float from_centre = static_cast<float>(std::abs(phase - 0.5));
    const float w = Smoothstep(half + 0.03f, half - 0.03f, from_centre);
    const float f = w * static_cast<float>(std::max(0.0, n.dot(light.sun_dir_field)));
    for (int c = 0; c < 3; ++c) e[c] += f * light.sun_rgb[c];
  }
  for (int c = 0; c < 3; ++c) out[c] = e[c];
}

void Renderer::Impl::Ground(const Vector3d& o, const Vector3d& d, const FrameLight& light, float out[3]) const {
  if (d.z() >= -1e-9) {  // above the horizon: the enclosure's dark wall
    out[0] = out[1] = out[2] = 0.01f;
    return;
  }
  const double t = -o.z() / d.z();
  const Vector3d g = o + t * d;
  if (options.plain_ground_rgb) {
    const auto& rgb = *options.plain_ground_rgb;
    if (options.lighting.unlit) {
      for (int c = 0; c < 3; ++c) out[c] = rgb[c];
      return;
    }
    float e[3];
    Irradiance(g, Vector3d::UnitZ(), light, options.lighting.shadows, e);
    for (int c = 0; c < 3; ++c) out[c] = rgb[c] * e[c];
    return;
  }
  const SoilSample s = soil.At(g.x(), g.y());
  if (options.lighting.unlit) {
    for (int c = 0; c < 3; ++c) out[c] = s.rgb[c];
    return;
  }
  const Vector3d n = Vector3d(-s.slope[0], -s.slope[1], 1).normalized();
  float e[3];
  Irradiance(g, n, light, options.lighting.shadows, e);
  for (int c = 0; c < 3; ++c) out[c] = s.rgb[c] * e[c];
}

void Renderer::Impl::ObjectAlbedo(const Prim& p, const Hit& hit, const Vector3d& point, float out[3]) const {
  const Object& obj = scene.objects[p.object];
  const Appearance& a = obj.appearance;
  const std::array<float, 3>& base = p.part == Part::kHead ? a.head_rgb : a.stem_rgb;
  for (int c = 0; c < 3; ++c) out[c] = base[c];
  if (options.lighting.unlit) return;
  const double s = p.s_offset + hit.s;  // from the object's base along its axis
  const Vector3d perp = point - p.p0 - hit.s * p.a;
  const double phi = std::atan2(perp.dot(p.e2), perp.dot(p.e1));
  switch (p.part) {
    case Part::kStem: {
      if (obj.kind != ObjectKind::kLyingSpear) {
        const float w = 0.85f * Smoothstep(0.045f, 0.0f, static_cast<float>(s));
        for (int c = 0; c < 3; ++c) out[c] += w * (a.base_rgb[c] - out[c]);
      }
      // Small triangular bracts every 3.5 cm, at a random side.
      const double spacing = 0.035;
      const double k = std::floor((s - 0.01) / spacing), local = s - 0.01 - k * spacing;
      if (local < 0.007) {
        const double phase = 2 * M_PI * ToUnit(Hash(obj.id, static_cast<uint64_t>(k + 1000)));
        double dphi = std::remainder(phi - phase, 2 * M_PI);
        if (std::abs(dphi) < 0.45 * (1 - local / 0.007)) {
          for (int c = 0; c < 3; ++c) out[c] = 0.8f * a.head_rgb[c];
        }
      }
      break;
    }
    case Part::kHead: {
      // Overlapping scales on a spiral: each darker toward its lower edge.
      const double u = s / 0.0035 + phi * (5 / (2 * M_PI));
      const float f = static_cast<float>(u - std::floor(u));
      const float shade = 0.68f + 0.32f * Smoothstep(0.0f, 0.75f, f);
      for (int c = 0; c < 3; ++c) out[c] *= shade;
      break;
    }
    case Part::kHose:
      break;
    case Part::kBlade:
    case Part::kStalk: {
      const float shade = 1 - 0.15f * static_cast<float>(hit.s / std::max(1e-6, p.length));
      for (int c = 0; c < 3; ++c) out[c] *= shade;
      break;
    }
  }
}

void Renderer::Impl::Radiance(const Vector3d& o, const Vector3d& d, const Hit& hit, const FrameLight& light,
                              const std::optional<Pose3>& T_field_board, float out[3]) const {
  if (hit.board) {
    const Board& b = *options.board;
    const Vector3d q = T_field_board->inverse() * (o + hit.t * d);
    const int i = static_cast<int>(std::floor(q.x() / b.square_m)) + 1;
    const int j = static_cast<int>(std::floor(q.y() / b.square_m)) + 1;
    const bool border = i < 0 || j < 0 || i > b.inner_cols || j > b.inner_rows;
    const float albedo = border || ((i + j) % 2 == 1) ? 0.85f : 0.04f;
    if (options.lighting.unlit) {
      out[0] = out[1] = out[2] = albedo;
      return;
    }
    Vector3d n = hit.normal;
    if (n.dot(d) > 0) n = -n;
    float e[3];
    Irradiance(o + hit.t * d, n, light, false, e);
    for (int c = 0; c < 3; ++c) out[c] = albedo * e[c];
    return;
  }
  if (hit.prim < 0) {
    Ground(o, d, light, out);
    return;
  }
  const Prim& p = prims[hit.prim];
  const Vector3d point = o + hit.t * d;
  float albedo[3];
  ObjectAlbedo(p, hit, point, albedo);
  if (options.lighting.unlit) {
    for (int c = 0; c < 3; ++c) out[c] = albedo[c];
    return;
  }
  float e[3];
  Irradiance(point, hit.normal, light, false, e);
  // Waxy sheen: Blinn-Phong highlight of each lamp.
  const Vector3d v = -d.normalized();
  const float ks = scene.objects[p.object].appearance.specular;
  float spec[3] = {0, 0, 0};
  for (const FrameLamp& lamp : light.lamps) {
    Vector3d l = lamp.position - point;
    const double d2 = l.squaredNorm();
    l /= std::sqrt(d2);
    const double cos_emit = -lamp.down.dot(l);
    if (hit.normal.dot(l) <= 0 || cos_emit <= 0) continue;
    const double nh = hit.normal.dot((l + v).normalized());
    if (nh <= 0) continue;
    const double nh2 = nh * nh, nh4 = nh2 * nh2, nh8 = nh4 * nh4, nh16 = nh8 * nh8, nh32 = nh16 * nh16;
    const float f = static_cast<float>(ks * nh32 * cos_emit / d2);
    for (int c = 0; c < 3; ++c) spec[c] += f * lamp.rgb[c];
  }
  for (int c = 0; c < 3; ++c) out[c] = albedo[c] * e[c] + spec[c];
}

ShadeView Renderer::Impl::View(const CameraData& cam, const Pose3& T_field_cam, const FrameLight& light,
                               const FrameState& frame, int camera) const {
  ShadeView view(cam, light);
  view.R = T_field_cam.linear();
  view.o = T_field_cam.translation();
  const bool unlit = options.lighting.unlit;
  const SensorOptions& S = options.sensor;
  const double jitter = 1 + S.exposure_jitter * HashNormal(Hash(options.noise_seed, 0x657870ull, frame.index, camera));
  view.exposure = 255 * S.exposure * (unlit ? 1 : jitter);
  view.vig_power = unlit ? 0 : 2 * options.lighting.vignetting;  // cos^4 = (1 / (1 + r^2))^2
  if (frame.T_rig_board) {
    view.T_field_board = frame.T_field_rig * *frame.T_rig_board;
    view.board_n = view.T_field_board->linear().col(2);
    view.board_o = view.T_field_board->translation();
  }
  view.noise_base = Hash(options.noise_seed, 0x6e6f697365ull, frame.index, camera);
  // Angle subtended by one pixel (the largest, at the image centre).
  view.pixel_angle = 1.0 / std::min(cam.model.fx_px, cam.model.fy_px);
  return view;
}

Hit Renderer::Impl::Trace(const ShadeView& view, const std::vector<int>& here, const Vector3d& d) const {
  const Vector3d& o = view.o;
  Hit hit;
  if (d.z() < 0) hit.t = -o.z() / d.z();  // the ground bounds every hit
  for (int obj : here) {
    if (obj < 0) {
      const double dn = d.dot(view.board_n);
      if (std::abs(dn) < 1e-12) continue;
      const double t = (view.board_o - o).dot(view.board_n) / dn;
      if (t <= 0 || t >= hit.t) continue;
      const Vector3d q = view.T_field_board->inverse() * (o + t * d);
      const Board& b = *options.board;
      if (q.x() < -2 * b.square_m || q.y() < -2 * b.square_m || q.x() > (b.inner_cols + 1) * b.square_m ||
          q.y() > (b.inner_rows + 1) * b.square_m) {
        continue;
      }
      hit.t = t;
      hit.board = true;
      hit.prim = -1;
      hit.normal = view.board_n;
      continue;
    }
    for (int pi = object_prims[obj].first; pi < object_prims[obj].second; ++pi) Intersect(prims[pi], o, d, pi, hit);
  }
  if (!hit.board && hit.prim < 0) hit.t = kNoHit;  // ground
  return hit;
}

bool Renderer::Impl::NearAnObject(const ShadeView& view, const std::vector<int>& here, const Vector3d& d) const {
  const double reach = d.z() < 0 ? -view.o.z() / d.z() * d.norm() : 10.0;
  const double grow = reach * view.pixel_angle;
  for (int obj : here) {
    if (obj < 0) return true;
    Hit probe;
    for (int pi = object_prims[obj].first; pi < object_prims[obj].second && probe.prim < 0; ++pi) {
      Prim g = prims[pi];
      g.p0 -= grow * g.a;
      g.length += 2 * grow;
      g.r0 += grow * (1 + std::abs(g.slope));
      g.cap0 = g.cap1 = true;
      Intersect(g, view.o, d, pi, probe);
    }
    if (probe.prim >= 0) return true;
  }
  return false;
}

void Renderer::Impl::Supersample(const ShadeView& view, const std::vector<int>& here, int u, int v,
                                 float rgb[3]) const {
  const CameraData& cam = view.cam;
  const int W = cam.model.width_px, H = cam.model.height_px, n = options.aa_per_axis;
  const size_t idx = static_cast<size_t>(v) * W + u;
  const double x = cam.nx[idx], y = cam.ny[idx];
  // Local Jacobian of the undistorted coordinates, for sub-pixel rays.
  const size_t il = u > 0 ? idx - 1 : idx, ir = u + 1 < W ? idx + 1 : idx;
  const size_t iu = v > 0 ? idx - W : idx, id = v + 1 < H ? idx + W : idx;
  const double sx = (ir - il) ? 1.0 / static_cast<double>(ir - il) : 0;
  const double sy = (id - iu) ? static_cast<double>(W) / static_cast<double>(id - iu) : 0;
  const double jxu = (cam.nx[ir] - cam.nx[il]) * sx, jyu = (cam.ny[ir] - cam.ny[il]) * sx;
  const double jxv = (cam.nx[id] - cam.nx[iu]) * sy, jyv = (cam.ny[id] - cam.ny[iu]) * sy;
  float ground[3];
  bool have_ground = false;
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const double du = (i + 0.5) / n - 0.5, dv = (j + 0.5) / n - 0.5;
      const Vector3d d = view.R * Vector3d(x + jxu * du + jxv * dv, y + jyu * du + jyv * dv, 1);
      const Hit hit = Trace(view, here, d);
      float s[3];
      if (hit.prim < 0 && !hit.board) {
        // One soil sample per pixel: the soil is smooth at the pixel scale.
        if (!have_ground) {
          Ground(view.o, view.R * Vector3d(x, y, 1), view.light, ground);
          have_ground = true;
        }
        for (int c = 0; c < 3; ++c) s[c] = ground[c];
      } else {
        Radiance(view.o, d, hit, view.light, view.T_field_board, s);
      }
      for (int c = 0; c < 3; ++c) rgb[c] += s[c];
    }
  }
  for (int c = 0; c < 3; ++c) rgb[c] /= static_cast<float>(n * n);
}

void Renderer::Impl::Expose(const ShadeView& view, const float rgb[3], int u, int v, cv::Mat& raw) const {
  const CameraData& cam = view.cam;
  const SensorOptions& S = options.sensor;
  const size_t idx = static_cast<size_t>(v) * cam.model.width_px + u;
  const double x = cam.nx[idx], y = cam.ny[idx];
  const double vig = view.vig_power > 0 ? std::pow(1 / (1 + x * x + y * y), view.vig_power) : 1.0;
  const bool srgb = S.encoding == SensorOptions::Encoding::kSrgb;
  auto sample = [&](double value, int channel) -> uint8_t {
    double dn = value * view.exposure * vig;
    if (S.noise) {
      const double var = std::max(0.0, dn) * S.dn_per_electron + S.read_noise_dn * S.read_noise_dn;
      dn += std::sqrt(var) * HashNormal(Hash(view.noise_base, idx * 4 + channel));
    }
    if (srgb) dn = 255 * SrgbEncode(dn / 255);  // clamps to [0, 255]
    return static_cast<uint8_t>(std::clamp(std::lround(dn), 0L, 255L));
  };
  switch (cam.format) {
    case config::BAYER_RG8: {
      const int c = (v % 2 == 0) ? (u % 2 == 0 ? 0 : 1) : (u % 2 == 0 ? 1 : 2);
      raw.at<uint8_t>(v, u) = sample(rgb[c] * S.channel_gain[c], c);
      break;
    }
    case config::RGB8: {
      cv::Vec3b& px = raw.at<cv::Vec3b>(v, u);
      for (int c = 0; c < 3; ++c) px[c] = sample(rgb[c] * S.channel_gain[c], c);
      break;
    }
    default: {
      const double lum = 0.299 * rgb[0] * S.channel_gain[0] + 0.587 * rgb[1] * S.channel_gain[1] +
                         0.114 * rgb[2] * S.channel_gain[2];
      raw.at<uint8_t>(v, u) = sample(lum, 3);
    }
  }
}

void Renderer::Impl::Shade(const CameraData& cam, const Pose3& T_field_cam, const FrameLight& light,
                           const std::vector<Candidate>& candidates, const FrameState& frame, int camera,
                           int row_tile, const std::vector<std::vector<int>>& tiles, int tiles_x, cv::Mat& raw,
                           cv::Mat& labels) const {
  const int W = cam.model.width_px, H = cam.model.height_px;
  const ShadeView view = View(cam, T_field_cam, light, frame, camera);
  std::vector<int> here;
  for (int tx = 0; tx < tiles_x; ++tx) {
    const std::vector<int>& tile = tiles[row_tile * tiles_x + tx];
    for (int v = row_tile * kTile; v < std::min(H, (row_tile + 1) * kTile); ++v) {
      for (int u = tx * kTile; u < std::min(W, (tx + 1) * kTile); ++u) {
        here.clear();
        for (int ci : tile) {
          const Candidate& c = candidates[ci];
          if (u >= c.u0 && u <= c.u1 && v >= c.v0 && v <= c.v1) here.push_back(c.object);
        }
        const size_t idx = static_cast<size_t>(v) * W + u;
        const Vector3d centre = view.R * Vector3d(cam.nx[idx], cam.ny[idx], 1);
        // Supersample only where a ray of this pixel may touch an object: the centre ray against
        // the primitives grown by the pixel's footprint (a little more than half its diagonal).
        if (!here.empty() && !NearAnObject(view, here, centre)) here.clear();
        float rgb[3] = {0, 0, 0};
        uint16_t label = 0;
        if (here.empty()) {
          Ground(view.o, centre, light, rgb);
        } else {
          Supersample(view, here, u, v, rgb);
          if (!labels.empty()) {
            const Hit hit = Trace(view, here, centre);
            if (hit.prim >= 0) label = scene.objects[prims[hit.prim].object].id;
          }
        }
        if (!labels.empty()) labels.at<uint16_t>(v, u) = label;
        Expose(view, rgb, u, v, raw);
      }
    }
  }
}

Renderer::Renderer(const Scene& scene, const config::Rig& rig, const RenderOptions& options)
    : impl_(std::make_unique<Impl>(scene, options)) {
  const std::string problems = options.Problems();
  if (!problems.empty()) throw std::invalid_argument("sim::Renderer: " + problems);
  if (rig.camera_size() == 0) throw std::invalid_argument("sim::Renderer: rig has no cameras");
  Impl& m = *impl_;
  m.threads = options.threads > 0 ? options.threads : std::max(1u, std::thread::hardware_concurrency());
  for (size_t i = 0; i < scene.objects.size(); ++i) {
    const Object& obj = scene.objects[i];
    const int first = static_cast<int>(m.prims.size());
    for (const Primitive& p : obj.primitives) {
      Prim q;
      q.p0 = p.p0_field;
      const Vector3d axis = p.p1_field - p.p0_field;
      q.length = axis.norm();
      if (q.length < 1e-9) continue;
      q.a = axis / q.length;
      q.e1 = q.a.unitOrthogonal();
      q.e2 = q.a.cross(q.e1);
      q.r0 = p.r0_m;
      q.slope = (p.r1_m - p.r0_m) / q.length;
      q.cap0 = p.cap0;
      q.cap1 = p.cap1;
      q.part = p.part;
      q.object = static_cast<int>(i);
      // For spears, the axial distance from the base point (z = 0, or the butt) to p0.
      q.s_offset = (p.p0_field - obj.base_field).dot(q.a);
      m.prims.push_back(q);
    }
    m.object_prims.emplace_back(first, static_cast<int>(m.prims.size()));
  }
  m.by_x.resize(scene.objects.size());
  for (size_t i = 0; i < m.by_x.size(); ++i) m.by_x[i] = static_cast<int>(i);
  std::sort(m.by_x.begin(), m.by_x.end(), [&](int a, int b) {
    return scene.objects[a].bounds_field.center().x() < scene.objects[b].bounds_field.center().x();
  });
  for (int i : m.by_x) m.sorted_x.push_back(scene.objects[i].bounds_field.center().x());

  m.lamp_rgb = ColourTemperature(options.lighting.colour_temperature_k);
  m.daylight_rgb = ColourTemperature(options.lighting.daylight_temperature_k);
  m.sun_rgb = ColourTemperature(options.lighting.sun_temperature_k);
  // Lamp power such that the lamps' irradiance on level ground at the rig origin is 1.
  double sum = 0;
  for (const Lamp& l : options.lighting.lamps) {
    const double d2 = l.position_rig.squaredNorm(), cos = l.position_rig.z() / std::sqrt(d2);
    sum += l.power * cos * cos / d2;
  }
  m.lamp_norm = sum > 0 ? 1 / sum : 1;

  for (const config::Camera& c : rig.camera()) {
    CameraData cam;
    cam.model = ToCameraModel(c);
    cam.format = c.pixel_format();
    if (cam.format != config::BAYER_RG8 && cam.format != config::RGB8 && cam.format != config::MONO8) {
      throw std::invalid_argument("sim::Renderer: camera '" + c.id() + "' has no supported pixel format");
    }
    if (options.sensor.jpeg_quality > 0 && cam.format != config::RGB8) {
      throw std::invalid_argument("sim::Renderer: camera '" + c.id() + "': JPEG images need the RGB8 pixel format");
    }
    const int W = cam.model.width_px, H = cam.model.height_px;
    cam.nx.resize(static_cast<size_t>(W) * H);
    cam.ny.resize(cam.nx.size());
    ForRows(H, m.threads, [&](int v) {
      for (int u = 0; u < W; ++u) {
        const Eigen::Vector2d d((u - cam.model.cx_px) / cam.model.fx_px, (v - cam.model.cy_px) / cam.model.fy_px);
        const Eigen::Vector2d nrm = cam.model.Undistort(d);
        cam.nx[static_cast<size_t>(v) * W + u] = static_cast<float>(nrm.x());
        cam.ny[static_cast<size_t>(v) * W + u] = static_cast<float>(nrm.y());
      }
    });
    m.cameras.push_back(std::move(cam));
  }
}

Renderer::~Renderer() = default;

const Scene& Renderer::scene() const { return impl_->scene; }
const RenderOptions& Renderer::options() const { return impl_->options; }

CameraImage Renderer::Render(const FrameState& frame, int camera) const {
  const Impl& m = *impl_;
  if (camera < 0 || camera >= static_cast<int>(m.cameras.size())) {
    throw std::invalid_argument("sim::Renderer::Render: no camera " + std::to_string(camera));
  }
  if (static_cast<int>(frame.T_rig_cam.size()) != static_cast<int>(m.cameras.size())) {
    throw std::invalid_argument("sim::Renderer::Render: frame has " + std::to_string(frame.T_rig_cam.size()) +
                                " camera poses, rig has " + std::to_string(m.cameras.size()));
  }
  CameraImage out;
  if (camera < static_cast<int>(frame.delivered.size()) && !frame.delivered[camera]) return out;
  const CameraData& cam = m.cameras[camera];
  const int W = cam.model.width_px, H = cam.model.height_px;
  const Pose3 T_field_cam = frame.T_field_rig * frame.T_rig_cam[camera];
  const Pose3 T_cam_field = T_field_cam.inverse();
  const FrameLight light = m.Light(frame);

  // Projected bounding boxes of the objects near the camera (and of the board).
  std::vector<Candidate> candidates;
  // The box's edges, clipped to the half-space a little in front of the camera and sampled (the
  // lens distortion bends them); the bounding box of their projections contains the object's.
  auto project_box = [&](const std::array<Vector3d, 8>& corners_field, int object) {
    constexpr double kNear = 0.02;
    std::array<Vector3d, 8> c;
    for (int i = 0; i < 8; ++i) c[i] = T_cam_field * corners_field[i];
    double u0 = 1e9, v0 = 1e9, u1 = -1e9, v1 = -1e9;
    bool any = false;
    auto add = [&](const Vector3d& p) {
      const Eigen::Vector2d px = *cam.model.Project(p);
      u0 = std::min(u0, px.x());
      u1 = std::max(u1, px.x());
      v0 = std::min(v0, px.y());
      v1 = std::max(v1, px.y());
      any = true;
    };
    for (int a = 0; a < 8; ++a) {
      for (int bit = 1; bit < 8; bit <<= 1) {
        if (a & bit) continue;
        const int b = a | bit;
        constexpr int kSteps = 4;
        for (int k = 0; k < kSteps; ++k) {
          Vector3d p = c[a] + (c[b] - c[a]) * (static_cast<double>(k) / kSteps);
          Vector3d q = c[a] + (c[b] - c[a]) * (static_cast<double>(k + 1) / kSteps);
          if (p.z() < kNear && q.z() < kNear) continue;
          if (p.z() < kNear) p = p + (q - p) * ((kNear - p.z()) / (q.z() - p.z()));
          if (q.z() < kNear) q = q + (p - q) * ((kNear - q.z()) / (p.z() - q.z()));
          add(p);
          add(q);
        }
      }
    }
    if (!any) return;
    Candidate cand{object, 0, 0, 0, 0};
    cand.u0 = static_cast<int>(std::clamp(std::floor(u0) - 2, 0.0, W - 1.0 + 1));
    cand.v0 = static_cast<int>(std::clamp(std::floor(v0) - 2, 0.0, H - 1.0 + 1));
    cand.u1 = static_cast<int>(std::clamp(std::ceil(u1) + 2, -1.0, W - 1.0));
    cand.v1 = static_cast<int>(std::clamp(std::ceil(v1) + 2, -1.0, H - 1.0));
    if (cand.u0 <= cand.u1 && cand.v0 <= cand.v1) candidates.push_back(cand);
  };
  auto box_corners = [](const Eigen::AlignedBox3d& box, const Pose3& T) {
    std::array<Vector3d, 8> corners;
    for (int i = 0; i < 8; ++i) {
      corners[i] = T * Vector3d(i & 1 ? box.max().x() : box.min().x(), i & 2 ? box.max().y() : box.min().y(),
                                i & 4 ? box.max().z() : box.min().z());
    }
    return corners;
  };
  const Vector3d eye = T_field_cam.translation();
  const auto lo = std::lower_bound(m.sorted_x.begin(), m.sorted_x.end(), eye.x() - 3) - m.sorted_x.begin();
  const auto hi = std::upper_bound(m.sorted_x.begin(), m.sorted_x.end(), eye.x() + 3) - m.sorted_x.begin();
  for (auto i = lo; i < hi; ++i) {
    const Object& obj = m.scene.objects[m.by_x[i]];
    if (std::abs(obj.bounds_field.center().y() - eye.y()) > 3) continue;
    project_box(box_corners(obj.bounds_field, Pose3::Identity()), m.by_x[i]);
  }
  if (m.options.board && frame.T_rig_board) {
    const Board& b = *m.options.board;
    const Pose3 T_field_board = frame.T_field_rig * *frame.T_rig_board;
    const Eigen::AlignedBox3d box(Vector3d(-2 * b.square_m, -2 * b.square_m, 0),
                                  Vector3d((b.inner_cols + 1) * b.square_m, (b.inner_rows + 1) * b.square_m, 0));
    project_box(box_corners(box, T_field_board), -1);
  }
  const int tiles_x = (W + kTile - 1) / kTile, tiles_y = (H + kTile - 1) / kTile;
  std::vector<std::vector<int>> tiles(static_cast<size_t>(tiles_x) * tiles_y);
  for (size_t ci = 0; ci < candidates.size(); ++ci) {
    const Candidate& c = candidates[ci];
    for (int ty = c.v0 / kTile; ty <= c.v1 / kTile; ++ty) {
      for (int tx = c.u0 / kTile; tx <= c.u1 / kTile; ++tx) tiles[ty * tiles_x + tx].push_back(static_cast<int>(ci));
    }
  }

  out.raw = cv::Mat(H, W, cam.format == config::RGB8 ? CV_8UC3 : CV_8UC1);
  if (m.options.labels) out.labels = cv::Mat(H, W, CV_16UC1, cv::Scalar(0));
  ForRows(tiles_y, m.threads, [&](int ty) {
    m.Shade(cam, T_field_cam, light, candidates, frame, camera, ty, tiles, tiles_x, out.raw, out.labels);
  });
  if (m.options.sensor.jpeg_quality > 0) {
    // imencode takes B, G, R; the channel order only matters for the chroma subsampling.
    cv::Mat bgr;
    cv::cvtColor(out.raw, bgr, cv::COLOR_RGB2BGR);
    std::vector<uint8_t> jpeg;
    cv::imencode(".jpg", bgr, jpeg, {cv::IMWRITE_JPEG_QUALITY, m.options.sensor.jpeg_quality});
    cv::cvtColor(cv::imdecode(jpeg, cv::IMREAD_COLOR), out.raw, cv::COLOR_BGR2RGB);
  }
  return out;
}

std::vector<CameraImage> Renderer::RenderAll(const FrameState& frame) const {
  std::vector<CameraImage> images;
  for (int c = 0; c < static_cast<int>(impl_->cameras.size()); ++c) images.push_back(Render(frame, c));
  return images;
}

}  // namespace asparagus::sim
