// Hypothesis generation on tiles rendered from exact ray geometry (fusion_node/test/ray_scene.h).
#include "fusion_node/hypotheses.h"

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <random>

#include "fusion_node/test/ray_scene.h"

namespace asparagus::fusion {
namespace {

using testing::ArcCameras;
using testing::DefaultRegion;
using testing::RenderInstant;
using testing::Stem;

// The nearest hypothesis to a point, or nullptr.
const Hypothesis* Nearest(const FusionResult& r, const Eigen::Vector2d& p, double* distance) {
  const Hypothesis* best = nullptr;
  *distance = 1e9;
  for (const Hypothesis& h : r.hypotheses) {
    const double d = (h.base_rig - p).norm();
    if (d < *distance) {
      *distance = d;
      best = &h;
    }
  }
  return best;
}
// A pointer into a temporary result would dangle (found by the Asan build type: a heap-use-after-free).
const Hypothesis* Nearest(FusionResult&& r, const Eigen::Vector2d& p, double* distance) = delete;

// Seeded spears at least `spacing` apart inside the part of the region all cameras see well.
std::vector<Stem> RandomSpears(int n, uint64_t seed, double spacing = 0.08) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> x(-0.35, 0.35), y(-0.2, 0.25), h(0.08, 0.3), r(0.004, 0.009);
  std::vector<Stem> stems;
  while (static_cast<int>(stems.size()) < n) {
    const Eigen::Vector2d b(x(rng), y(rng));
    bool far = true;
    for (const Stem& s : stems) far = far && (s.base.head<2>() - b).norm() >= spacing;
    if (far) stems.push_back(testing::UprightSpear(b, h(rng), r(rng)));
  }
  return stems;
}

class HypothesesTest : public ::testing::Test {
 protected:
  GroundGrid region_ = DefaultRegion();
  std::vector<testing::RayCamera> cameras_ = ArcCameras();
  HypothesisOptions options_;
  // options_ with the pair gate as deployed (deploy/config/fusion_node.pbtxt).
  HypothesisOptions PairGated() const {
    HypothesisOptions o = options_;
    o.config.set_min_pair_solidity(0.65);
    return o;
  }
};

TEST_F(HypothesesTest, OneUprightSpearGivesItsBaseAndHeight) {
  const Eigen::Vector2d base(0.03, -0.02);
  const Instant instant = RenderInstant(cameras_, {testing::UprightSpear(base, 0.22, 0.007)}, region_, 5);
  HypothesisFinder finder(options_, region_);
  const FusionResult r = finder.Find(instant);
  ASSERT_EQ(r.hypotheses.size(), 1u);
  const Hypothesis& h = r.hypotheses[0];
  EXPECT_LT((h.base_rig - base).norm(), 0.001);
  EXPECT_NEAR(h.height_m, 0.22, 0.005);
  EXPECT_NEAR(h.stem_length_m, 0.22, 0.005);
  EXPECT_NEAR(h.tip_rig.z(), 0.22, 0.005);
  EXPECT_EQ(h.camera_ids, (std::vector<std::string>{"cam0", "cam1", "cam2"}));
  EXPECT_GT(h.height_variance_m2, 0);
  EXPECT_LT(h.base_covariance_m2.trace(), 0.002 * 0.002);
  EXPECT_EQ(r.stamp_ns, 5);
  EXPECT_TRUE(r.missing_cameras.empty());
}

// A leaning spear's per-camera similar-triangles heights disagree (each assumes an upright
// stem), but its rays still meet at the apex: the stem length is triangulated, and its variance
// must be the rays' (the tracker weighs frames by it), not the cameras' disagreement.
TEST_F(HypothesesTest, LeaningSpearsStemIsTriangulatedWithTheVarianceOfItsRays) {
  const Eigen::Vector2d base(0.02, 0.03);
  const Instant instant = RenderInstant(cameras_, {testing::LeaningSpear(base, 0.28, 0.28, 2.6)}, region_, 5);
  HypothesisFinder finder(options_, region_);
  const FusionResult r = finder.Find(instant);
  ASSERT_EQ(r.hypotheses.size(), 1u);
  const Hypothesis& h = r.hypotheses[0];
  EXPECT_LT((h.base_rig - base).norm(), 0.002);
  EXPECT_NEAR(h.stem_length_m, 0.28, 0.005);
  EXPECT_GT(std::sqrt(h.height_variance_m2), 0.01) << "the cameras' similar triangles disagree";
  EXPECT_LT(std::sqrt(h.stem_length_variance_m2), 0.004);
}

// Whether every camera sees the spear's whole arm inside the region (else its length, and so the
// height, is only a lower bound).
bool ArmsInside(const Stem& s, const std::vector<testing::RayCamera>& cameras, const GroundGrid& region) {
  for (const auto& c : cameras) {
    const Eigen::Vector3d& p = c.position_rig;
    const Eigen::Vector2d far = p.head<2>() + (s.tip.head<2>() - p.head<2>()) * p.z() / (p.z() - s.tip.z());
    const Eigen::Vector2d px = region.ToPixel(far);
    if (px.x() < 2 || px.y() < 2 || px.x() > region.width_px - 3 || px.y() > region.height_px - 3) return false;
  }
  return true;
}

struct SceneScore {
  int found = 0;          // spears with a hypothesis within 2 mm of the base
  int ghosts = 0;         // hypotheses farther than 1 cm from every base (as Evaluate counts them)
  int coarse = 0;         // hypotheses 5 mm - 1 cm from the nearest base
  int height_count = 0;   // found spears with whole arms and a measured height, for its RMSE
  double height_rmse = 0;
};

SceneScore Score(const FusionResult& r, const std::vector<Stem>& stems,
                 const std::vector<testing::RayCamera>& cameras, const GroundGrid& region) {
  SceneScore score;
  double se = 0;
  for (const Stem& s : stems) {
    double d = 0;
    const Hypothesis* h = Nearest(r, s.base.head<2>(), &d);
    if (h == nullptr || d >= 0.002) continue;
    ++score.found;
    // A height given as a bound only (sigma as large as itself) is no measurement.
    if (!ArmsInside(s, cameras, region) || h->height_variance_m2 >= h->height_m * h->height_m) continue;
    ++score.height_count;
    se += (h->height_m - s.tip.z()) * (h->height_m - s.tip.z());
  }
  for (const Hypothesis& h : r.hypotheses) {
    double best = 1e9;
    for (const Stem& s : stems) best = std::min(best, (h.base_rig - s.base.head<2>()).norm());
    if (best > 0.01) ++score.ghosts;
    else if (best > 0.005) ++score.coarse;
  }
  score.height_rmse = score.height_count > 0 ? std::sqrt(se / score.height_count) : 0;
  return score;
}

TEST_F(HypothesesTest, SpreadSpearsEachGetOneHypothesisWithin2mm) {
  HypothesisFinder finder(options_, region_);
  int found = 0, total = 0, ghosts = 0, coarse = 0;
  double se = 0;
  int height_count = 0;
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    const std::vector<Stem> stems = RandomSpears(10, seed, 0.15);
    const SceneScore s = Score(finder.Find(RenderInstant(cameras_, stems, region_, 0)), stems, cameras_, region_);
    found += s.found;
    ghosts += s.ghosts;
    coarse += s.coarse;
    total += static_cast<int>(stems.size());
    se += s.height_rmse * s.height_rmse * s.height_count;
    height_count += s.height_count;
  }
  const double rmse = std::sqrt(se / height_count);
  std::printf("spread: found %d / %d, %d ghosts, %d 5-10 mm off, height RMSE %.2f mm over %d\n", found, total,
              ghosts, coarse, rmse * 1000, height_count);
  EXPECT_GE(found, total * 95 / 100);
  EXPECT_EQ(ghosts, 0);
  // Measured 2: triangles 5.8 and 6.0 mm off spears 28-29 cm tall and 18 mm thick beside
  // another spear's arm (one of them is found only as an oversized triangle, which skips S and t).
  EXPECT_LE(coarse, 2);
  EXPECT_LT(rmse, 0.01);
}

