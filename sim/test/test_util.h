// Helpers shared by the simulator's tests.
#pragma once

#include <opencv2/core/mat.hpp>

#include <cstdint>

#include "sim/render.h"
#include "sim/rig.h"
#include "sim/scene.h"

namespace asparagus::sim::testing {

// FNV-1a over the pixel bytes (and size and type), to compare images.
inline uint64_t ImageHash(const cv::Mat& m) {
  uint64_t h = 1469598103934665603ull;
  auto mix = [&](uint64_t b) {
    h ^= b;
    h *= 1099511628211ull;
  };
  mix(static_cast<uint64_t>(m.rows));
  mix(static_cast<uint64_t>(m.cols));
  mix(static_cast<uint64_t>(m.type()));
  for (int r = 0; r < m.rows; ++r) {
    const uint8_t* p = m.ptr<uint8_t>(r);
    for (size_t i = 0; i < m.cols * m.elemSize(); ++i) mix(p[i]);
  }
  return h;
}

// A scene with one white spear and nothing else.
inline Scene OneSpear(const Eigen::Vector3d& base_field, double length_m, double diameter_m, double lean_rad = 0,
                      double azimuth_rad = 0) {
  Scene scene;
  scene.options.soil = SoilOptions{};
  Object spear = MakeSpear(1, base_field, length_m, diameter_m, lean_rad, azimuth_rad);
  spear.appearance.stem_rgb = spear.appearance.head_rgb = spear.appearance.base_rgb = {1, 1, 1};
  scene.objects.push_back(spear);
  return scene;
}

// Coverage rendering: unlit white objects on black ground, no noise.
inline RenderOptions CoverageOptions(int aa) {
  RenderOptions o;
  o.lighting.unlit = true;
  o.sensor.noise = false;
  o.plain_ground_rgb = std::array<float, 3>{0, 0, 0};
  o.aa_per_axis = aa;
  o.labels = true;
  return o;
}

inline RigOptions SmallRig(int width, int height, config::PixelFormat format = config::MONO8) {
  RigOptions o;
  o.width_px = width;
  o.height_px = height;
  o.pixel_format = format;
  return o;
}

}  // namespace asparagus::sim::testing
