// HypothesisFinder's stages (fusion_node/internal/), each alone on hand-made tiles and arms whose
// answer follows from their geometry.
#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include <cmath>

#include "fusion_node/internal/arm_fit.h"
#include "fusion_node/internal/candidate.h"
#include "fusion_node/internal/crossings.h"
#include "fusion_node/internal/lines.h"
#include "fusion_node/internal/seen_cells.h"
#include "fusion_node/internal/segment.h"
#include "fusion_node/internal/select.h"

namespace asparagus::fusion::internal {
namespace {

// A 1 mm tile of `width` x `height` pixels at the origin, seen by a camera at `camera`, all zero.
GroundTile EmptyTile(int width, int height, const Eigen::Vector3d& camera) {
  GroundTile t;
  t.camera_id = "cam";
  t.grid.resolution_m_per_px = 0.001;
  t.grid.width_px = width;
  t.grid.height_px = height;
  t.camera_position_rig = camera;
  t.probability = cv::Mat::zeros(height, width, CV_8UC1);
  return t;
}

// Pixels u in [u0, u1), v in [v0, v1) at `level`.
void Paint(GroundTile& t, int u0, int u1, int v0, int v1, int level) {
  t.probability(cv::Rect(u0, v0, u1 - u0, v1 - v0)).setTo(level);
}

// Every option at its default but binning 1 and the blob refits, splits and bridged gaps off.
config::FusionHypotheses PlainOptions() {
  config::FusionHypotheses o;
  o.set_binning(1);
  o.set_closing_diameter_m(0);
  o.set_split_min_width_m(0);
  o.set_near_part_length_m(0);
  return o;
}

// An arm of camera `camera` at `camera_rig` whose near end is at `base`, pointing along `axis`
// (made unit), `length` long.
Arm ArmFrom(int camera, const Eigen::Vector3d& camera_rig, const Eigen::Vector2d& base, Eigen::Vector2d axis,
            double length) {
  Arm a;
  a.camera = camera;
  a.camera_rig = camera_rig;
  a.axis = axis.normalized();
  a.centroid_m = base + 0.5 * length * a.axis;
  a.near_m = -0.5 * length;
  a.far_m = 0.5 * length;
  a.usable = true;
  a.solidity = 1;
  return a;
}

// A 100 x 10 px bar (pixels 50..149 by 45..54) under a camera on its line: one arm with the bar's
// centroid, its line along x away from the nadir, its extent half a pixel past the end pixels,
// its area, and a width and solidity of a solid strip.
TEST(SegmenterTest, ASolidBarIsOneArmWithTheBarsGeometry) {
  GroundTile tile = EmptyTile(200, 100, {-0.5, 0.0495, 0.6});
  Paint(tile, 50, 150, 45, 55, 255);
  Segmenter segmenter(PlainOptions(), 0.001);
  std::vector<Arm> arms;
  segmenter.Segment(tile, 3, arms);
  ASSERT_EQ(arms.size(), 1u);
  const Arm& a = arms[0];
  EXPECT_EQ(a.camera, 3);
  EXPECT_NEAR(a.centroid_m.x(), 0.0995, 1e-12);
  EXPECT_NEAR(a.centroid_m.y(), 0.0495, 1e-12);
  EXPECT_NEAR(a.axis.x(), 1.0, 1e-12);
  EXPECT_NEAR(a.near_m, -0.05, 1e-12);
  EXPECT_NEAR(a.far_m, 0.05, 1e-12);
  EXPECT_NEAR(a.area_m2, 1000 * 1e-6, 1e-15);
  EXPECT_NEAR(a.width_m, 0.01, 1e-12);
  // Cell moments of a 100 x 10 bar: variances (100^2 - 1) / 12 and (10^2 - 1) / 12.
  EXPECT_NEAR(a.eccentricity, std::sqrt(1 - 8.25 / 833.25), 1e-9);
  EXPECT_NEAR(a.solidity, 0.01 / (std::sqrt(12.0) * std::sqrt(8.25) * 0.001), 1e-9);
  EXPECT_FALSE(a.truncated);
  EXPECT_TRUE(a.usable);
}

// The camera sees pixels u < 120 only: a bar reaching that edge is cut off there; its line is
// refit clear of the cut and its far end is the last seen pixel's edge.
TEST(SegmenterTest, ABarReachingTheEdgeOfSightIsCutOff) {
  GroundTile tile = EmptyTile(200, 100, {-0.5, 0.0495, 0.6});
  for (int v = 0; v < 100; ++v) tile.footprint.spans.push_back({static_cast<uint16_t>(v), 0, 120});
  Paint(tile, 50, 120, 45, 55, 255);
  Segmenter segmenter(PlainOptions(), 0.001);
  std::vector<Arm> arms;
  segmenter.Segment(tile, 0, arms);
  ASSERT_EQ(arms.size(), 1u);
  EXPECT_TRUE(arms[0].truncated);
  EXPECT_NEAR(arms[0].centroid_m.x(), 0.0845, 1e-12);
  EXPECT_NEAR(arms[0].far_m, 0.035, 1e-12);
}

// Footprint u < 120 of a 200 px wide tile: cells from 120 on are unseen, and a run ending at 120
// touches them; a point one cell before the edge has an unseen neighbour.
TEST(SeenCellsTest, CellsPastTheFootprintAreUnseen) {
  GroundTile tile = EmptyTile(200, 100, {0, 0, 0.6});
  for (int v = 0; v < 100; ++v) tile.footprint.spans.push_back({static_cast<uint16_t>(v), 0, 120});
  SeenCells seen;
  seen.Set(tile.footprint, tile.grid, 1);
  EXPECT_TRUE(seen.Seen(119, 50));
  EXPECT_FALSE(seen.Seen(120, 50));
  EXPECT_TRUE(seen.CutRight(50, 120));
  EXPECT_FALSE(seen.CutRight(50, 100));
  EXPECT_FALSE(seen.SeenAround(tile.grid, {0.119, 0.05}));
  EXPECT_TRUE(seen.SeenAround(tile.grid, {0.100, 0.05}));
}

// A head marked at 80 (over 0.53 of the threshold 128 across three samples) 30 px past the bar:
// the walk reaches its end (pixel 179), within half a pixel; a 2 px gap is bridged (tip_max_gap_m
// 3 mm), a 5 px gap is not.
TEST(FollowTipTest, TheWalkFollowsAWeakHeadAndBridgesSmallGaps) {
  const config::FusionHypotheses o = PlainOptions();
  Arm arm = ArmFrom(0, {-0.5, 0.05, 0.6}, {0.0498, 0.05}, {1, 0}, 0.1004);
  for (const auto& [gap, end_m] : {std::pair{0, 0.1795}, std::pair{2, 0.1795}, std::pair{5, 0.1505}}) {
    GroundTile tile = EmptyTile(300, 100, {-0.5, 0.05, 0.6});
    Paint(tile, 50, 151, 45, 56, 255);
    Paint(tile, 151 + gap, 180, 45, 56, 80);
    Arm walked = arm;
    EXPECT_FALSE(FollowTip(tile, o, 0.53, &walked)) << gap;
    EXPECT_NEAR(walked.centroid_m.x() + walked.far_m, end_m, 0.0005) << gap;
  }
}

// The map marks a head off the fitted line (farm seed 2 at 960x720: 2-3 px to the side of a
// long arm's line, 100-135 of the threshold 217, over 5 cm of ground): a 3 px head at 120, 4 px
// beside the line of an 11 px wide bar, is followed to its end (pixel 179); 9 px beside it,
// outside the stem's width, it is not, and the walk stops at the bar's end.
TEST(FollowTipTest, TheWalkFindsAHeadBesideTheLineWithinTheStemsWidth) {
  const config::FusionHypotheses o = PlainOptions();
  Arm arm = ArmFrom(0, {-0.5, 0.05, 0.6}, {0.0498, 0.05}, {1, 0}, 0.1004);
  arm.area_m2 = 0.1004 * 0.011;
  for (const auto& [offset, end_m] : {std::pair{4, 0.1795}, std::pair{9, 0.1505}}) {
    GroundTile tile = EmptyTile(300, 100, {-0.5, 0.05, 0.6});
    Paint(tile, 50, 151, 45, 56, 255);
    Paint(tile, 151, 180, 49 + offset, 52 + offset, 120);
    Arm walked = arm;
    EXPECT_FALSE(FollowTip(tile, o, 0.53, &walked)) << offset;
    EXPECT_NEAR(walked.centroid_m.x() + walked.far_m, end_m, 0.0005) << offset;
  }
}

// Arms of two cameras along x and y whose near ends are at the origin cross there; a second arm
// of camera 1 crosses arm 0's line 0.35 m past its near end, where no base can be.
TEST(CrossingsTest, ArmsCrossWhereBothNearEndsAre) {
  const config::FusionHypotheses o;
  std::vector<Arm> arms = {ArmFrom(0, {-0.5, 0, 0.6}, {0, 0}, {1, 0}, 0.1),
                           ArmFrom(1, {0, -0.5, 0.6}, {0, 0}, {0, 1}, 0.1),
                           ArmFrom(1, {0, -0.5, 0.6}, {0.35, 0}, {0, 1}, 0.1)};
  const Crossings c = FindCrossings(arms, 2, o);
  ASSERT_EQ(c.points.size(), 1u);
  EXPECT_NEAR(c.points[0].norm(), 0, 1e-12);
  EXPECT_EQ(c.Edge(0, 1), 0);
  EXPECT_EQ(c.Edge(1, 0), 0);
  EXPECT_EQ(c.Edge(0, 2), -1);
  EXPECT_EQ(c.by_camera[1], (std::vector<int>{1, 2}));
}

// Three cameras 120 degrees apart around a spear based at (0.01, 0.02), 0.2 m tall, each 0.5 m
// from its nadir at 0.6 m: arms 0.25 m long (similar triangles). The stages place the base
// there, measure the height and put the apex straight above it.
class CandidateTest : public ::testing::Test {
 protected:
  void SetUp() override { Ring(3); }
  // `n` cameras evenly around the spear, each 0.5 m from it with a 0.25 m arm.
  void Ring(int n) {
    instant_.tiles.clear();
    arms_.clear();
    for (int i = 0; i < n; ++i) {
      const double angle = 2 * M_PI * i / n;
      const Eigen::Vector2d out(std::cos(angle), std::sin(angle));
      const Eigen::Vector3d camera(base_.x() - 0.5 * out.x(), base_.y() - 0.5 * out.y(), 0.6);
      GroundTile tile = EmptyTile(10, 10, camera);
      tile.camera_id = "cam" + std::to_string(i);
      instant_.tiles.push_back(tile);
      arms_.push_back(ArmFrom(i, camera, base_, out, 0.25));
    }
  }
  Scene MakeScene() const { return Scene{instant_, arms_, o_, seen_, std::sin(o_.min_crossing_angle_rad()), false}; }