// Paints `level` over the quadrilateral of (along, across) offsets from `base`, along the ray
// from the tile's camera nadir through it (metres): a leaf against an arm, or an arm erased.
void PaintAlongRay(GroundTile& tile, const Eigen::Vector2d& base, const std::vector<std::pair<double, double>>& corners,
                   int level) {
  const Eigen::Vector2d along = (base - tile.camera_position_rig.head<2>()).normalized();
  const Eigen::Vector2d across(-along.y(), along.x());
  std::vector<cv::Point> polygon;
  for (const auto& [s, t] : corners) {
    const Eigen::Vector2d px = tile.grid.ToPixel(base + s * along + t * across);
    polygon.emplace_back(static_cast<int>(std::lround(px.x())), static_cast<int>(std::lround(px.y())));
  }
  cv::fillConvexPoly(tile.probability, polygon, cv::Scalar(level));
}

// Sets the top of an upright spear at `base`, above `from_m`, to `level` in every tile (0: erased):
// its marked cells beyond from_m d / (z - from_m) along each camera's ray.
void MarkStemAbove(Instant& instant, const Eigen::Vector2d& base, double from_m, int level) {
  for (GroundTile& tile : instant.tiles) {
    const cv::Mat marked = tile.probability > 0;
    const double d = (base - tile.camera_position_rig.head<2>()).norm(), z = tile.camera_position_rig.z();
    const double s = from_m * d / (z - from_m);
    PaintAlongRay(tile, base, {{s, -0.02}, {0.6, -0.02}, {0.6, 0.02}, {s, 0.02}}, 0);
    tile.probability.setTo(cv::Scalar(level), marked & (tile.probability == 0));
  }
}

// Spears up to 40 cm under cameras 0.6 m high give arms far longer and larger than the typical
// one (here 0.36-0.67 m, cut off by the tile's edge): three rays meeting at the base, each arm
// larger than typical, need no size prior (S, t) to be believed.
TEST_F(HypothesesTest, TallSpearsSeenByThreeCamerasAreFound) {
  HypothesisFinder finder(options_, region_);
  for (double height : {0.34, 0.37, 0.40}) {
    const Eigen::Vector2d base(0.13, -0.19);
    const FusionResult r = finder.Find(RenderInstant(cameras_, {testing::UprightSpear(base, height, 0.008)}, region_, 0));
    double d = 0;
    const Hypothesis* h = Nearest(r, base, &d);
    ASSERT_NE(h, nullptr) << height;
    EXPECT_EQ(h->arms.size(), 3u) << height;
    EXPECT_LT(d, 0.001) << height;
  }
}

// A spear on the line between cameras 0 and 2 (the rig's cameras 0 and 2 face each other across
// y = -0.225): their arms lie on one line, pointing apart from the base, and cross at under
// min_crossing_angle_rad. Camera 1's arm crosses both, so the three still make one hypothesis,
// placed by all three lines (before, only pairs with camera 1's arm: lab seeds 8 and 11 at
// 2048x1536 lost such spears, off by 2-4 mm or to the pair gate).
TEST_F(HypothesesTest, ASpearBetweenTwoCamerasFacingEachOtherGetsAllThreeArms) {
  const Eigen::Vector2d base(0.06, -0.23);
  const Instant instant = RenderInstant(cameras_, {testing::UprightSpear(base, 0.22, 0.007)}, region_, 0);
  const FusionResult r = HypothesisFinder(PairGated(), region_).Find(instant);
  double d = 0;
  const Hypothesis* h = Nearest(r, base, &d);
  ASSERT_NE(h, nullptr);
  ASSERT_EQ(h->camera_ids, (std::vector<std::string>{"cam0", "cam1", "cam2"}));
  const Arm& a0 = r.arms[h->arms[0]];
  const Arm& a2 = r.arms[h->arms[2]];
  EXPECT_LT(std::abs(a0.axis.x() * a2.axis.y() - a0.axis.y() * a2.axis.x()), std::sin(options_.config.min_crossing_angle_rad()));
  EXPECT_LT(a0.axis.dot(a2.axis), 0);  // pointing apart
  EXPECT_LT(d, 0.001);
  EXPECT_NEAR(h->height_m, 0.22, 0.005);
  EXPECT_EQ(r.hypotheses.size(), 1u);
}

// Two spears on camera 1's ray: a 20 cm one at (0, -0.1) and, 5 cm behind it, a 25 cm one of
// radius `far_radius` whose arm in camera 2 is erased.
const Eigen::Vector2d kNearBase(0.0, -0.1), kFarBase(0.0, -0.05);
Instant BehindOnCameraOnesRay(const std::vector<testing::RayCamera>& cameras, const GroundGrid& region,
                              double far_radius) {
  Instant instant = RenderInstant(cameras, {testing::UprightSpear(kNearBase, 0.2, 0.006),
                                            testing::UprightSpear(kFarBase, 0.25, far_radius)}, region, 0);
  const double w = far_radius + 0.006;
  PaintAlongRay(instant.tiles[2], kFarBase, {{-w + 0.002, -w}, {0.4, -w}, {0.4, w}, {-w + 0.002, w}}, 0);
  return instant;
}

// The hypothesis at `base` (within 1 mm) from camera 0's arm and camera 1's window line, or
// nullptr with a failure.
const Hypothesis* ExpectWindowPair(const FusionResult& r, const Eigen::Vector2d& base) {
  double d = 0;
  const Hypothesis* h = Nearest(r, base, &d);
  if (h == nullptr) {
    ADD_FAILURE() << "no hypothesis";
    return nullptr;
  }
  EXPECT_LT(d, 0.001);
  if (h->camera_ids != std::vector<std::string>{"cam0", "cam1"}) {
    ADD_FAILURE() << "not camera 0's and camera 1's: " << h->camera_ids.size() << " cameras";
    return nullptr;
  }
  EXPECT_TRUE(r.arms[h->arms[1]].window);
  return h;
}

// A spear behind a nearer one on camera 1's ray, whose arm in camera 2 is lost: its only arm of
// its own is camera 0's, whose near end lies on camera 1's blob of both. That camera's line
// through the base, from the blob's cells past it (window_length_m), makes the pair. Lab seeds
// 15, 21, 29 and 30 at 2048x1536 lost such spears (no candidate within 8 mm of the base).
TEST_F(HypothesesTest, ASpearWithOneArmOnAnotherCamerasMergedBlobIsFoundFromAWindowLine) {
  const Eigen::Vector2d near_base = kNearBase, far_base = kFarBase;
  Instant instant = BehindOnCameraOnesRay(cameras_, region_, 0.006);
  HypothesisOptions o = PairGated();
  double d = 0;
  const FusionResult before = HypothesisFinder(o, region_).Find(instant);
  ASSERT_NE(Nearest(before, near_base, &d), nullptr);
  EXPECT_LT(d, 0.001);
  ASSERT_NE(Nearest(before, far_base, &d), nullptr);
  EXPECT_GT(d, 0.01);
  o.config.set_window_length_m(0.04);
  const FusionResult r = HypothesisFinder(o, region_).Find(instant);
  const Hypothesis* far = ExpectWindowPair(r, far_base);
  ASSERT_NE(far, nullptr);
  EXPECT_NEAR(far->height_m, 0.25, 0.01);  // camera 0's arm alone
  EXPECT_GE(far->height_variance_m2, far->height_m * far->height_m);  // unchecked by a second ray
  ASSERT_NE(Nearest(r, near_base, &d), nullptr);
  EXPECT_LT(d, 0.001);
  // Camera 1's blob there a bar across its ray (a lying spear) instead: no line.
  PaintAlongRay(instant.tiles[1], far_base, {{-0.01, -0.012}, {0.4, -0.012}, {0.4, 0.012}, {-0.01, 0.012}}, 0);
  PaintAlongRay(instant.tiles[1], far_base, {{-0.004, -0.1}, {0.006, -0.1}, {0.006, 0.1}, {-0.004, 0.1}}, 255);
  const FusionResult across = HypothesisFinder(o, region_).Find(instant);
  EXPECT_TRUE(Nearest(across, far_base, &d) == nullptr || d > 0.01);
}

