// Procedural soil of the field (internal to the simulator): reflectance and relief of the ground
// plane z = 0 as a function of the field position, from the scene seed.
#pragma once

#include <cstdint>

#include "sim/scene.h"

namespace asparagus::sim {

struct SoilSample {
  float rgb[3];    // linear reflectance
  float slope[2];  // dz/dx, dz/dy of the relief: the normal is (-slope_x, -slope_y, 1) normalised
};

class Soil {
 public:
  Soil(const SoilOptions& options, uint64_t seed);
  // At field position (x, y), metres. Smooth below 2 mm, so one sample per pixel does not alias
  // at the rig's ~0.5 mm per pixel.
  SoilSample At(double x_m, double y_m) const;

 private:
  SoilOptions o_;
  uint32_t seed_;
  float wet_threshold_;
  double stone_chance_;
  double straw_per_cell_;
};

}  // namespace asparagus::sim
