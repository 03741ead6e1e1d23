#include "sim/soil.h"

#include <algorithm>
#include <cmath>

namespace asparagus::sim {
namespace {

inline uint32_t Lattice(int64_t ix, int64_t iy, uint32_t layer) {
  uint32_t h = static_cast<uint32_t>(ix) * 0x8DA6B343u + static_cast<uint32_t>(iy) * 0xD8163841u + layer * 0xCB1AB31Fu;
  h ^= h >> 16;
  h *= 0x7FEB352Du;
  h ^= h >> 15;
  h *= 0x846CA68Bu;
  h ^= h >> 16;
  return h;
}
inline float Unit(uint32_t h) { return static_cast<float>(h >> 8) * (1.0f / 16777216.0f); }
inline float Fade(float t) { return t * t * t * (t * (t * 6 - 15) + 10); }
inline float Smoothstep(float a, float b, float x) {
  const float t = std::clamp((x - a) / (b - a), 0.0f, 1.0f);
  return t * t * (3 - 2 * t);
}

// Value noise in [0, 1) with features of size `cell_m`.
inline float Noise(double x, double y, double cell_m, uint32_t layer) {
  const double inv = 1.0 / cell_m;  // constant-folded: cell_m is a literal at every call
  const double fx = x * inv, fy = y * inv;
  const double flx = std::floor(fx), fly = std::floor(fy);
  const int64_t ix = static_cast<int64_t>(flx), iy = static_cast<int64_t>(fly);
  const float tx = Fade(static_cast<float>(fx - flx)), ty = Fade(static_cast<float>(fy - fly));
  const float a = Unit(Lattice(ix, iy, layer)), b = Unit(Lattice(ix + 1, iy, layer));
  const float c = Unit(Lattice(ix, iy + 1, layer)), d = Unit(Lattice(ix + 1, iy + 1, layer));
  return (a + (b - a) * tx) + ((c + (d - c) * tx) - (a + (b - a) * tx)) * ty;
}

struct Cell {
  int64_t ix, iy;
  double x0, y0;  // cell corner
};
inline Cell CellOf(double x, double y, double size) {
  const double fx = std::floor(x / size), fy = std::floor(y / size);
  return {static_cast<int64_t>(fx), static_cast<int64_t>(fy), fx * size, fy * size};
}

}  // namespace

Soil::Soil(const SoilOptions& options, uint64_t seed)
    : o_(options), seed_(static_cast<uint32_t>(seed ^ (seed >> 32)) * 2654435761u) {
  wet_threshold_ = static_cast<float>(0.5 + 0.6 * (0.5 - std::clamp(o_.wet_fraction, 0.0, 1.0)));
  stone_chance_ = std::min(1.0, o_.stones_per_m2 * 0.01);  // 10 cm cells
  straw_per_cell_ = o_.straw_per_m2 * 0.01;
}

SoilSample Soil::At(double x, double y) const {
  const uint32_t s = seed_;
  // Large scale: dry/wet patches, hue between sandy and clay, brightness.
  const float m = 0.65f * Noise(x, y, 0.5, s + 1) + 0.35f * Noise(x, y, 0.17, s + 2);
  const float wet = o_.wet_fraction > 0 ? Smoothstep(wet_threshold_ - 0.05f, wet_threshold_ + 0.05f, m) : 0.0f;
  const float cv = static_cast<float>(o_.colour_variation);
  const float hue = 0.5f + cv * (Noise(x, y, 0.8, s + 3) - 0.5f);
  float rgb[3] = {0.45f + 0.05f * hue, 0.40f - 0.05f * hue, 0.34f - 0.08f * hue};
  const float bright = 1 + 0.5f * cv * (Noise(x, y, 0.3, s + 4) - 0.5f);
  const float tex = 0.4f * Noise(x, y, 0.06, s + 5) + 0.3f * Noise(x, y, 0.02, s + 6) +
                    0.2f * Noise(x, y, 0.007, s + 7) + 0.1f * Noise(x, y, 0.0025, s + 8);
  const float grain = 1 + static_cast<float>(o_.texture) * 0.7f * (tex - 0.5f);
  const std::array<float, 3>& wet_scale = o_.wet_reflectance;
  for (int c = 0; c < 3; ++c) rgb[c] *= bright * grain * (1 + wet * (wet_scale[c] - 1));
  if (o_.redness > 0) {
    const float r = static_cast<float>(o_.redness), red[3] = {1.06f, 0.88f, 0.80f};
    for (int c = 0; c < 3; ++c) rgb[c] *= 1 + r * (red[c] - 1);
  }
  SoilSample out{{rgb[0], rgb[1], rgb[2]}, {0, 0}};

  // Clods: domes on a 3.5 cm cellular pattern; their relief is what the lamps make visible.
  if (o_.clods > 0) {
    const double size = 0.035;
    const Cell c = CellOf(x, y, size);
    double best = 0, sx = 0, sy = 0;
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        const uint32_t h = Lattice(c.ix + dx, c.iy + dy, s + 11);
        if ((h & 0xFF) < 80) continue;  // not every cell holds a clod
        const double cx = c.x0 + (dx + Unit(h)) * size, cy = c.y0 + (dy + Unit(h * 747796405u + 1)) * size;
        const double r = size * (0.35 + 0.35 * Unit(h * 2891336453u + 7));
        const double ex = x - cx, ey = y - cy, d2 = ex * ex + ey * ey;
        if (d2 >= r * r) continue;
        const double height = 0.175 * r * (1 - d2 / (r * r));
        if (height > best) {
          best = height;
          sx = -0.35 * ex / r;
          sy = -0.35 * ey / r;
        }
      }
    }
    out.slope[0] = static_cast<float>(o_.clods * sx);
    out.slope[1] = static_cast<float>(o_.clods * sy);
  }

  // Stones: at most one per 10 cm cell, kept inside its cell.
  if (stone_chance_ > 0) {
    const double size = 0.1;
    const Cell c = CellOf(x, y, size);
    const uint32_t h = Lattice(c.ix, c.iy, s + 21);
    if (Unit(h) < stone_chance_) {
      const uint32_t h2 = h * 747796405u + 3, h3 = h2 * 2891336453u + 5, h4 = h3 * 747796405u + 9;
      const double r = 0.005 + 0.015 * Unit(h2);
      const double cx = c.x0 + 0.02 + Unit(h3) * (size - 0.04), cy = c.y0 + 0.02 + Unit(h4) * (size - 0.04);
      const double angle = 6.2831853 * Unit(h4 * 2891336453u + 1), aspect = 0.6 + 0.4 * Unit(h2 * 3u + 1);
      const double ca = std::cos(angle), sa = std::sin(angle);
      const double u = ((x - cx) * ca + (y - cy) * sa) / r, v = (-(x - cx) * sa + (y - cy) * ca) / (r * aspect);
      const double q = u * u + v * v;
      if (q < 1.1) {
        const float cover = Smoothstep(1.1f, 0.9f, static_cast<float>(q));
        const float shade = 0.75f + 0.5f * Unit(h3 * 3u + 11);
        const float stone[3] = {0.56f * shade, 0.53f * shade, 0.49f * shade};
        for (int k = 0; k < 3; ++k) out.rgb[k] += cover * (stone[k] - out.rgb[k]);
        const double z = std::sqrt(std::max(0.05, 1 - q));
        const double gu = -u / z * 0.6, gv = -v / z * 0.6 / aspect;  // dome slopes in stone axes
        out.slope[0] += cover * static_cast<float>(gu * ca - gv * sa);
        out.slope[1] += cover * static_cast<float>(gu * sa + gv * ca);
      }
    }
  }

  // Straw: thin pale segments up to 12 cm long, from 10 cm cells and their neighbours.
  if (straw_per_cell_ > 0) {
    const double size = 0.1;
    const Cell c = CellOf(x, y, size);
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        uint32_t h = Lattice(c.ix + dx, c.iy + dy, s + 31);
        const int count = static_cast<int>(straw_per_cell_ + Unit(h));
        for (int k = 0; k < count; ++k) {
          h = h * 747796405u + 2891336453u;
          const uint32_t h2 = Lattice(h, k, s + 32), h3 = Lattice(h2, k, s + 33);
          const double cx = c.x0 + (dx + Unit(h)) * size, cy = c.y0 + (dy + Unit(h2)) * size;
          const double angle = 3.14159265 * Unit(h3), half_len = 0.015 + 0.045 * Unit(h3 * 3u + 1);
          const double half_w = 0.0007 + 0.0008 * Unit(h2 * 5u + 1);
          const double ux = std::cos(angle), uy = std::sin(angle);
          const double ex = x - cx, ey = y - cy;
          const double along = std::clamp(ex * ux + ey * uy, -half_len, half_len);
          const double across = -ex * uy + ey * ux;
          const double px = ex - along * ux, py = ey - along * uy;
          const double d = std::sqrt(px * px + py * py);
          if (d > half_w + 0.0003) continue;
          const float cover = Smoothstep(static_cast<float>(half_w + 0.0003), static_cast<float>(half_w - 0.0003),
                                         static_cast<float>(d));
          const float shade = 0.6f + 0.5f * Unit(h3 * 7u + 3);
          const float straw[3] = {0.78f * shade, 0.68f * shade, 0.42f * shade};
          for (int j = 0; j < 3; ++j) out.rgb[j] += cover * (straw[j] - out.rgb[j]);
          // Round cross-section: slope across the straw.
          const double t = std::clamp(across / half_w, -0.95, 0.95), slope = -t / std::sqrt(1 - t * t);
          out.slope[0] += cover * static_cast<float>(slope * -uy);
          out.slope[1] += cover * static_cast<float>(slope * ux);
        }
      }
    }
  }
  return out;
}

}  // namespace asparagus::sim