// The same two spears, the farther one 19 mm thick: camera 1's cells in the window spread across
// its ray as a bar that wide does (sigma 5.5 mm), which is one bar still, being no wider than
// camera 0's arm of it (window_max_width_ratio; a fixed 5 mm limit lost such spears: lab seeds 21,
// 22 and 26 at 2048x1536, farm seeds 1, 2 and 5).
TEST_F(HypothesesTest, AThickSpearsWindowLineIsOneBarAsWideAsItsArm) {
  Instant instant = BehindOnCameraOnesRay(cameras_, region_, 0.0095);
  HypothesisOptions o = PairGated();
  o.config.set_window_length_m(0.04);
  const FusionResult r = HypothesisFinder(o, region_).Find(instant);
  const Hypothesis* far = ExpectWindowPair(r, kFarBase);
  ASSERT_NE(far, nullptr);
  EXPECT_NEAR(far->height_m, 0.25, 0.01);
  // Camera 1's cells there two bars at the window's edges instead, none between (sigma 9.6 mm,
  // more than a window-wide bar's 6.9 mm), with a dot where the window starts (camera 0's arm's
  // near end): no line, however wide the ratio lets it be.
  const Arm& own = r.arms[far->arms[0]];
  const Eigen::Vector2d start = own.centroid_m + own.near_m * own.axis;
  PaintAlongRay(instant.tiles[1], start, {{-0.02, -0.02}, {0.4, -0.02}, {0.4, 0.02}, {-0.02, 0.02}}, 0);
  PaintAlongRay(instant.tiles[1], start, {{-0.001, -0.001}, {0.001, -0.001}, {0.001, 0.001}, {-0.001, 0.001}}, 255);
  PaintAlongRay(instant.tiles[1], start, {{0.002, -0.012}, {0.4, -0.012}, {0.4, -0.007}, {0.002, -0.007}}, 255);
  PaintAlongRay(instant.tiles[1], start, {{0.002, 0.007}, {0.4, 0.007}, {0.4, 0.012}, {0.002, 0.012}}, 255);
  o.config.set_window_max_width_ratio(10);
  const FusionResult bars = HypothesisFinder(o, region_).Find(instant);
  EXPECT_TRUE(std::none_of(bars.arms.begin(), bars.arms.end(), [&](const Arm& a) {
    return a.window && a.camera == 1 && (a.centroid_m + a.near_m * a.axis - kFarBase).norm() < 0.015;
  }));
}

// The window starts where the arm's line meets the other camera's blob near the arm's near end,
// not at that end: a spear's near end lies about its radius before the base, where the other
// camera's blob may not reach (here a notch in camera 1's blob there, on camera 0's side; lab
// seed 21 and farm seeds 2, 3 and 5 at 2048x1536 lost such spears).
TEST_F(HypothesesTest, AWindowLineStartsWhereTheArmsLineMeetsTheBlob) {
  Instant instant = BehindOnCameraOnesRay(cameras_, region_, 0.006);
  PaintAlongRay(instant.tiles[1], kFarBase, {{-0.012, 0}, {-0.001, 0}, {-0.001, 0.012}, {-0.012, 0.012}}, 0);
  HypothesisOptions o = PairGated();
  o.config.set_window_length_m(0.04);
  EXPECT_NE(ExpectWindowPair(HypothesisFinder(o, region_).Find(instant), kFarBase), nullptr);
}

// A window line's pair is dropped when the blob's cells along the window's ray end far short of
// the arm's height (window_min_height_ratio): here camera 1's cells beyond 5 cm past the base are
// gone, as if camera 0's arm ran on into a farther object's. Lab seed 25's 11.7 cm spear at
// 2048x1536, in front of two taller ones on camera 0's ray, was so given 28.1 cm.
TEST_F(HypothesesTest, AWindowLinesPairIsDroppedWhenTheBlobEndsShortOfTheArmsHeight) {
  const Eigen::Vector2d far_base = kFarBase;
  Instant instant = BehindOnCameraOnesRay(cameras_, region_, 0.006);
  PaintAlongRay(instant.tiles[1], far_base, {{0.05, -0.02}, {0.4, -0.02}, {0.4, 0.02}, {0.05, 0.02}}, 0);
  HypothesisOptions o = PairGated();
  o.config.set_window_length_m(0.04);
  o.config.set_window_min_height_ratio(0);
  double d = 0;
  const FusionResult unchecked = HypothesisFinder(o, region_).Find(instant);
  const Hypothesis* far = ExpectWindowPair(unchecked, far_base);
  ASSERT_NE(far, nullptr);
  EXPECT_NEAR(far->height_m, 0.25, 0.01);  // camera 0's arm
  // Camera 1's cells run 5 cm past the base: a spear of 0.05 * 0.6 / (0.40 + 0.05) = 6.7 cm there.
  o.config.set_window_min_height_ratio(0.5);
  const FusionResult r = HypothesisFinder(o, region_).Find(instant);
  EXPECT_TRUE(Nearest(r, far_base, &d) == nullptr || d > 0.01);
  // Camera 1 seeing no further than where its cells end (its footprint's edge there): they bound
  // nothing, and the pair stands.
  GroundTile& t = instant.tiles[1];
  for (int v = 0; v < t.grid.height_px; ++v) {
    if (t.grid.ToGround({0, v}).y() < far_base.y() + 0.05)
      t.footprint.spans.push_back({static_cast<uint16_t>(v), 0, static_cast<uint16_t>(t.grid.width_px)});
  }
  EXPECT_NE(ExpectWindowPair(HypothesisFinder(o, region_).Find(instant), far_base), nullptr);
}

// A tall spear (34 cm) behind a nearer one on camera 1's ray: that camera sees one blob for both,
// so the tall spear has two own arms, both larger than typical and cut off by the tile's edge, and
// camera 1's blob as its merged third line. A leaf on camera 0's arm makes that arm less solid
// than a pair of cut arms needs to skip the size priors; the third line through the crossing
// confirms the base as a triangle's would, and the priors are skipped (lab seed 8's 33.6 cm
// spear at 2048x1536, 4.8 cm behind a 26.3 cm one, was lost so in 4 of 20 frames). Not when
// the merged blob is itself lopsided (arms side by side in a clump, as farm seed 3's ghost was).
TEST_F(HypothesesTest, ATallSpearWhoseThirdLineMergedIsFound) {
  const Eigen::Vector2d near_base(0.0, -0.1), far_base(0.0, -0.05);  // on camera 1's ray (+y)
  Instant instant = RenderInstant(cameras_, {testing::UprightSpear(near_base, 0.2, 0.006),
                                             testing::UprightSpear(far_base, 0.34, 0.006)}, region_, 0);
  PaintAlongRay(instant.tiles[0], far_base, {{0.12, 0.003}, {0.2, 0.003}, {0.2, 0.02}, {0.12, 0.02}}, 255);
  const FusionResult r = HypothesisFinder(options_, region_).Find(instant);
  double d = 0;
  const Hypothesis* far = Nearest(r, far_base, &d);
  ASSERT_NE(far, nullptr);
  EXPECT_LT(d, 0.001);
  EXPECT_EQ(far->camera_ids, (std::vector<std::string>{"cam0", "cam2", "cam1"}));
  EXPECT_LT(r.arms[far->arms[0]].solidity, options_.config.low_solidity());
  EXPECT_GE(r.arms[far->arms[2]].solidity, options_.config.low_solidity());

  PaintAlongRay(instant.tiles[1], far_base, {{0.1, 0.003}, {0.2, 0.003}, {0.2, 0.02}, {0.1, 0.02}}, 255);
  const FusionResult lopsided = HypothesisFinder(options_, region_).Find(instant);
  ASSERT_NE(Nearest(lopsided, far_base, &d), nullptr);
  EXPECT_GT(d, 0.01);
}

