#include "sim/scene.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>

namespace asparagus::sim {
namespace {

bool Standing(const Object& o) { return o.kind == ObjectKind::kUprightSpear || o.kind == ObjectKind::kLeaningSpear; }

TEST(GenerateScene, SameSeedSameSceneOtherSeedOther) {
  const SceneOptions o = ScenePreset("farm");
  const Scene a = GenerateScene(o, 7), b = GenerateScene(o, 7), c = GenerateScene(o, 8);
  ASSERT_EQ(a.objects.size(), b.objects.size());
  for (size_t i = 0; i < a.objects.size(); ++i) {
    EXPECT_EQ(a.objects[i].base_field, b.objects[i].base_field);
    EXPECT_EQ(a.objects[i].length_m, b.objects[i].length_m);
  }
  EXPECT_NE(a.objects[0].base_field, c.objects[0].base_field);
}

TEST(GenerateScene, FarmHasEveryKindWithinTheStatedRanges) {
  const Scene scene = GenerateScene(ScenePreset("farm"), 3);
  std::map<ObjectKind, int> kinds;
  std::map<uint32_t, std::vector<const Object*>> clumps;
  int near_boundary = 0, standing = 0;
  for (size_t i = 0; i < scene.objects.size(); ++i) {
    const Object& o = scene.objects[i];
    EXPECT_EQ(o.id, i + 1);
    ++kinds[o.kind];
    if (o.clump_id) clumps[o.clump_id].push_back(&o);
    if (Standing(o)) {
      ++standing;
      EXPECT_GE(o.length_m, 0.02);
      EXPECT_LE(o.length_m, 0.40);
      EXPECT_GE(o.diameter_m, 0.008);
      EXPECT_LE(o.diameter_m, 0.022);
      EXPECT_LE(o.lean_rad, 25 * M_PI / 180 + 1e-12);
      EXPECT_NEAR(o.base_field.z(), 0, 1e-12);
      EXPECT_NEAR((o.tip_field - o.base_field).norm(), o.length_m, 1e-12);
      EXPECT_EQ(o.harvest, ClassifyLength(o.length_m, 0.20, 0.25));
      if (std::abs(o.length_m - 0.20) < 0.02 || std::abs(o.length_m - 0.25) < 0.02) ++near_boundary;
    } else {
      EXPECT_EQ(o.harvest, HarvestClass::kNever) << Name(o.kind);
    }
  }
  for (ObjectKind k : {ObjectKind::kUprightSpear, ObjectKind::kLeaningSpear, ObjectKind::kLyingSpear,
                       ObjectKind::kWeed, ObjectKind::kFernStalk}) {
    EXPECT_GT(kinds[k], 0) << Name(k);
  }
  ASSERT_FALSE(clumps.empty());
  for (const auto& [id, members] : clumps) {
    EXPECT_GE(members.size(), 2u);
    EXPECT_LE(members.size(), 4u);
    for (const Object* a : members) {
      for (const Object* b : members) EXPECT_LE((a->base_field - b->base_field).norm(), 0.05);
    }
  }
  // Dense around the decision boundaries: well over the ~20% a uniform 2-40 cm spread would give.
  EXPECT_GT(static_cast<double>(near_boundary) / standing, 0.5);
}

// The field palette (sim/README.md): half the heads purple-tinged, grass among the weeds, a
// hose along the bed; the classic palette keeps purple-tinged heads rare.
TEST(GenerateScene, FieldPaletteHasPurpleHeadsGrassAndAHose) {
  auto purple_share = [](const Scene& scene) {
    int spears = 0, purple = 0;
    for (const Object& o : scene.objects) {
      if (!Standing(o)) continue;
      ++spears;
      // Purple: red and blue above green (a magenta hue).
      const auto& h = o.appearance.head_rgb;
      purple += h[0] > h[1] && h[2] > h[1];
    }
    return static_cast<double>(purple) / spears;
  };
  SceneOptions field = ScenePreset("field");
  field.x_max_m = 30;
  const Scene scene = GenerateScene(field, 4);
  EXPECT_NEAR(purple_share(scene), 0.45, 0.1);  // the photos: about half
  SceneOptions farm = ScenePreset("farm");
  farm.x_max_m = 30;
  EXPECT_LT(purple_share(GenerateScene(farm, 4)), 0.07);  // as the issue measured
  int hose_pieces = 0;
  double hose_length = 0;
  for (const Object& o : scene.objects) {
    if (o.kind != ObjectKind::kHose) continue;
    ++hose_pieces;
    hose_length += o.length_m;
    EXPECT_DOUBLE_EQ(o.base_field.y(), 0.16);
  }
  EXPECT_NEAR(hose_length, field.x_max_m - field.x_min_m, 0.25);
  EXPECT_GT(hose_pieces, 100);
}

TEST(ClassifyLength, FollowsTheHarvestWindow) {
  EXPECT_EQ(ClassifyLength(0.20, 0.20, 0.25), HarvestClass::kLeave);
  EXPECT_EQ(ClassifyLength(0.2001, 0.20, 0.25), HarvestClass::kHarvest);
  EXPECT_EQ(ClassifyLength(0.25, 0.20, 0.25), HarvestClass::kHarvest);
  EXPECT_EQ(ClassifyLength(0.2501, 0.20, 0.25), HarvestClass::kDiscard);
}

TEST(ScenePreset, UnknownPresetNamesTheKnownOnes) {
  try {
    ScenePreset("moon");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("lab farm calib"), std::string::npos) << e.what();
  }
}

TEST(MakeSpear, TipIsAtTheApexAndBaseOnTheGround) {
  const Object s = MakeSpear(1, {0.1, 0.2, 0}, 0.22, 0.015, 0.2, 1.0);
  EXPECT_NEAR((s.primitives.back().p1_field - s.tip_field).norm(), 0, 1e-12);
  EXPECT_NEAR(s.primitives.back().r1_m, 0, 1e-15);
  EXPECT_NEAR(s.height_m, 0.22 * std::cos(0.2), 1e-12);
  EXPECT_EQ(s.kind, ObjectKind::kLeaningSpear);
}

}  // namespace
}  // namespace asparagus::sim
