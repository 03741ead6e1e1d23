#include "sim/scene.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "sim/random.h"

namespace asparagus::sim {
namespace {

constexpr double kDeg = M_PI / 180;

using Rgb = std::array<float, 3>;

Rgb Mix(const Rgb& a, const Rgb& b, double t) {
  return {static_cast<float>(a[0] + (b[0] - a[0]) * t), static_cast<float>(a[1] + (b[1] - a[1]) * t),
          static_cast<float>(a[2] + (b[2] - a[2]) * t)};
}
Rgb Scale(const Rgb& a, double s) {
  return {static_cast<float>(a[0] * s), static_cast<float>(a[1] * s), static_cast<float>(a[2] * s)};
}

Eigen::Vector3d Direction(double lean_rad, double azimuth_rad) {
  return {std::sin(lean_rad) * std::cos(azimuth_rad), std::sin(lean_rad) * std::sin(azimuth_rad),
          std::cos(lean_rad)};
}

// Stem, swollen scaly head and conical apex along `axis` from `butt`; `below_m` extends the stem
// under the ground so that a leaning stem meets the soil without a gap.
std::vector<Primitive> SpearPrimitives(const Eigen::Vector3d& butt, const Eigen::Vector3d& axis,
                                       double length_m, double radius_m, double below_m, bool cut_end) {
  const double head = std::clamp(0.15 * length_m, std::min(0.01, 0.5 * length_m), 0.045);
  const double apex = 0.35 * head;
  std::vector<Primitive> prims(3);
  prims[0] = {butt - below_m * axis, butt + (length_m - head) * axis, radius_m, 0.92 * radius_m,
              cut_end, false, Part::kStem};
  prims[1] = {prims[0].p1_field, butt + (length_m - apex) * axis, 0.92 * radius_m, 0.97 * radius_m,
              false, false, Part::kHead};
  prims[2] = {prims[1].p1_field, butt + length_m * axis, 0.97 * radius_m, 0, false, false, Part::kHead};
  return prims;
}

Appearance SpearAppearance(Rng& rng) {
  const Rgb yellow_green{0.46f, 0.55f, 0.16f}, green{0.21f, 0.42f, 0.13f};
  const Rgb purple{0.33f, 0.20f, 0.27f}, pale{0.62f, 0.58f, 0.42f}, pale_purple{0.55f, 0.40f, 0.45f};
  const double purple_amount = std::pow(rng.Uniform(), 2.0);
  const double brightness = rng.Uniform(0.85, 1.15);
  Appearance a;
  a.stem_rgb = Scale(Mix(yellow_green, green, rng.Uniform()), brightness);
  a.head_rgb = Mix(Scale(a.stem_rgb, 0.9), purple, 0.25 + 0.6 * purple_amount);
  a.base_rgb = Mix(pale, pale_purple, purple_amount);
  a.specular = static_cast<float>(rng.Uniform(0.03, 0.10));
  return a;
}

// Palette::kField (sim/README.md): the anchors are linear reflectances.
const std::array<Rgb, 4> kFieldStems = {Rgb{0.36f, 0.42f, 0.17f}, Rgb{0.22f, 0.34f, 0.15f},
                                        Rgb{0.30f, 0.32f, 0.18f}, Rgb{0.19f, 0.31f, 0.22f}};

Rgb FieldStem(Rng& rng) {
  const Rgb& a = kFieldStems[rng.Index(4)];
  const Rgb& b = kFieldStems[rng.Index(4)];
  return Scale(Mix(a, b, rng.Uniform()), rng.Uniform(0.75, 1.2));
}

Appearance FieldSpearAppearance(Rng& rng) {
  const Rgb deep_purple{0.16f, 0.06f, 0.15f}, pale{0.62f, 0.58f, 0.45f}, whitish{0.70f, 0.68f, 0.58f},
      purple_base{0.45f, 0.28f, 0.36f};
  // Half the heads are purple-tinged (mostly of magenta hue), up to deep purple; the others green
  // with at most a trace.
  const double purple = rng.Chance(0.5) ? rng.Uniform(0.55, 1.0) : rng.Uniform(0.0, 0.15);
  Appearance a;
  a.stem_rgb = FieldStem(rng);
  a.head_rgb = Mix(Scale(a.stem_rgb, 0.9), deep_purple, purple);
  a.base_rgb = Mix(Mix(pale, whitish, rng.Uniform()), purple_base, purple * rng.Uniform());
  a.specular = static_cast<float>(rng.Uniform(0.03, 0.12));
  return a;
}

double SampleLength(Rng& rng, const SceneOptions& o) {
  const double u = rng.Uniform();
  double length;
  if (u < 0.35) {
    length = rng.Normal(0.20, 0.018);
  } else if (u < 0.65) {
    length = rng.Normal(0.25, 0.018);
  } else {
    length = rng.Uniform(o.min_length_m, o.max_length_m);
  }
  return std::clamp(length, o.min_length_m, o.max_length_m);
}

void SetSpearTruth(Object& obj, const Eigen::Vector3d& base, const Eigen::Vector3d& axis, double length_m) {
  obj.base_field = base;
  obj.tip_field = base + length_m * axis;
  obj.length_m = length_m;
  obj.height_m = obj.tip_field.z();
  obj.lean_rad = std::acos(std::clamp(axis.z(), -1.0, 1.0));
  obj.lean_azimuth_rad = std::atan2(axis.y(), axis.x());
}

class Builder {
 public:
  Builder(const SceneOptions& o, uint64_t seed) : o_(o), rng_(seed) {}