// The same tall spear 6 mm to the side of camera 1's ray through the nearer one: camera 1's blob
// still holds both, but its line is refit to its near part, the nearer spear's (end_merged), and
// passes the farther base 6 mm off, wider than max_line_distance_m. The base lies on the blob,
// which is what such a blob confirms as a merged third line. A blade fanning off camera 0's arm
// (solidity 0.56) fails the pair gate. Lab seed 15's 33.6 cm spear at 2048x1536, its base 7.5 mm
// beside such a line and camera 2's arm 0.59 solid, was lost so.
TEST_F(HypothesesTest, AMergedBlobConfirmsABaseBesideItsNearPartsLine) {
  const Eigen::Vector2d near_base(0.0, -0.1), far_base(0.006, -0.05);
  Instant instant = RenderInstant(cameras_, {testing::UprightSpear(near_base, 0.2, 0.006),
                                             testing::UprightSpear(far_base, 0.34, 0.006)}, region_, 0);
  PaintAlongRay(instant.tiles[0], far_base, {{0.03, 0.003}, {0.2, 0.05}, {0.2, 0.056}, {0.03, 0.006}}, 255);
  const HypothesisOptions gated = PairGated();
  const FusionResult r = HypothesisFinder(gated, region_).Find(instant);
  double d = 0;
  const Hypothesis* far = Nearest(r, far_base, &d);
  ASSERT_NE(far, nullptr);
  EXPECT_LT(d, 0.001);
  ASSERT_EQ(far->camera_ids, (std::vector<std::string>{"cam0", "cam2", "cam1"}));
  EXPECT_LT(r.arms[far->arms[0]].solidity, gated.config.min_pair_solidity());
  const Arm& merged = r.arms[far->arms[2]];
  EXPECT_TRUE(merged.end_merged);
  const Eigen::Vector2d off = far_base - merged.centroid_m;
  EXPECT_GT(std::abs(merged.axis.x() * off.y() - merged.axis.y() * off.x()), gated.config.max_line_distance_m());
  ASSERT_NE(Nearest(r, near_base, &d), nullptr);
  EXPECT_LT(d, 0.001);
}

// A blob refit to its near part (end_merged) is the nearer spear's arm, but its area and length
// are its own and the farther object's (here a broad leaf along camera 1's ray, beside the
// spear's line): they say nothing of the spear's size, so the size priors S and t weigh only the
// arms that are the spear's alone. Camera 2's arm is lost. Before, the leaf's S sank the pair.
// Lab seed 29's 20.4 cm spear at 2048x1536 (camera 1's blob 0.53 m long, S 0.96) was lost so.
TEST_F(HypothesesTest, AnEndMergedBlobsSizeDoesNotSinkItsNearSpearsPair) {
  const Eigen::Vector2d base(0.0, -0.1);
  Instant instant = RenderInstant(cameras_, {testing::UprightSpear(base, 0.2, 0.006)}, region_, 0);
  PaintAlongRay(instant.tiles[1], base, {{0.06, -0.006}, {0.45, -0.006}, {0.45, 0.024}, {0.06, 0.024}}, 255);
  PaintAlongRay(instant.tiles[2], base, {{-0.03, -0.03}, {0.4, -0.03}, {0.4, 0.03}, {-0.03, 0.03}}, 0);
  const HypothesisOptions gated = PairGated();
  const FusionResult r = HypothesisFinder(gated, region_).Find(instant);
  double d = 0;
  const Hypothesis* h = Nearest(r, base, &d);
  ASSERT_NE(h, nullptr);
  EXPECT_LT(d, 0.001);
  ASSERT_EQ(h->camera_ids, (std::vector<std::string>{"cam0", "cam1"}));
  const Arm& own = r.arms[h->arms[0]];
  const Arm& merged = r.arms[h->arms[1]];
  EXPECT_TRUE(merged.end_merged);
  EXPECT_FALSE(own.end_merged);
  EXPECT_GT(0.5 * (own.score + merged.score), gated.config.max_score());
  // Accepted on the priors of camera 0's arm alone, not exempt from them as oversized.
  EXPECT_DOUBLE_EQ(h->score, own.score);
  EXPECT_LT(h->score, gated.config.max_score());
  EXPECT_LT(h->length_t, gated.config.max_length_t());
  EXPECT_NEAR(h->height_m, 0.2, 0.005);
}

// A 37 cm spear's wide arm whose map is marked in two strips (camera 1: a dark wedge down its
// middle) splits into halves 3.8 mm either side of the base. A half is half the area, so its
// triangle's S is smaller; over max_score S only says the arms are large, which the size
// exemption accepted, and the whole's tighter base must win. Lines as loose as lab seed 22's cut
// arms at 2048x1536 (about 1.5 mm across at the base) let the halves' triangle through; before,
// it won, 2.5 mm off.
TEST_F(HypothesesTest, ASplitBlobsHalvesDoNotOutrankTheWhole) {
  const Eigen::Vector2d base(-0.2, -0.05);
  Instant instant = RenderInstant(cameras_, {testing::UprightSpear(base, 0.37, 0.008)}, region_, 0);
  PaintAlongRay(instant.tiles[1], base, {{0.04, 0}, {0.6, -0.008}, {0.6, 0.008}}, 0);
  HypothesisOptions loose = options_;
  loose.config.set_line_offset_sigma_m(0.0015);
  const FusionResult r = HypothesisFinder(loose, region_).Find(instant);
  EXPECT_EQ(std::count_if(r.arms.begin(), r.arms.end(),
                          [](const Arm& a) { return a.camera == 1 && a.split_from >= 0; }),
            2);
  double d = 0;
  const Hypothesis* h = Nearest(r, base, &d);
  ASSERT_NE(h, nullptr);
  EXPECT_LT(d, 0.0005);
  ASSERT_EQ(h->arms.size(), 3u);
  EXPECT_EQ(r.arms[h->arms[1]].camera, 1);
  EXPECT_EQ(r.arms[h->arms[1]].split_from, -1);
}

// The map marks a spear's head more weakly than its stem (lab 2048x1536: levels 70-100 against
// the stem's 255, threshold 228), so the tip walk carries the arm past the thresholded blob. The
// walked tip is not part of the blob's area or spread, so it must not make the blob look less
// solid: before, a 22 cm spear's arms here fell from solidity 1.0 to 0.70, under a pair's gate (0.65
// as deployed) with little more to lose.
TEST_F(HypothesesTest, TheWalkedTipLeavesTheArmsSolidity) {
  const Eigen::Vector2d base(0.03, -0.02);
  Instant instant = RenderInstant(cameras_, {testing::UprightSpear(base, 0.22, 0.007)}, region_, 0);
  MarkStemAbove(instant, base, 0.17, 0);  // the top 5 cm
  const FusionResult cut = HypothesisFinder(options_, region_).Find(instant);
  // The head, marked at 60 % of the threshold: the walk (at half of it) follows it to the apex.
  instant = RenderInstant(cameras_, {testing::UprightSpear(base, 0.22, 0.007)}, region_, 0);
  MarkStemAbove(instant, base, 0.17, static_cast<int>(0.6 * GroundTile{}.working_threshold));
  HypothesisOptions walk = options_;
  walk.config.set_tip_threshold_fraction(0.5);
  const FusionResult walked = HypothesisFinder(walk, region_).Find(instant);
  double d = 0;
  const Hypothesis* h = Nearest(walked, base, &d);
  ASSERT_NE(h, nullptr);
  EXPECT_NEAR(h->height_m, 0.22, 0.005);
  ASSERT_EQ(cut.arms.size(), walked.arms.size());
  for (size_t i = 0; i < cut.arms.size(); ++i) {
    EXPECT_GT(walked.arms[i].far_m, cut.arms[i].far_m + 0.02) << i;
    EXPECT_NEAR(walked.arms[i].solidity, cut.arms[i].solidity, 0.01) << i;
  }
}

// 20 spears 8 cm apart (the benchmark's density): arms of spears on one camera ray merge, so not
// every spear can be found. Before the near-part refit (near_part_length_m): 17 found, one
// hypothesis 5-10 mm off; now 18 and none (one with every arm merged end to end, whose height is a
// bound only).
TEST_F(HypothesesTest, DenseSpearsGiveNoGhosts) {
  const std::vector<Stem> stems = RandomSpears(20, 7);
  HypothesisFinder finder(options_, region_);
  const SceneScore s = Score(finder.Find(RenderInstant(cameras_, stems, region_, 0)), stems, cameras_, region_);
  std::printf("dense: found %d / 20, %d ghosts, %d 5-10 mm off, height RMSE %.2f mm over %d\n", s.found, s.ghosts,
              s.coarse, s.height_rmse * 1000, s.height_count);
  EXPECT_GE(s.found, 18);
  EXPECT_EQ(s.ghosts, 0);
  EXPECT_EQ(s.coarse, 0);
  EXPECT_LT(s.height_rmse, 0.01);
}