  const Eigen::Vector2d base_{0.01, 0.02};
  config::FusionHypotheses o_;
  Instant instant_;
  std::vector<Arm> arms_;
  std::map<std::string, SeenCells> seen_;
};

TEST_F(CandidateTest, ThreeLinesMeetAtTheBase) {
  BaseFit fit;
  ASSERT_TRUE(PlaceBase(MakeScene(), {{0, 1, 2}, false}, &fit));
  EXPECT_NEAR((fit.base - base_).norm(), 0, 1e-12);
  EXPECT_NEAR((fit.corner_mean - base_).norm(), 0, 1e-12);
  EXPECT_EQ(fit.corners.size(), 3u);
  EXPECT_FALSE(fit.spread);
  // One line 5 mm to the side: ten times line_offset_sigma_m, far past max_line_chi2.
  arms_[2].centroid_m += 0.005 * Eigen::Vector2d(-arms_[2].axis.y(), arms_[2].axis.x());
  BaseFit off;
  ASSERT_TRUE(PlaceBase(MakeScene(), {{0, 1, 2}, false}, &off));
  EXPECT_TRUE(off.spread);
}

TEST_F(CandidateTest, SimilarTrianglesGiveTheHeightAndTheRaysTheApex) {
  const Scene s = MakeScene();
  Hypothesis h;
  h.base_rig = base_;
  const Rays rays = MeasureHeight(s, {{0, 1, 2}, false}, base_, {0.25, 0.25, 0.25}, &h);
  ASSERT_EQ(rays.keep.size(), 3u);
  EXPECT_NEAR(h.height_m, 0.2, 1e-12);
  EXPECT_NEAR((h.tip_rig - Eigen::Vector3d(base_.x(), base_.y(), 0.2)).norm(), 0, 1e-9);
  EXPECT_FALSE(h.stem_length_is_lower_bound);
  ASSERT_TRUE(MeasureStem(s, rays, Eigen::Matrix2d::Identity() * 1e-6, false, false, &h));
  EXPECT_NEAR(h.stem_length_m, 0.2, 1e-9);
}

// One arm: the apex straight above the base at the similar-triangles height; the stem's variance
// is the height's, 1 / w with dh = z d / (d + l)^2 arm_length_error_m, plus the unseen lean's,
// h stem_lean_sigma_rad (z - h) / d.
TEST_F(CandidateTest, OneRayPutsTheApexAboveTheBaseAndAddsTheLean) {
  const Scene s = MakeScene();
  Hypothesis h;
  h.base_rig = base_;
  const Rays rays = MeasureHeight(s, {{0}, false}, base_, {0.25}, &h);
  ASSERT_TRUE(MeasureStem(s, rays, Eigen::Matrix2d::Identity() * 1e-6, false, false, &h));
  const double dh = 0.6 * 0.5 / (0.75 * 0.75) * o_.arm_length_error_m();
  const double lean = 0.2 * o_.stem_lean_sigma_rad() * 0.4 / 0.5;
  EXPECT_NEAR(h.height_m, 0.2, 1e-12);
  EXPECT_NEAR((h.tip_rig - Eigen::Vector3d(base_.x(), base_.y(), 0.2)).norm(), 0, 1e-12);
  EXPECT_NEAR(h.stem_length_variance_m2, dh * dh + lean * lean, 1e-15);
}

// Two cameras at one place (the simulator's 8-camera rig had cam6 on cam0 and cam7 on cam1) see
// the spear along one ray, which places no apex: the apex straight above the base at the
// similar-triangles height, as from one ray, with the two heights' variance 1 / (2 w) plus the
// lean's. (Triangulated, the rays met anywhere along their length: stems of 0.67-1.06 m.)
TEST_F(CandidateTest, RaysFromOnePlacePutTheApexAboveTheBase) {
  instant_.tiles.push_back(instant_.tiles[0]);
  instant_.tiles[3].camera_id = "cam3";
  arms_.push_back(arms_[0]);
  arms_[3].camera = 3;
  const Scene s = MakeScene();
  Hypothesis h;
  h.base_rig = base_;
  const Rays rays = MeasureHeight(s, {{0, 3}, false}, base_, {0.25, 0.25}, &h);
  EXPECT_EQ(rays.keep.size(), 2u);
  EXPECT_FALSE(rays.apex);
  ASSERT_TRUE(MeasureStem(s, rays, Eigen::Matrix2d::Identity() * 1e-6, false, false, &h));
  const double dh = 0.6 * 0.5 / (0.75 * 0.75) * o_.arm_length_error_m();
  const double lean = 0.2 * o_.stem_lean_sigma_rad() * 0.4 / 0.5;
  EXPECT_NEAR(h.height_m, 0.2, 1e-12);
  EXPECT_NEAR((h.tip_rig - Eigen::Vector3d(base_.x(), base_.y(), 0.2)).norm(), 0, 1e-12);
  EXPECT_NEAR(h.stem_length_m, 0.2, 1e-12);
  EXPECT_NEAR(h.stem_length_variance_m2, dh * dh / 2 + lean * lean, 1e-15);
  // With a third camera's ray the three place the apex on the spear.
  Hypothesis three;
  three.base_rig = base_;
  const Rays with_third = MeasureHeight(s, {{0, 3, 1}, false}, base_, {0.25, 0.25, 0.25}, &three);
  EXPECT_TRUE(with_third.apex);
  EXPECT_NEAR((three.tip_rig - Eigen::Vector3d(base_.x(), base_.y(), 0.2)).norm(), 0, 1e-9);
}

// The arms measured at the true base: each 0.25 m from it to its far end, the mean S of their
// scores, spear cells at the base (painted in camera 0's tile); 3 cm past the near ends (beyond
// base_after_near_m, 2 cm) the base is no arm's.
TEST_F(CandidateTest, ArmsAreMeasuredFromTheBase) {
  for (int i = 0; i < 3; ++i) arms_[i].score = 0.1 * (i + 1);
  instant_.tiles[0] = EmptyTile(50, 50, instant_.tiles[0].camera_position_rig);
  Paint(instant_.tiles[0], 10, 11, 20, 21, 255);  // the pixel at the base (0.01, 0.02)
  ArmsAtBase m;
  ASSERT_TRUE(MeasureArms(MakeScene(), {{0, 1, 2}, false}, base_, &m));
  for (double l : m.lengths) EXPECT_NEAR(l, 0.25, 1e-12);
  EXPECT_NEAR(m.mean_length, 0.25, 1e-12);
  EXPECT_NEAR(m.score, 0.2, 1e-12);
  EXPECT_EQ(m.sized, 3);
  EXPECT_TRUE(m.on_blob);
  // t = |l - mu_l| / (sigma_l / sqrt(3)), under max_length_t: the gates pass.
  BaseFit fit;
  ASSERT_TRUE(PlaceBase(MakeScene(), {{0, 1, 2}, false}, &fit));
  double t = 0;
  EXPECT_TRUE(PassesGates(MakeScene(), {{0, 1, 2}, false}, fit, m, &t));
  EXPECT_NEAR(t, std::abs(0.25 - o_.arm_length_mean_m()) * std::sqrt(3.0) / o_.arm_length_sigma_m(), 1e-12);
  ArmsAtBase past;
  EXPECT_FALSE(MeasureArms(MakeScene(), {{0, 1, 2}, false}, base_ + 0.03 * arms_[0].axis, &past));
}

// Six cameras around one spear (a rig of more than three): a triangle takes three arms, and the
// other three made a second hypothesis at the same base (two targets for one spear). The triangle
// taken grows by the other cameras' arms: one hypothesis of all six, at the base, 0.2 m tall.
TEST_F(CandidateTest, ATriangleTakesTheOtherCamerasArmsAtItsBase) {
  Ring(6);
  for (GroundTile& tile : instant_.tiles) {
    tile = EmptyTile(50, 50, tile.camera_position_rig);
    Paint(tile, 10, 11, 20, 21, 255);  // the pixel at the base (0.01, 0.02)
  }
  const Scene s = MakeScene();
  GroundGrid region;
  region.origin_x_m = region.origin_y_m = -0.5;
  region.resolution_m_per_px = 0.001;
  region.width_px = region.height_px = 1000;
  const std::vector<Hypothesis> chosen = SelectHypotheses(s, region, ListCandidates(s, FindCrossings(arms_, 6, o_)));
  ASSERT_EQ(chosen.size(), 1u);
  EXPECT_EQ(chosen[0].arms.size(), 6u);
  EXPECT_NEAR((chosen[0].base_rig - base_).norm(), 0, 1e-9);
  EXPECT_NEAR(chosen[0].height_m, 0.2, 1e-9);
  EXPECT_NEAR(chosen[0].stem_length_m, 0.2, 1e-9);
}

// The six arms of one spear all follow its 0.2 m height: their mean length is no more certain
// than a triangle's, so t is the triangle's, |l - mu_l| / (sigma_l / sqrt(3)), not sqrt(6)'s.
TEST_F(CandidateTest, AGrownSetIsHeldToItsTrianglesT) {
  Ring(6);
  instant_.tiles[0] = EmptyTile(50, 50, instant_.tiles[0].camera_position_rig);
  Paint(instant_.tiles[0], 10, 11, 20, 21, 255);  // the pixel at the base (0.01, 0.02)
  const Scene s = MakeScene();
  const ArmSet six{{0, 1, 2, 3, 4, 5}, false};
  BaseFit fit;
  ASSERT_TRUE(PlaceBase(s, six, &fit));
  ArmsAtBase m;
  ASSERT_TRUE(MeasureArms(s, six, fit.base, &m));
  EXPECT_EQ(m.sized, 6);
  double t = 0;
  EXPECT_TRUE(PassesGates(s, six, fit, m, &t));
  EXPECT_NEAR(t, std::abs(0.25 - o_.arm_length_mean_m()) * std::sqrt(3.0) / o_.arm_length_sigma_m(), 1e-12);
}

// Eq. 2: the lines' covariance plus mean S times the Steiner ellipse, 2/3 of the corners' scatter:
// corners (0, 0), (3, 0), (0, 3) mm scatter [6 -3; -3 6] mm^2 about their mean; with S 0.3 and the
// lines' 1 mm^2 each way that is [2.2 -0.6; -0.6 2.2] mm^2. Two corners: the lines' alone.
TEST(BaseCovarianceTest, TheSteinerEllipseWidensATrianglesBase) {
  BaseFit fit;
  fit.corners = {{0, 0}, {0.003, 0}, {0, 0.003}};
  fit.corner_mean = Eigen::Vector2d(0.001, 0.001);
  ArmsAtBase m;
  m.info = Eigen::Matrix2d::Identity() * 1e6;
  m.score = 0.3;
  const Eigen::Matrix2d cov = BaseCovariance(fit, m);
  EXPECT_NEAR(cov(0, 0), 2.2e-6, 1e-18);
  EXPECT_NEAR(cov(1, 1), 2.2e-6, 1e-18);
  EXPECT_NEAR(cov(0, 1), -0.6e-6, 1e-18);
  fit.corners.pop_back();
  EXPECT_NEAR((BaseCovariance(fit, m) - Eigen::Matrix2d::Identity() * 1e-6).norm(), 0, 1e-18);
}

// A triangle whose lines do not meet ranks as a pair: a clean pair (its two good arms) comes
// first; a clean triangle before both.
TEST(RankTest, ASpreadTriangleRanksBelowACleanPair) {
  const config::FusionHypotheses o;
  const double triangle = Rank(o, {{0, 1, 2}, false}, false, false, 1e-6, 0.1);
  const double spread = Rank(o, {{0, 1, 2}, false}, true, false, 1e-6, 0.1);
  const double pair = Rank(o, {{0, 1}, false}, false, false, 1e-6, 0.1);
  EXPECT_LT(triangle, pair);
  EXPECT_LT(pair, spread);
}

// Candidates in rank order: one outside the region takes arms 2 and 3 but is not reported; the
// next takes 0 and 1; one sharing arm 2, and one with a line split from blob 0, are skipped; a
// disjoint one is taken.
TEST(SelectTest, EachArmServesOneHypothesis) {
  std::vector<Arm> arms(7);
  arms[4].split_from = 0;
  GroundGrid region;
  region.origin_x_m = region.origin_y_m = -0.5;
  region.resolution_m_per_px = 0.001;
  region.width_px = region.height_px = 1000;
  auto candidate = [](std::vector<int> set, double x) {
    Candidate c;
    c.set.arms = set;
    c.h.base_rig = Eigen::Vector2d(x, 0);
    return c;
  };
  const Instant instant;
  const config::FusionHypotheses o;
  const std::map<std::string, SeenCells> seen;
  const std::vector<Hypothesis> chosen = SelectHypotheses(
      Scene{instant, arms, o, seen, std::sin(o.min_crossing_angle_rad()), false}, region, {candidate({3, 2}, 9), candidate({0, 1}, 0.1), candidate({1, 2}, 0.2), candidate({4, 5}, 0.3),
                     candidate({5, 6}, 0.4)});
  ASSERT_EQ(chosen.size(), 2u);
  EXPECT_EQ(chosen[0].base_rig.x(), 0.1);
  EXPECT_EQ(chosen[1].base_rig.x(), 0.4);
}

}  // namespace
}  // namespace asparagus::fusion::internal