  Scene Build(uint64_t seed) {
    Scene scene;
    scene.seed = seed;
    scene.options = o_;
    const double total = o_.mix_upright + o_.mix_leaning + o_.mix_clump + o_.mix_lying;
    for (double x = o_.x_min_m + rng_.Uniform() * o_.spacing_m; x < o_.x_max_m;
         x += -std::log(1 - rng_.Uniform()) * o_.spacing_m) {
      const double y = std::clamp(rng_.Normal(0, 0.5 * o_.row_half_width_m), -o_.row_half_width_m,
                                  o_.row_half_width_m);
      const double pick = rng_.Uniform() * total;
      if (pick < o_.mix_upright) {
        Add(scene, Standing(x, y, std::abs(rng_.Normal(0, 1.5 * kDeg)), rng_.Uniform(-M_PI, M_PI), 0));
      } else if (pick < o_.mix_upright + o_.mix_leaning) {
        Add(scene, Standing(x, y, rng_.Uniform(5, 25) * kDeg, rng_.Uniform(-M_PI, M_PI), 0));
      } else if (pick < o_.mix_upright + o_.mix_leaning + o_.mix_clump) {
        Clump(scene, x, y);
      } else {
        Add(scene, Lying(x, rng_.Uniform(-o_.bed_half_width_m, o_.bed_half_width_m)));
      }
    }
    const double area = (o_.x_max_m - o_.x_min_m) * 2 * o_.bed_half_width_m;
    const int weeds = static_cast<int>(std::floor(o_.weeds_per_m2 * area + rng_.Uniform()));
    for (int i = 0; i < weeds; ++i) Add(scene, Weed(RandomBedPoint()));
    const int ferns = static_cast<int>(std::floor(o_.fern_stalks_per_m2 * area + rng_.Uniform()));
    for (int i = 0; i < ferns; ++i) Add(scene, Fern(RandomBedPoint()));
    // Drawn after everything else, so that presets without them keep their scenes.
    if (o_.grass_per_m2 > 0) {
      const int tufts = static_cast<int>(std::floor(o_.grass_per_m2 * area + rng_.Uniform()));
      for (int i = 0; i < tufts; ++i) Add(scene, Grass(RandomBedPoint()));
    }
    for (const double y : o_.hose_y_m) Hose(scene, y);
    return scene;
  }

 private:
  Eigen::Vector2d RandomBedPoint() {
    return {rng_.Uniform(o_.x_min_m, o_.x_max_m), rng_.Uniform(-o_.bed_half_width_m, o_.bed_half_width_m)};
  }

  void Add(Scene& scene, Object obj) {
    if (scene.objects.size() >= 65535) {
      throw std::invalid_argument("sim::GenerateScene: more than 65535 objects; shorten the bed or reduce density");
    }
    obj.id = static_cast<uint16_t>(scene.objects.size() + 1);
    UpdateBounds(obj);
    scene.objects.push_back(std::move(obj));
  }

  Object Standing(double x, double y, double lean, double azimuth, uint32_t clump) {
    const double length = SampleLength(rng_, o_);
    const double diameter = rng_.Uniform(o_.min_diameter_m, o_.max_diameter_m);
    Object obj = MakeSpear(0, {x, y, 0}, length, diameter, lean, azimuth, o_.harvest_min_m, o_.harvest_max_m);
    obj.appearance = SpearColours();
    obj.clump_id = clump;
    return obj;
  }