TEST_F(HypothesesTest, MissingCameraStillFindsSpearsFromPairs) {
  const std::vector<Stem> stems = RandomSpears(10, 11, 0.15);
  Instant instant = RenderInstant(cameras_, stems, region_, 0);
  const Instant full = instant;
  instant.tiles.erase(instant.tiles.begin() + 1);
  instant.missing_cameras = {"cam1"};
  HypothesisFinder finder(options_, region_);
  const FusionResult r = finder.Find(instant);
  const FusionResult r3 = finder.Find(full);
  EXPECT_EQ(r.missing_cameras, std::vector<std::string>{"cam1"});
  int found = 0;
  for (const Stem& s : stems) {
    double d = 0;
    const Hypothesis* h = Nearest(r, s.base.head<2>(), &d);
    if (h == nullptr || d >= 0.002) continue;
    ++found;
    EXPECT_EQ(h->camera_ids, (std::vector<std::string>{"cam0", "cam2"}));
    double d3 = 0;
    const Hypothesis* h3 = Nearest(r3, s.base.head<2>(), &d3);
    ASSERT_NE(h3, nullptr);
    // Two lines pin the base down less well than three.
    EXPECT_GT(h->base_covariance_m2.trace(), h3->base_covariance_m2.trace() * 0.99);
  }
  EXPECT_GE(found, 9);
  EXPECT_LE(r.hypotheses.size(), 10u);
}

TEST_F(HypothesesTest, ClumpOfTwoSpears4cmApartGivesTwoHypotheses) {
  HypothesisFinder finder(options_, region_);
  int right = 0;
  const int trials = 12;
  for (int i = 0; i < trials; ++i) {
    const double az = i * M_PI / trials;
    const Eigen::Vector2d centre(0.05 * std::cos(3 * az), 0.04 * std::sin(2 * az));
    const Eigen::Vector2d half = 0.02 * Eigen::Vector2d(std::cos(az), std::sin(az));
    const std::vector<Stem> stems = {testing::UprightSpear(centre - half, 0.2, 0.007),
                                     testing::UprightSpear(centre + half, 0.24, 0.007)};
    const FusionResult r = finder.Find(RenderInstant(cameras_, stems, region_, i));
    int near = 0;
    for (const Stem& s : stems) {
      double d = 0;
      if (Nearest(r, s.base.head<2>(), &d) != nullptr && d < 0.002) ++near;
    }
    if (r.hypotheses.size() == 2 && near == 2) ++right;
    else std::printf("clump azimuth %.0f deg: %zu hypotheses, %d at a base\n", az * 180 / M_PI, r.hypotheses.size(), near);
  }
  EXPECT_EQ(right, trials);
}

// Spears 2.5 cm apart, 1.4 cm thick: across a camera's rays their arms merge into one blob (the
// gap is bridged), whose line runs between the two bases; the blob is also split into two lines.
TEST_F(HypothesesTest, ClumpOfTwoSpears25mmApartIsSplitIntoTwoArms) {
  HypothesisOptions whole_only = options_;
  whole_only.config.set_split_min_width_m(0);
  auto count = [&](const HypothesisOptions& o, int* splits) {
    HypothesisFinder finder(o, region_);
    int right = 0;
    const int trials = 12;
    for (int i = 0; i < trials; ++i) {
      const double az = i * M_PI / trials;
      const Eigen::Vector2d centre(0.05 * std::cos(3 * az), 0.04 * std::sin(2 * az));
      const Eigen::Vector2d half = 0.0125 * Eigen::Vector2d(std::cos(az), std::sin(az));
      const std::vector<Stem> stems = {testing::UprightSpear(centre - half, 0.2, 0.007),
                                       testing::UprightSpear(centre + half, 0.24, 0.007)};
      const FusionResult r = finder.Find(RenderInstant(cameras_, stems, region_, i));
      for (const Arm& a : r.arms) *splits += a.split_from >= 0;
      int near = 0;
      for (const Stem& s : stems) {
        double d = 0;
        if (Nearest(r, s.base.head<2>(), &d) != nullptr && d < 0.002) ++near;
      }
      right += r.hypotheses.size() == 2 && near == 2;
    }
    return right;
  };
  int splits = 0, whole_only_splits = 0;
  const int with_split = count(options_, &splits), without = count(whole_only, &whole_only_splits);
  std::printf("clump 2.5 cm: both bases within 2 mm in %d / 12 with splitting (%d split lines), %d without\n",
              with_split, splits, without);
  // Measured 7 / 12 (14 split lines) and 1 / 12 without. Where the two arms touch along their
  // whole length the blob is a solid bar twice as wide, which no spread test tells from one
  // thick spear's: those stay whole.
  EXPECT_GT(splits, 0);
  EXPECT_GE(with_split, 6);
  EXPECT_GE(with_split, without + 4);
}

// A farther spear standing at the end of a nearer one's arm, a few millimetres off its ray: in
// that camera both arms merge end to end into one blob, whose whole line runs between the two
// and misses the nearer base. The line is refit to the blob's near part, the nearer arm's alone.
TEST_F(HypothesesTest, ArmsMergedEndToEndKeepTheNearerSpearsLine) {
  HypothesisFinder finder(options_, region_);
  const Eigen::Vector3d& cam = cameras_[1].position_rig;  // (0, -0.45, 0.6)
  int within = 0;
  const int trials = 8;
  for (int i = 0; i < trials; ++i) {
    const double x = -0.1 + 0.025 * i;
    const Eigen::Vector2d near_base(x, -0.05);
    const double h = 0.2;
    const Eigen::Vector2d ray = (near_base - cam.head<2>()).normalized();
    const double arm = h * (near_base - cam.head<2>()).norm() / (cam.z() - h);
    // 5 mm short of the nearer arm's end and 5 mm to its side, alternating.
    const Eigen::Vector2d far_base = near_base + (arm - 0.005) * ray + (i % 2 ? 0.005 : -0.005) * Eigen::Vector2d(-ray.y(), ray.x());
    const std::vector<Stem> stems = {testing::UprightSpear(near_base, h, 0.006), testing::UprightSpear(far_base, 0.15, 0.006)};
    const FusionResult r = finder.Find(RenderInstant(cameras_, stems, region_, i));
    // The scene is what it means to be: camera 1 sees one blob holding both arms.
    int merged = 0;
    for (const Arm& a : r.arms) merged += a.camera == 1 && a.far_m - a.near_m > arm + 0.1;
    EXPECT_EQ(merged, 1) << "trial " << i;
    double d = 0;
    if (Nearest(r, near_base, &d) != nullptr && d < 0.0007) ++within;
    else std::printf("end-to-end trial %d: nearer base %.2f mm off\n", i, d * 1e3);
  }
  // Measured: every nearer base within 0.4 mm; with the whole blob's line, 1.28-1.35 mm off.
  EXPECT_EQ(within, trials);
}

// A spear standing on a nearer one's arm in camera 1: that blob holds both arms, and is the
// farther spear's merged third line. With the nearer spear's arm in camera 0 lost (blanked here;
// in the simulator, merged into a third spear's blob), the blob is also the nearer spear's own
// arm, in its only pair: it must serve both.
TEST_F(HypothesesTest, ABlobServesTheSpearMergedIntoItAndItsOwn) {
  const Eigen::Vector2d near_base(0.0, -0.05), far_base(0.0, 0.01);  // on camera 1's ray (+y)
  Instant instant = RenderInstant(cameras_, {testing::UprightSpear(near_base, 0.2, 0.006),
                                             testing::UprightSpear(far_base, 0.22, 0.006)}, region_, 0);
  PaintAlongRay(instant.tiles[0], near_base, {{-0.02, -0.02}, {0.3, -0.02}, {0.3, 0.02}, {-0.02, 0.02}}, 0);
  const FusionResult r = HypothesisFinder(options_, region_).Find(instant);
  double d_near = 0, d_far = 0;
  const Hypothesis* near = Nearest(r, near_base, &d_near);
  const Hypothesis* far = Nearest(r, far_base, &d_far);
  ASSERT_NE(near, nullptr);
  ASSERT_NE(far, nullptr);
  EXPECT_NE(near, far);
  EXPECT_LT(d_near, 0.001);
  EXPECT_LT(d_far, 0.001);
  EXPECT_EQ(near->camera_ids, (std::vector<std::string>{"cam1", "cam2"}));
  EXPECT_EQ(far->camera_ids, (std::vector<std::string>{"cam0", "cam2", "cam1"}));
}

