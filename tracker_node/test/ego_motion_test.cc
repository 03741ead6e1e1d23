#include "tracker_node/ego_motion.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "tracker_node/test/scenario.h"

namespace asparagus::tracker {
namespace {

GroundGrid Grid(int w, int h) {
  GroundGrid g;
  g.origin_x_m = -0.5;
  g.origin_y_m = -0.4;
  g.resolution_m_per_px = 0.001;
  g.width_px = w;
  g.height_px = h;
  return g;
}

// The ground seen from a rig at `rig_xy` (field frame, metres): a crop of `soil` (1 mm per pixel,
// its pixel (0, 0) at field (0, 0)) starting at the rig's position plus `offset_px`, with
// sub-pixel interpolation.
cv::Mat View(const cv::Mat& soil, const Eigen::Vector2d& rig_xy, int w, int h) {
  cv::Mat M = (cv::Mat_<double>(2, 3) << 1, 0, 100 + rig_xy.x() / 0.001, 0, 1, 100 + rig_xy.y() / 0.001);
  cv::Mat out;
  cv::warpAffine(soil, out, M, cv::Size(w, h), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_REFLECT_101);
  return out;
}

// Bright spear arms that do not move with the ground (a spear's projection moves by its
// parallax), so a corner on them would pull the estimate.
void DrawSpears(cv::Mat& image, int count, double shift_px, uint64_t seed) {
  cv::RNG rng(seed);
  for (int i = 0; i < count; ++i) {
    const cv::Point p(rng.uniform(50, image.cols - 50) + static_cast<int>(shift_px), rng.uniform(50, image.rows - 50));
    for (double a : {0.5, 1.57, 2.6}) {
      cv::line(image, p, p + cv::Point(static_cast<int>(150 * std::cos(a)), static_cast<int>(150 * std::sin(a))),
               cv::Scalar(235), 7);
    }
  }
}

struct ShiftCase {
  Eigen::Vector2d motion_m;
  Eigen::Vector2d predicted_m;
  int spears;
};

class KnownShiftTest : public ::testing::TestWithParam<ShiftCase> {};

TEST_P(KnownShiftTest, RecoversTheShiftWithinAFifthOfAMillimetre) {
  const ShiftCase c = GetParam();
  const int w = 1000, h = 800;
  const cv::Mat soil = testing::SoilTexture(5, w + 300, h + 300);
  GroundImage a{View(soil, Eigen::Vector2d::Zero(), w, h), Grid(w, h)};
  GroundImage b{View(soil, c.motion_m, w, h), Grid(w, h)};
  // The spears' arms shift by 1.5 times the ground's motion between the two frames.
  DrawSpears(a.image, c.spears, 0, 9);
  DrawSpears(b.image, c.spears, -1.5 * c.motion_m.x() / 0.001, 9);

  FlowEgoMotion flow(config::EgoMotionConfig{});
  EXPECT_FALSE(flow.Update(a, Eigen::Vector2d::Zero()).ok);
  const FlowResult r = flow.Update(b, c.predicted_m);
  ASSERT_TRUE(r.ok) << r.failure;
  EXPECT_NEAR(r.motion.translation_m.x(), c.motion_m.x(), 2e-4);
  EXPECT_NEAR(r.motion.translation_m.y(), c.motion_m.y(), 2e-4);
  // The stated sigma is small but not smaller than what the estimate achieved by much.
  EXPECT_LT(std::sqrt(r.motion.covariance_m2(0, 0)), 2e-4);
  EXPECT_GE(r.inliers, 50);
  std::printf("motion (%.2f, %.2f) mm, %d spears: error (%.3f, %.3f) mm, sigma %.3f mm, %d/%d/%d patches\n",
              c.motion_m.x() * 1e3, c.motion_m.y() * 1e3, c.spears, (r.motion.translation_m.x() - c.motion_m.x()) * 1e3,
              (r.motion.translation_m.y() - c.motion_m.y()) * 1e3, std::sqrt(r.motion.covariance_m2(0, 0)) * 1e3,
              r.inliers, r.tracked, r.patches);
}

INSTANTIATE_TEST_SUITE_P(
    Shifts, KnownShiftTest,
    ::testing::Values(ShiftCase{{0.02731, -0.00142}, {0.027, 0}, 0},    // 1.5 m/s
                      ShiftCase{{0.03637, 0.00211}, {0.036, 0}, 12},    // 2 m/s among spears
                      ShiftCase{{0.0401, 0.0003}, {0, 0}, 6},           // no prediction at all
                      ShiftCase{{0.07274, -0.0005}, {0.0727, 0}, 6}));  // a dropped frame at 2 m/s

TEST(FlowEgoMotionTest, FailsWithoutTexture) {
  const int w = 400, h = 300;
  cv::Mat flat(h, w, CV_8UC1, cv::Scalar(60));
  FlowEgoMotion flow(config::EgoMotionConfig{});
  flow.Update({flat, Grid(w, h)}, Eigen::Vector2d::Zero());
  const FlowResult r = flow.Update({flat.clone(), Grid(w, h)}, Eigen::Vector2d(0.03, 0));
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.failure.find("no texture"), std::string::npos) << r.failure;
}

TEST(FlowEgoMotionTest, FailsWhenSpearsCoverTheGround) {
  const int w = 400, h = 300;
  const cv::Mat soil = testing::SoilTexture(5, w + 300, h + 300);
  cv::Mat a = View(soil, Eigen::Vector2d::Zero(), w, h);
  cv::Mat b = View(soil, Eigen::Vector2d(0.03, 0), w, h);
  a.setTo(250);  // everything above the spear threshold
  b.setTo(250);
  FlowEgoMotion flow(config::EgoMotionConfig{});
  flow.Update({a, Grid(w, h)}, Eigen::Vector2d::Zero());
  EXPECT_FALSE(flow.Update({b, Grid(w, h)}, Eigen::Vector2d(0.03, 0)).ok);
}

TEST(FlowEgoMotionTest, RejectsImagesThatDoNotMatchTheirGrid) {
  FlowEgoMotion flow(config::EgoMotionConfig{});
  EXPECT_THROW(flow.Update({cv::Mat(10, 10, CV_8UC1, cv::Scalar(0)), Grid(20, 10)}, Eigen::Vector2d::Zero()),
               std::invalid_argument);
  EXPECT_THROW(flow.Update({cv::Mat(10, 20, CV_8UC3, cv::Scalar(0)), Grid(20, 10)}, Eigen::Vector2d::Zero()),
               std::invalid_argument);
}

TEST(FlowEgoMotionTest, RejectsBadOptions) {
  config::EgoMotionConfig o;
  o.set_window_px(20);
  o.set_min_inliers(1);
  try {
    FlowEgoMotion flow(o);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("ego_motion: window_px: must be odd, got 20"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("ego_motion: min_inliers: must be >= 3, got 1"), std::string::npos) << e.what();
  }
}

TEST(FuseMotionsTest, WeighsByInverseCovariance) {
  PlanarMotion a, b;
  a.translation_m = {0.030, 0.0};
  a.covariance_m2 = Eigen::Matrix2d::Identity() * 1e-8;
  b.translation_m = {0.033, 0.003};
  b.covariance_m2 = Eigen::Matrix2d::Identity() * 2e-8;
  const PlanarMotion f = FuseMotions(a, b);
  EXPECT_NEAR(f.translation_m.x(), 0.031, 1e-12);
  EXPECT_NEAR(f.translation_m.y(), 0.001, 1e-12);
  EXPECT_NEAR(f.covariance_m2(0, 0), 2e-8 / 3, 1e-20);
}

// Flow with a 1.35 mm sigma per step (as in the farm runs) against odometry claiming 0.18 mm: a
// wheel over-reading by 10 % at 27 mm a step is within one step's noise (squared distance about
// 4) but not within ten steps'.
TEST(OdometryGateTest, ASlipUnderOneStepsNoiseIsCaughtOverTheWindow) {
  PlanarMotion flow, odometry;
  flow.translation_m = {0.027, 0.0};
  flow.covariance_m2 = Eigen::Matrix2d::Identity() * 1.35e-3 * 1.35e-3;
  odometry.covariance_m2 = Eigen::Matrix2d::Identity() * 0.18e-3 * 0.18e-3;
  OdometryGate consistent(13.8, 10), slipping(13.8, 10);
  int first_rejected = -1;
  for (int k = 0; k < 20; ++k) {
    odometry.translation_m = flow.translation_m;
    EXPECT_FALSE(consistent.Reject(flow, odometry)) << k;
    odometry.translation_m = flow.translation_m * 1.10;
    if (slipping.Reject(flow, odometry) && first_rejected < 0) first_rejected = k;
  }
  // Summed over n steps: (n 2.7 mm)^2 / (n 1.85 mm^2) > 13.8 from n = 4 on.
  EXPECT_EQ(first_rejected, 3);
  EXPECT_THROW(OdometryGate(0, 10), std::invalid_argument);
  EXPECT_THROW(OdometryGate(13.8, 0), std::invalid_argument);
}

}  // namespace
}  // namespace asparagus::tracker