  void Clump(Scene& scene, double x, double y) {
    const uint32_t clump = ++clumps_;
    const int n = 2 + rng_.Index(3);
    for (int i = 0; i < n; ++i) {
      // Within 2.5 cm of the centre, so any two bases are within 5 cm.
      const double r = 0.025 * std::sqrt(rng_.Uniform()), phi = rng_.Uniform(-M_PI, M_PI);
      const double lean = rng_.Uniform(2, 15) * kDeg;
      Add(scene, Standing(x + r * std::cos(phi), y + r * std::sin(phi), lean, phi + rng_.Normal(0, 0.3), clump));
    }
  }

  Object Lying(double x, double y) {
    Object obj;
    obj.kind = ObjectKind::kLyingSpear;
    obj.harvest = HarvestClass::kNever;
    const double length = rng_.Uniform(0.05, 0.25);
    const double radius = 0.5 * rng_.Uniform(o_.min_diameter_m, o_.max_diameter_m);
    const double azimuth = rng_.Uniform(-M_PI, M_PI);
    const Eigen::Vector3d axis(std::cos(azimuth), std::sin(azimuth), 0);
    const Eigen::Vector3d butt(x, y, radius);
    obj.primitives = SpearPrimitives(butt, axis, length, radius, 0, true);
    SetSpearTruth(obj, butt, axis, length);
    obj.diameter_m = 2 * radius;
    obj.appearance = SpearColours();
    obj.appearance.stem_rgb = Scale(obj.appearance.stem_rgb, 0.9);
    return obj;
  }

  // A tuft of thin blades (cones) from one point: weeds and grass.
  struct TuftShape {
    int min_blades, extra_blades;
    double min_radius_m, max_radius_m, min_elevation_deg, max_elevation_deg, min_length_m, max_length_m;
  };
  Object Tuft(const Eigen::Vector2d& at, const TuftShape& t) {
    Object obj;
    obj.kind = ObjectKind::kWeed;
    obj.harvest = HarvestClass::kNever;
    const Eigen::Vector3d base(at.x(), at.y(), 0);
    const int blades = t.min_blades + rng_.Index(t.extra_blades);
    const double radius = rng_.Uniform(t.min_radius_m, t.max_radius_m);
    double tallest = -1;
    for (int i = 0; i < blades; ++i) {
      const double elevation = rng_.Uniform(t.min_elevation_deg, t.max_elevation_deg) * kDeg;
      const double azimuth = rng_.Uniform(-M_PI, M_PI);
      const double length = rng_.Uniform(t.min_length_m, t.max_length_m);
      const Eigen::Vector3d dir = Direction(M_PI / 2 - elevation, azimuth);
      obj.primitives.push_back({base - 0.003 * dir, base + length * dir, radius, 0, false, false, Part::kBlade});
      if ((length * dir).z() > tallest) {
        tallest = (length * dir).z();
        SetSpearTruth(obj, base, dir, length);
      }
    }
    obj.diameter_m = 2 * radius;
    return obj;
  }

  Object Weed(const Eigen::Vector2d& at) {
    Object obj = Tuft(at, {3, 6, 0.0008, 0.0016, 20, 75, 0.03, 0.12});
    const Rgb dark{0.12f, 0.28f, 0.08f}, light{0.22f, 0.40f, 0.13f};
    const Rgb colour = o_.palette == Palette::kField ? FieldStem(rng_) : Mix(dark, light, rng_.Uniform());
    obj.appearance.stem_rgb = obj.appearance.head_rgb = obj.appearance.base_rgb = colour;
    obj.appearance.specular = 0.04f;
    return obj;
  }

  // Long thin blades, steeper than a weed's: lines in the image as thin as a spear.
  Object Grass(const Eigen::Vector2d& at) {
    Object obj = Tuft(at, {5, 10, 0.0006, 0.0015, 45, 85, 0.06, 0.25});
    obj.appearance.stem_rgb = obj.appearance.head_rgb = obj.appearance.base_rgb = Scale(FieldStem(rng_), 1.1);
    obj.appearance.specular = 0.05f;
    return obj;
  }

  Appearance SpearColours() {
    return o_.palette == Palette::kField ? FieldSpearAppearance(rng_) : SpearAppearance(rng_);
  }

  // A hose along the whole bed at y, in 0.25 m pieces (each its own object, so that each has a
  // small bounding box).
  void Hose(Scene& scene, double y) {
    constexpr double kRadius = 0.008, kPiece = 0.25;
    const Rgb green{0.07f, 0.20f, 0.08f};
    for (double x = o_.x_min_m; x < o_.x_max_m; x += kPiece) {
      Object obj;
      obj.kind = ObjectKind::kHose;
      obj.harvest = HarvestClass::kNever;
      const Eigen::Vector3d butt(x, y, kRadius), axis = Eigen::Vector3d::UnitX();
      obj.primitives.push_back({butt, butt + kPiece * axis, kRadius, kRadius, false, false, Part::kHose});
      SetSpearTruth(obj, butt, axis, kPiece);
      obj.diameter_m = 2 * kRadius;
      obj.appearance.stem_rgb = obj.appearance.head_rgb = obj.appearance.base_rgb = green;
      obj.appearance.specular = 0.15f;
      Add(scene, std::move(obj));
    }
  }