// Spears 3-5 cm inside the region's x edges: their arms leave the tile after a few centimetres,
// and a short arm's fitted direction is uncertain; the upright prior turns it toward its ray.
TEST_F(HypothesesTest, UprightPriorPlacesSpearsAtTheRegionsEdge) {
  HypothesisOptions no_prior = options_;
  no_prior.config.set_upright_ray_sigma_rad(0);
  const double x_edge = region_.origin_x_m + region_.width_px * region_.resolution_m_per_px;
  auto rms = [&](const HypothesisOptions& o) {
    HypothesisFinder finder(o, region_);
    double se = 0;
    int n = 0;
    for (int i = 0; i < 12; ++i) {
      const double y = -0.25 + 0.045 * i, inset = 0.03 + 0.02 * ((i * 7) % 12) / 11.0;
      const std::vector<Stem> stems = {testing::UprightSpear({region_.origin_x_m + inset, y}, 0.2 + 0.005 * i, 0.007),
                                       testing::UprightSpear({x_edge - inset, -y}, 0.25 - 0.005 * i, 0.007)};
      const FusionResult r = finder.Find(RenderInstant(cameras_, stems, region_, i));
      for (const Stem& s : stems) {
        double d = 0;
        if (Nearest(r, s.base.head<2>(), &d) == nullptr || d > 0.01) continue;
        se += d * d;
        ++n;
      }
    }
    std::printf("edge spears: %d found within 1 cm, base RMSE %.2f mm\n", n, n ? std::sqrt(se / n) * 1000 : 0.0);
    EXPECT_EQ(n, 24);
    return std::sqrt(se / std::max(n, 1));
  };
  // Measured 0.09 mm with the prior, 0.14 mm without (the ray scene's spears stand exactly
  // upright; on the simulated beds the prior lifts lab within 2 mm from 90.8 % to 92.7 % over
  // seeds 1-6, see sim_truth_test and the README).
  const double with_prior = rms(options_), without = rms(no_prior);
  EXPECT_LT(with_prior, 0.0002);
  EXPECT_LT(with_prior, 0.8 * without);
}

// Camera `camera`'s largest arm that is a whole blob (not one of a split's lines), or nullptr.
const Arm* LargestWholeArm(const FusionResult& r, int camera) {
  const Arm* best = nullptr;
  for (const Arm& a : r.arms) {
    if (a.camera == camera && a.split_from < 0 && (!best || a.area_m2 > best->area_m2)) best = &a;
  }
  return best;
}
const Arm* LargestWholeArm(FusionResult&& r, int camera) = delete;  // would dangle, as Nearest's

// A camera's footprint is not its tile's rectangle: the tile's pixels it does not see are 0. An
// arm that runs out of sight there is cut as at the tile's border: its length bounds the height
// from below only. (Its line is refitted before the cut too, but on this exact scene the upright
// prior puts the line through the base either way: 0.01 mm against 0.03 mm.)
TEST_F(HypothesesTest, AnArmRunningOutOfItsCamerasSightIsCut) {
  const Eigen::Vector2d base(0.03, -0.02);
  const Instant full = RenderInstant(cameras_, {testing::UprightSpear(base, 0.22, 0.007)}, region_, 5);
  // cam0 (at -150 degrees) sees its arm (0.27 m long, toward +x +y) only up to a slanted edge
  // about 0.1 m from the base.
  Instant cut = full;
  GroundTile& t = cut.tiles[0];
  ASSERT_EQ(t.camera_id, "cam0");
  for (int v = 0; v < t.grid.height_px; ++v) {
    const double y = t.grid.ToGround({0, v}).y();
    const int end = std::clamp(static_cast<int>(std::lround(t.grid.ToPixel({0.12 - 0.4 * (y + 0.02), y}).x())), 0,
                               t.grid.width_px);
    if (end > 0) t.footprint.spans.push_back({static_cast<uint16_t>(v), 0, static_cast<uint16_t>(end)});
    t.probability.row(v).colRange(end, t.grid.width_px).setTo(0);
  }
  Instant unflagged = cut;  // the same pixels, as if the camera saw the whole tile
  unflagged.tiles[0].footprint = TileFootprint();

  HypothesisFinder finder(options_, region_);
  const FusionResult seen = finder.Find(cut);
  const Arm* arm = LargestWholeArm(seen, 0);
  ASSERT_NE(arm, nullptr);
  EXPECT_TRUE(arm->truncated);
  EXPECT_LT(arm->far_m - arm->near_m, 0.16);
  ASSERT_EQ(seen.hypotheses.size(), 1u);
  const Hypothesis& h = seen.hypotheses[0];
  EXPECT_LT((h.base_rig - base).norm(), 0.001);
  EXPECT_NEAR(h.height_m, 0.22, 0.005);
  EXPECT_FALSE(h.stem_length_is_lower_bound);

  const FusionResult blind = finder.Find(unflagged);
  ASSERT_NE(LargestWholeArm(blind, 0), nullptr);
  EXPECT_FALSE(LargestWholeArm(blind, 0)->truncated) << "the cut was taken for the arm's end";

  // The same footprint as two touching spans a row, joined at an odd pixel (inside a cell) under
  // the arm, is the same footprint.
  Instant touching = cut;
  TileFootprint& f = touching.tiles[0].footprint;
  f.spans.clear();
  const uint16_t mid = static_cast<uint16_t>(std::lround(t.grid.ToPixel({0.07, 0}).x()) | 1);
  for (const PixelSpan& s : t.footprint.spans) {
    if (mid <= s.begin || mid >= s.end) {
      f.spans.push_back(s);
      continue;
    }
    f.spans.push_back({s.v, s.begin, mid});
    f.spans.push_back({s.v, mid, s.end});
  }
  const FusionResult same = finder.Find(touching);
  ASSERT_EQ(same.hypotheses.size(), 1u);
  EXPECT_EQ(same.hypotheses[0].base_rig, h.base_rig);
  EXPECT_EQ(same.hypotheses[0].height_m, h.height_m);
}

// A footprint with a hole (rows of two spans): unseen cells in the row past an arm's tip cut the
// arm (its last row's cells touch them only across rows); the same hole 1.5 cm further on does
// not. cam1 is straight below the base (-y): its arm runs along +y.
TEST_F(HypothesesTest, AnUnseenHoleAtAnArmsTipCutsItAndOneFurtherOnDoesNot) {
  const Instant full = RenderInstant(cameras_, {testing::UprightSpear({0.0, -0.02}, 0.22, 0.007)}, region_, 5);
  HypothesisFinder finder(options_, region_);
  const FusionResult whole = finder.Find(full);
  ASSERT_NE(LargestWholeArm(whole, 1), nullptr);
  const Arm arm = *LargestWholeArm(whole, 1);
  ASSERT_FALSE(arm.truncated);
  ASSERT_GT(arm.axis.y(), 0.999);
  auto cut_with_hole = [&](double past_tip_m) {
    Instant holed = full;
    GroundTile& t = holed.tiles[1];
    EXPECT_EQ(t.camera_id, "cam1");
    const Eigen::Vector2i tip = t.grid.NearestPixel(arm.centroid_m + (arm.far_m + past_tip_m) * arm.axis);
    for (int v = 0; v < t.grid.height_px; ++v) {
      const auto row = static_cast<uint16_t>(v), width = static_cast<uint16_t>(t.grid.width_px);
      if (v <= tip.y() || v > tip.y() + 6) {
        t.footprint.spans.push_back({row, 0, width});
        continue;
      }
      t.footprint.spans.push_back({row, 0, static_cast<uint16_t>(tip.x() - 12)});
      t.footprint.spans.push_back({row, static_cast<uint16_t>(tip.x() + 12), width});
    }
    const FusionResult r = finder.Find(holed);
    const Arm* a = LargestWholeArm(r, 1);
    EXPECT_NE(a, nullptr);
    return a && a->truncated;
  };
  EXPECT_TRUE(cut_with_hole(0.0));
  EXPECT_FALSE(cut_with_hole(0.015));
}

// An arm of the camera at `camera` on the ray from its nadir through `base`, whose near end the
// base lies `past_m` beyond (negative: short of it).
Arm ArmThrough(const Eigen::Vector3d& camera, const Eigen::Vector2d& base, double past_m) {
  Arm a;
  a.camera_rig = camera;
  a.axis = (base - camera.head<2>()).normalized();
  a.centroid_m = base + 0.1 * a.axis;
  a.near_m = -0.1 - past_m;
  a.far_m = 0.1;
  return a;
}

