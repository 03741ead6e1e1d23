// The simulated asparagus bed: objects as real geometry (truncated cones) on a procedural soil.
// Field frame: fixed to the ground, x along the bed, z up, the ground is the plane z = 0.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace asparagus::sim {

enum class ObjectKind : uint8_t { kUprightSpear = 1, kLeaningSpear, kLyingSpear, kWeed, kFernStalk, kHose };
enum class HarvestClass : uint8_t { kHarvest = 1, kDiscard, kLeave, kNever };
const char* Name(ObjectKind kind);
const char* Name(HarvestClass harvest);

// Which surface pattern a primitive carries.
enum class Part : uint8_t { kStem, kHead, kBlade, kStalk, kHose };

// A truncated cone along p0 -> p1 with radius r0 at p0 and r1 at p1 (a cylinder when equal, a cone
// when one is 0), optionally closed by flat disks; field frame, metres.
struct Primitive {
  Eigen::Vector3d p0_field;
  Eigen::Vector3d p1_field;
  double r0_m = 0;
  double r1_m = 0;
  bool cap0 = false;
  bool cap1 = false;
  Part part = Part::kStem;
};

// Linear reflectances (0..1) of an object's surface.
struct Appearance {
  std::array<float, 3> stem_rgb{0.3f, 0.45f, 0.15f};
  std::array<float, 3> head_rgb{0.3f, 0.4f, 0.2f};   // the scaly tip (bracts)
  std::array<float, 3> base_rgb{0.5f, 0.45f, 0.35f};  // the pale, often purple stem base
  float specular = 0.06f;                             // waxy sheen
};

struct Object {
  uint16_t id = 0;  // 1..65535, the label image value
  ObjectKind kind = ObjectKind::kUprightSpear;
  uint32_t clump_id = 0;  // 0: not in a clump
  // See sim/sim.proto (message Object) for the meaning of each field.
  Eigen::Vector3d base_field = Eigen::Vector3d::Zero();
  Eigen::Vector3d tip_field = Eigen::Vector3d::Zero();
  double length_m = 0;
  double height_m = 0;
  double lean_rad = 0;
  double lean_azimuth_rad = 0;
  double diameter_m = 0;
  HarvestClass harvest = HarvestClass::kNever;
  Appearance appearance;
  std::vector<Primitive> primitives;
  Eigen::AlignedBox3d bounds_field;  // of all primitives
};

// Soil texture: every field of it is a strength or density; 0 switches a component off.
struct SoilOptions {
  double wet_fraction = 0.3;     // share of the ground in wet (dark) patches
  double colour_variation = 1;   // large-scale hue and brightness variation
  double texture = 1;            // fine multi-scale brightness noise
  double clods = 1;              // clod relief (lit by the lamps)
  double stones_per_m2 = 8;
  double straw_per_m2 = 10;
  // 0: sandy-grey soil; 1: the red-brown of greenhouse photos (reflectance x 1.06, 0.88, 0.80).
  double redness = 0;
  // Reflectance of wet soil relative to dry (dark, slightly blue: R, G, B).
  std::array<float, 3> wet_reflectance{0.40f, 0.39f, 0.36f};
};

// Which colours spears and weeds are drawn from (sim/README.md lists the ranges).
enum class Palette : uint8_t {
  // Yellow-green to green stems, heads purple-tinged by amount u^2 (u uniform), pale bases,
  // weeds darker green than spears (the lab and farm presets).
  kClassic,
  // As measured on greenhouse photos: stems yellow-green, green, olive or blue-green (more blue
  // than kClassic), half the heads purple-tinged up to deep purple, pale, whitish or purple bases;
  // weeds and grass drawn from the spears' own stem colours (as saturated as spears).
  kField,
};

// How to populate a bed. Plants (spears, clumps) are placed along x with exponential gaps of
// mean `spacing_m`, in |y| < row_half_width_m; debris and weeds over |y| < bed_half_width_m.
struct SceneOptions {
  double x_min_m = -1.5;
  double x_max_m = 5;
  double row_half_width_m = 0.2;
  double bed_half_width_m = 0.6;
  double spacing_m = 0.12;
  // Relative weights of what a plant placement makes.
  double mix_upright = 0.6;
  double mix_leaning = 0.2;
  double mix_clump = 0.1;
  double mix_lying = 0.1;
  double weeds_per_m2 = 3;
  double fern_stalks_per_m2 = 2;
  // Tufts of grass: 5-14 long, thin, steep blades (labelled WEED).
  double grass_per_m2 = 0;
  // Green drip hoses lying along the bed (x) at these y, 16 mm thick (labelled HOSE).
  std::vector<double> hose_y_m;
  Palette palette = Palette::kClassic;
  // Standing spears: length distribution (2-40 cm, dense near both harvest boundaries).
  double min_length_m = 0.02;
  double max_length_m = 0.40;
  double min_diameter_m = 0.008;
  double max_diameter_m = 0.022;
  // Harvest rule for the truth (the rig's harvest window).
  double harvest_min_m = 0.20;
  double harvest_max_m = 0.25;
  SoilOptions soil;

  // Scales weeds, fern stalks, stones and straw together (0: clean bed).
  void SetClutter(double clutter);
  std::string Problems() const;  // empty when usable
};

// The named presets: "lab" (sparse, upright and leaning spears on clean soil), "farm" (dense,
// clumps, lying spears, weeds, fern, stones, straw, wet patches), "calib" (bare soil for a
// calibration-board sequence), and the colour stress presets "field*" (the farm's bed in the
// field palette with grass and a hose; field_wet: mostly wet soil, more weeds and grass).
// Throws std::invalid_argument naming the known presets.
SceneOptions ScenePreset(const std::string& name);
std::vector<std::string> PresetNames();
bool IsPreset(const std::string& name);

struct Scene {
  uint64_t seed = 0;
  SceneOptions options;
  std::vector<Object> objects;  // ids 1..n in order
};

// The same (options, seed) always gives the same scene. Throws std::invalid_argument for unusable
// options or more than 65535 objects.
Scene GenerateScene(const SceneOptions& options, uint64_t seed);

// Builds a standing spear (tapered stem, slightly swollen scaly head, conical apex) whose axis
// meets the ground at base_field (z = 0), leaning by lean_rad toward lean_azimuth_rad. Its
// harvest class follows [harvest_min_m, harvest_max_m]. Primitives and bounds are filled.
Object MakeSpear(uint16_t id, const Eigen::Vector3d& base_field, double length_m, double diameter_m,
                 double lean_rad, double lean_azimuth_rad, double harvest_min_m = 0.20,
                 double harvest_max_m = 0.25);

// Harvest class of a standing spear of `length_m`: harvest for min < length <= max.
HarvestClass ClassifyLength(double length_m, double harvest_min_m, double harvest_max_m);

// Recomputes an object's bounds from its primitives.
void UpdateBounds(Object& object);

}  // namespace asparagus::sim