  Object Fern(const Eigen::Vector2d& at) {
    Object obj;
    obj.kind = ObjectKind::kFernStalk;
    obj.harvest = HarvestClass::kNever;
    const double radius = rng_.Uniform(0.001, 0.0025), length = rng_.Uniform(0.08, 0.30);
    const double azimuth = rng_.Uniform(-M_PI, M_PI);
    const Eigen::Vector3d axis(std::cos(azimuth), std::sin(azimuth), 0);
    const Eigen::Vector3d butt(at.x(), at.y(), radius);
    obj.primitives.push_back({butt, butt + length * axis, radius, 0.7 * radius, true, true, Part::kStalk});
    const int branches = 2 + rng_.Index(4);
    for (int i = 0; i < branches; ++i) {
      const Eigen::Vector3d from = butt + rng_.Uniform(0.2, 0.9) * length * axis;
      const double side = (rng_.Chance(0.5) ? 1 : -1) * rng_.Uniform(30, 60) * kDeg;
      const Eigen::Vector3d dir(std::cos(azimuth + side), std::sin(azimuth + side), 0);
      obj.primitives.push_back({from, from + rng_.Uniform(0.02, 0.08) * dir, 0.6 * radius, 0.3 * radius,
                                false, true, Part::kStalk});
    }
    SetSpearTruth(obj, butt, axis, length);
    obj.diameter_m = 2 * radius;
    const Rgb dry{0.56f, 0.46f, 0.28f}, greenish{0.36f, 0.39f, 0.20f};
    obj.appearance.stem_rgb = obj.appearance.head_rgb = obj.appearance.base_rgb = Mix(dry, greenish, rng_.Uniform());
    obj.appearance.specular = 0.02f;
    return obj;
  }