TEST_F(HypothesesTest, NearEndsOfOneSpearAgreeAndThoseOfAClumpGhostDoNot) {
  HypothesisOptions o = options_;
  o.config.set_base_before_near_m(0.006);
  o.config.set_base_after_near_m(0.02);
  o.config.set_hidden_base_height_m(0.03);
  const Eigen::Vector2d base(0.1, 0.05);
  std::vector<Eigen::Vector3d> at;
  for (const auto& c : cameras_) at.push_back(c.position_rig);
  auto misfit = [&](const std::vector<Arm>& arms) {
    std::vector<int> set(arms.size());
    for (size_t i = 0; i < set.size(); ++i) set[i] = static_cast<int>(i);
    return NearEndMisfit(arms, set, static_cast<int>(set.size()), base, o.config);
  };
  // A stem 5 mm in radius: each near end 5 mm short of the base.
  EXPECT_NEAR(misfit({ArmThrough(at[0], base, 0.005), ArmThrough(at[1], base, 0.005), ArmThrough(at[2], base, 0.005)}),
              0, 1e-12);
  // Its lowest 2 cm unmarked: each camera sees 2 cm d / (z - 2 cm) more ground before its arm.
  std::vector<Arm> foot;
  for (const Eigen::Vector3d& c : at) {
    const double d = (base - c.head<2>()).norm();
    foot.push_back(ArmThrough(c, base, 0.005 - 0.02 * d / (c.z() - 0.02)));
  }
  EXPECT_NEAR(misfit(foot), 0, 1e-12);
  // The farm clump ghost (seed 3, frame 20): one arm reaches 18.4 mm past the crossing, the other
  // (the camera nearer it) stops 22.6 mm short of it. No foot height explains both; the shared
  // offset is -2.1 mm, 20.5 mm from each.
  Eigen::Vector3d near_camera = at[2], far_camera = at[1];
  near_camera.head<2>() = base + 0.381 * (near_camera.head<2>() - base).normalized();
  far_camera.head<2>() = base + 0.545 * (far_camera.head<2>() - base).normalized();
  EXPECT_NEAR(misfit({ArmThrough(far_camera, base, 0.0184), ArmThrough(near_camera, base, -0.0226)}), 0.0205, 1e-9);
}

// Heights from the arms' lengths: a stub under min_height_m is dropped (it looks like a weed tuft
// from every camera), unless its arms run out of sight, where its height is only a lower bound.
TEST_F(HypothesesTest, StubsUnderTheMinimumHeightAreDroppedUnlessCut) {
  HypothesisOptions gate = options_;
  gate.config.set_min_height_m(0.07);
  HypothesisFinder with_gate(gate, region_), without(options_, region_);
  const std::vector<Stem> stub = {testing::UprightSpear({0.03, -0.02}, 0.06, 0.006)};
  const FusionResult all = without.Find(RenderInstant(cameras_, stub, region_, 1));
  ASSERT_EQ(all.hypotheses.size(), 1u);
  EXPECT_NEAR(all.hypotheses[0].height_m, 0.06, 0.005);
  EXPECT_TRUE(with_gate.Find(RenderInstant(cameras_, stub, region_, 1)).hypotheses.empty());
  const std::vector<Stem> taller = {testing::UprightSpear({0.03, -0.02}, 0.08, 0.006)};
  EXPECT_EQ(with_gate.Find(RenderInstant(cameras_, taller, region_, 2)).hypotheses.size(), 1u);
  // 2.5 cm from the region's far side in y, every camera's arm of a 6 cm stub runs out of the tile.
  const double y_edge = region_.origin_y_m + (region_.height_px - 0.5) * region_.resolution_m_per_px;
  const std::vector<Stem> cut = {testing::UprightSpear({0.0, y_edge - 0.025}, 0.06, 0.006)};
  const FusionResult bound = without.Find(RenderInstant(cameras_, cut, region_, 3));
  ASSERT_EQ(bound.hypotheses.size(), 1u);
  ASSERT_TRUE(bound.hypotheses[0].stem_length_is_lower_bound);
  EXPECT_LT(bound.hypotheses[0].height_m, 0.05);
  EXPECT_EQ(with_gate.Find(RenderInstant(cameras_, cut, region_, 3)).hypotheses.size(), 1u);
}

// The tiles reach tile_margin_m beyond the region (config::GroundRegion): a spear inside the
// region near its edge keeps whole arms, so a true height; one standing in the margin is not
// reported.
TEST_F(HypothesesTest, TilesBeyondTheRegionKeepEdgeSpearsWholeAndReportOnlyTheRegion) {
  const GroundGrid tiles = region_.Grown(100);
  const Stem edge = testing::UprightSpear({0.44, -0.05}, 0.09, 0.006);
  const Stem outside = testing::UprightSpear({0.55, 0.1}, 0.09, 0.006);
  ASSERT_FALSE(ArmsInside(edge, cameras_, region_));
  ASSERT_TRUE(ArmsInside(edge, cameras_, tiles));
  HypothesisFinder finder(options_, region_);

  auto cut_arms = [](const FusionResult& r) {
    int n = 0;
    for (int a : r.hypotheses.at(0).arms) n += r.arms[a].truncated;
    return n;
  };
  // Tiles ending at the region's edge: cam0's and cam1's arms run out of them (the height rests
  // on cam2's 3 cm arm alone).
  const FusionResult cut = finder.Find(RenderInstant(cameras_, {edge, outside}, region_, 1));
  ASSERT_EQ(cut.hypotheses.size(), 1u);
  EXPECT_EQ(cut_arms(cut), 2);

  const FusionResult whole = finder.Find(RenderInstant(cameras_, {edge, outside}, tiles, 1));
  ASSERT_EQ(whole.hypotheses.size(), 1u) << "the spear in the margin is not reported";
  // ... though it is there to be found, when the margin is searched too.
  EXPECT_EQ(HypothesisFinder(options_, tiles).Find(RenderInstant(cameras_, {edge, outside}, tiles, 1)).hypotheses.size(), 2u);
  const Hypothesis& h = whole.hypotheses[0];
  EXPECT_LT((h.base_rig - edge.base.head<2>()).norm(), 0.001);
  EXPECT_EQ(cut_arms(whole), 0);
  EXPECT_FALSE(h.stem_length_is_lower_bound);
  EXPECT_NEAR(h.height_m, 0.09, 0.003);
  EXPECT_EQ(h.camera_ids.size(), 3u);
  std::printf("edge spear 9 cm: %.1f mm with tiles to the region's edge, %.1f mm with the margin\n",
              cut.hypotheses[0].height_m * 1e3, h.height_m * 1e3);
}

// A tall spear seen by two cameras whose arms both run out of sight: both blobs are larger than
// a typical arm (the paper's S fails them), and no apex shows to confirm the pair; solid arms
// skip the size priors, blobs less solid than low_solidity (merged arms) do not.
TEST_F(HypothesesTest, TallSpearWithBothArmsOutOfSightIsFoundFromAPair) {
  const std::vector<testing::RayCamera> two = {cameras_[0], cameras_[2]};
  const Eigen::Vector2d base(0.0, 0.1);
  const Instant instant = RenderInstant(two, {testing::UprightSpear(base, 0.34, 0.008)}, region_, 1);
  HypothesisFinder finder(options_, region_);
  const FusionResult r = finder.Find(instant);
  int cut_oversized = 0;
  for (const Arm& a : r.arms) cut_oversized += a.truncated && a.eccentricity + a.area_m2 / options_.config.typical_arm_area_m2() > 2;
  ASSERT_EQ(cut_oversized, 2);  // (measured: 0.495 m of each arm seen, S 1.13, solidity 0.93)
  double d = 0;
  const Hypothesis* h = Nearest(r, base, &d);
  ASSERT_NE(h, nullptr);
  EXPECT_EQ(r.hypotheses.size(), 1u);
  EXPECT_LT(d, 0.002);
  EXPECT_TRUE(h->stem_length_is_lower_bound);

  HypothesisOptions strict = options_;
  strict.config.set_low_solidity(1.2);  // above any blob's: as if both were merged arms
  EXPECT_TRUE(HypothesisFinder(strict, region_).Find(instant).hypotheses.empty());
}