  const SceneOptions& o_;
  Rng rng_;
  uint32_t clumps_ = 0;
};

}  // namespace

const char* Name(ObjectKind kind) {
  switch (kind) {
    case ObjectKind::kUprightSpear: return "upright_spear";
    case ObjectKind::kLeaningSpear: return "leaning_spear";
    case ObjectKind::kLyingSpear: return "lying_spear";
    case ObjectKind::kWeed: return "weed";
    case ObjectKind::kFernStalk: return "fern_stalk";
    case ObjectKind::kHose: return "hose";
  }
  return "unknown";
}

const char* Name(HarvestClass harvest) {
  switch (harvest) {
    case HarvestClass::kHarvest: return "harvest";
    case HarvestClass::kDiscard: return "discard";
    case HarvestClass::kLeave: return "leave";
    case HarvestClass::kNever: return "never";
  }
  return "unknown";
}

void SceneOptions::SetClutter(double clutter) {
  weeds_per_m2 = 3 * clutter;
  fern_stalks_per_m2 = 2 * clutter;
  soil.stones_per_m2 = 8 * clutter;
  soil.straw_per_m2 = 10 * clutter;
}

std::string SceneOptions::Problems() const {
  std::ostringstream out;
  if (!(x_max_m > x_min_m)) out << "x_max_m must be greater than x_min_m\n";
  if (x_max_m - x_min_m > 1000) out << "bed longer than 1000 m\n";
  if (!(spacing_m >= 0.01)) out << "spacing_m must be >= 0.01 m, is " << spacing_m << "\n";
  if (!(row_half_width_m >= 0) || !(bed_half_width_m >= row_half_width_m)) {
    out << "need 0 <= row_half_width_m <= bed_half_width_m\n";
  }
  for (double m : {mix_upright, mix_leaning, mix_clump, mix_lying}) {
    if (!(m >= 0)) out << "mix weights must be >= 0\n";
  }
  if (!(mix_upright + mix_leaning + mix_clump + mix_lying > 0)) out << "mix weights must not all be 0\n";
  if (!(weeds_per_m2 >= 0) || !(fern_stalks_per_m2 >= 0) || !(grass_per_m2 >= 0)) out << "densities must be >= 0\n";
  for (double y : hose_y_m) {
    if (!(std::abs(y) <= bed_half_width_m)) out << "hose_y_m must lie on the bed (|y| <= bed_half_width_m)\n";
  }
  if (!(soil.redness >= 0 && soil.redness <= 1)) out << "soil.redness must be 0..1\n";
  if (!(min_length_m > 0 && max_length_m >= min_length_m)) out << "need 0 < min_length_m <= max_length_m\n";
  if (!(min_diameter_m > 0 && max_diameter_m >= min_diameter_m)) out << "need 0 < min_diameter_m <= max_diameter_m\n";
  if (!(harvest_max_m > harvest_min_m)) out << "harvest_max_m must be greater than harvest_min_m\n";
  return out.str();
}

std::vector<std::string> PresetNames() {
  return {"lab", "farm", "calib", "field", "field_warm", "field_cold", "field_sun", "field_wet", "field_srgb",
          "field_jpeg"};
}

SceneOptions ScenePreset(const std::string& name) {
  SceneOptions o;
  if (name == "farm") return o;
  if (name.rfind("field", 0) == 0 && IsPreset(name)) {
    // The farm's bed in the colours of greenhouse photos, with grass and a drip hose.
    o.palette = Palette::kField;
    o.soil.redness = 1;
    o.grass_per_m2 = 3;
    o.hose_y_m = {0.16};
    if (name == "field_wet") {  // wet dark soil, weedy
      o.soil.wet_fraction = 0.85;
      o.soil.wet_reflectance = {0.30f, 0.30f, 0.29f};
      o.weeds_per_m2 = 8;
      o.grass_per_m2 = 8;
    }
    return o;
  }
  if (name == "lab") {
    o.spacing_m = 0.25;
    o.row_half_width_m = 0.25;
    o.mix_upright = 0.75;
    o.mix_leaning = 0.25;
    o.mix_clump = 0;
    o.mix_lying = 0;
    o.SetClutter(0);
    o.soil.wet_fraction = 0;
    o.soil.colour_variation = 0.4;
    o.soil.clods = 0.5;
    o.soil.stones_per_m2 = 2;
    return o;
  }
  if (name == "calib") {
    o = ScenePreset("lab");
    o.mix_upright = 1;
    o.spacing_m = 1000;  // effectively no spears
    o.x_min_m = 1e3 - 1;
    o.x_max_m = 1e3;
    return o;
  }
  std::string known;
  for (const std::string& n : PresetNames()) known += " " + n;
  if (IsPreset(name)) throw std::logic_error("ScenePreset: preset '" + name + "' has no scene");
  throw std::invalid_argument("unknown preset '" + name + "'; known:" + known);
}

bool IsPreset(const std::string& name) {
  const std::vector<std::string> names = PresetNames();
  return std::find(names.begin(), names.end(), name) != names.end();
}

HarvestClass ClassifyLength(double length_m, double harvest_min_m, double harvest_max_m) {
  if (length_m > harvest_max_m) return HarvestClass::kDiscard;
  if (length_m > harvest_min_m) return HarvestClass::kHarvest;
  return HarvestClass::kLeave;
}

Object MakeSpear(uint16_t id, const Eigen::Vector3d& base_field, double length_m, double diameter_m,
                 double lean_rad, double lean_azimuth_rad, double harvest_min_m, double harvest_max_m) {
  Object obj;
  obj.id = id;
  obj.kind = lean_rad < 5 * kDeg ? ObjectKind::kUprightSpear : ObjectKind::kLeaningSpear;
  const Eigen::Vector3d axis = Direction(lean_rad, lean_azimuth_rad);
  const Eigen::Vector3d base(base_field.x(), base_field.y(), 0);
  obj.primitives = SpearPrimitives(base, axis, length_m, 0.5 * diameter_m, 0.02, false);
  SetSpearTruth(obj, base, axis, length_m);
  obj.lean_rad = lean_rad;
  obj.lean_azimuth_rad = lean_azimuth_rad;
  obj.diameter_m = diameter_m;
  obj.harvest = ClassifyLength(length_m, harvest_min_m, harvest_max_m);
  UpdateBounds(obj);
  return obj;
}

void UpdateBounds(Object& object) {
  object.bounds_field.setEmpty();
  for (const Primitive& p : object.primitives) {
    const double r = std::max(p.r0_m, p.r1_m);
    const Eigen::Vector3d pad(r, r, r);
    object.bounds_field.extend(p.p0_field - pad).extend(p.p0_field + pad);
    object.bounds_field.extend(p.p1_field - pad).extend(p.p1_field + pad);
  }
}

Scene GenerateScene(const SceneOptions& options, uint64_t seed) {
  const std::string problems = options.Problems();
  if (!problems.empty()) throw std::invalid_argument("sim::GenerateScene: " + problems);
  return Builder(options, seed).Build(seed);
}

}  // namespace asparagus::sim