TEST_F(HypothesesTest, LeaningSpearGivesItsBaseAndStemLength) {
  HypothesisFinder finder(options_, region_);
  for (int i = 0; i < 8; ++i) {
    const double az = i * M_PI / 4;
    const Eigen::Vector2d base(0.02, 0.03);
    const Stem s = testing::LeaningSpear(base, 0.23, 0.3, az, 0.007);
    const FusionResult r = finder.Find(RenderInstant(cameras_, {s}, region_, i));
    double d = 0;
    const Hypothesis* h = Nearest(r, base, &d);
    ASSERT_NE(h, nullptr) << "lean azimuth " << az;
    EXPECT_LT(d, 0.002) << "lean azimuth " << az;
    EXPECT_NEAR(h->stem_length_m, 0.23, 0.01) << "lean azimuth " << az;
    EXPECT_NEAR(h->tip_rig.z(), s.tip.z(), 0.01) << "lean azimuth " << az;
    EXPECT_EQ(r.hypotheses.size(), 1u);
  }
}

// Short leaning spears: their arms are short, so their fitted directions are uncertain enough
// that the upright prior's 3-sigma gate admits some of them, and turns them toward the ray.
TEST_F(HypothesesTest, UprightPriorKeepsShortLeaningSpearsWithin2mm) {
  HypothesisOptions no_prior = options_;
  no_prior.config.set_upright_ray_sigma_rad(0);
  for (const HypothesisOptions* o : {&options_, &no_prior}) {
    HypothesisFinder finder(*o, region_);
    double worst = 0;
    int found = 0, cases = 0;
    for (double length : {0.08, 0.12}) {
      for (double lean : {0.05, 0.15, 0.3}) {
        for (int i = 0; i < 4; ++i, ++cases) {
          const Eigen::Vector2d base(-0.1 + 0.1 * i, 0.05);
          const Stem s = testing::LeaningSpear(base, length, lean, i * M_PI / 2 + 0.4, 0.007);
          double d = 0;
          const FusionResult r = finder.Find(RenderInstant(cameras_, {s}, region_, cases));
          if (Nearest(r, base, &d) == nullptr) continue;
          ++found;
          worst = std::max(worst, d);
        }
      }
    }
    // Measured: 24 / 24 both ways, worst 1.49 mm with the prior and 0.23 mm without: the prior's
    // price on short leaning spears (it lifts upright ones at the region's edge, above).
    std::printf("short leaning spears, prior sigma %.2f rad: %d / %d found, worst base error %.2f mm\n",
                o->config.upright_ray_sigma_rad(), found, cases, worst * 1000);
    EXPECT_EQ(found, cases);
    EXPECT_LT(worst, 0.002);
  }
}

TEST_F(HypothesesTest, LyingSpearsAndWeedsGiveNoHypotheses) {
  HypothesisFinder finder(options_, region_);
  int with_hypotheses = 0;
  const int trials = 20;
  for (int i = 0; i < trials; ++i) {
    std::vector<Stem> stems;
    for (int k = 0; k < 4; ++k) {
      const double az = 0.7 * i + 1.3 * k;
      stems.push_back(testing::LyingSpear(Eigen::Vector2d(-0.3 + 0.15 * k, -0.15), 0.15 + 0.02 * k, az));
      for (const Stem& b : testing::WeedTuft(Eigen::Vector2d(-0.3 + 0.15 * k, 0.12), 100 * i + k)) stems.push_back(b);
    }
    const FusionResult r = finder.Find(RenderInstant(cameras_, stems, region_, i));
    if (!r.hypotheses.empty()) ++with_hypotheses;
  }
  EXPECT_EQ(with_hypotheses, 0);
}

// Two lines always cross: tufts of thick blades (fans of blobs) give pairs of arms that pass the
// paper's S; min_pair_solidity drops most of them (some tufts here also make triangles, which it
// leaves alone).
TEST_F(HypothesesTest, PairSolidityGateDropsPairsOfWeedFans) {
  HypothesisOptions no_gate = options_;
  no_gate.config.set_min_pair_solidity(0);
  const HypothesisOptions gate = PairGated();
  auto count = [&](const HypothesisOptions& o) {
    HypothesisFinder finder(o, region_);
    int n = 0;
    for (int i = 0; i < 40; ++i) {
      std::vector<Stem> stems;
      std::mt19937 rng(i);
      std::uniform_real_distribution<double> u(0, 1);
      for (int k = 0; k < 4; ++k) {
        // As the simulator's tufts look at the map's resolution: 3-5 blades 5 mm thick.
        const Eigen::Vector2d base(-0.3 + 0.15 * k, 0.12 - 0.08 * (i % 4));
        const int blades = 3 + static_cast<int>(3 * u(rng));
        for (int b = 0; b < blades; ++b) {
          const Eigen::Vector2d at = base + 0.006 * Eigen::Vector2d(u(rng) - 0.5, u(rng) - 0.5);
          stems.push_back(testing::LeaningSpear(at, 0.04 + 0.05 * u(rng), 0.3 + 0.7 * u(rng), 2 * M_PI * u(rng), 0.0025));
        }
      }
      for (const Hypothesis& h : finder.Find(RenderInstant(cameras_, stems, region_, i)).hypotheses)
        if (h.arms.size() == 2) ++n;
    }
    return n;
  };
  const int without = count(no_gate), with = count(gate);
  std::printf("weed pair hypotheses: %d without the gate, %d with\n", without, with);
  EXPECT_GE(without, 6);  // measured 8
  EXPECT_LE(with, 2);     // measured 2
}

TEST_F(HypothesesTest, FusedImageIsTheSaturatingSumOfTheTiles) {
  options_.fused_image = true;
  HypothesisFinder finder(options_, region_);
  const Instant instant = RenderInstant(cameras_, RandomSpears(5, 3), region_, 0);
  const FusionResult r = finder.Find(instant);
  ASSERT_EQ(r.fused_image.size(), cv::Size(region_.width_px, region_.height_px));
  cv::Mat sum = cv::Mat::zeros(r.fused_image.size(), CV_32S);
  for (const GroundTile& t : instant.tiles) {
    cv::Mat t32;
    t.probability.convertTo(t32, CV_32S);
    sum += t32;
  }
  cv::Mat expected;
  cv::min(sum, 255, sum);
  sum.convertTo(expected, CV_8U);
  EXPECT_EQ(cv::norm(expected, r.fused_image, cv::NORM_INF), 0);
}

TEST_F(HypothesesTest, RejectsMalformedTilesAndOptions) {
  HypothesisFinder finder(options_, region_);
  Instant instant = RenderInstant(cameras_, {}, region_, 0);
  instant.tiles[0].probability = cv::Mat::zeros(10, 10, CV_8UC1);
  EXPECT_THROW(finder.Find(instant), std::invalid_argument);
  // A footprint past its tile's width, after the same camera's good one was taken.
  Instant spans = RenderInstant(cameras_, {}, region_, 1);
  GroundTile& t = spans.tiles[1];
  t.footprint.spans = {{0, 0, static_cast<uint16_t>(t.grid.width_px)}};
  EXPECT_NO_THROW(finder.Find(spans));
  t.footprint.spans[0].end += 1;
  try {
    finder.Find(spans);
    ADD_FAILURE() << "a footprint past the tile accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("footprint span 0"), std::string::npos) << e.what();
  }
  auto rejects = [&](auto&& spoil, const std::string& named) {
    HypothesisOptions bad;
    spoil(bad);
    try {
      HypothesisFinder(bad, region_);
      ADD_FAILURE() << named << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(named), std::string::npos) << e.what();
    }
  };
  rejects([](HypothesisOptions& o) { o.config.set_binning(0); }, "binning");
  rejects([](HypothesisOptions& o) { o.config.set_max_line_chi2(0); }, "max_line_chi2");
  rejects([](HypothesisOptions& o) { o.config.set_split_min_width_m(-0.01); }, "split_min_width_m");
  rejects([](HypothesisOptions& o) { o.config.set_split_max_sigma_ratio(0); }, "split_max_sigma_ratio");
  rejects([](HypothesisOptions& o) { o.config.set_split_max_sigma_ratio(1.5); }, "split_max_sigma_ratio");
  rejects([](HypothesisOptions& o) { o.config.set_near_part_length_m(-0.01); }, "near_part_length_m");
  rejects([](HypothesisOptions& o) { o.config.set_near_part_max_offset_m(0); }, "near_part_max_offset_m");
  rejects([](HypothesisOptions& o) { o.config.set_upright_ray_sigma_rad(-0.01); }, "upright_ray_sigma_rad");
}

}  // namespace
}  // namespace asparagus::fusion
