#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "common/geometry.h"

namespace asparagus {
namespace {

CameraModel TestCamera() {
  CameraModel c;
  c.width_px = 2048;
  c.height_px = 1536;
  c.fx_px = 1800;
  c.fy_px = 1795;
  c.cx_px = 1020.3;
  c.cy_px = 770.8;
  c.distortion = {-0.12, 0.05, 0.0008, -0.0006, -0.01};
  return c;
}

TEST(GeometryTest, UndistortInvertsDistortToTheImageCorners) {
  const CameraModel c = TestCamera();
  for (const Eigen::Vector2d& px : {Eigen::Vector2d(0, 0), Eigen::Vector2d(2047, 1535), Eigen::Vector2d(1024, 10)}) {
    const Eigen::Vector3d ray = c.Ray(px);
    const auto back = c.Project(ray);
    ASSERT_TRUE(back.has_value());
    EXPECT_NEAR((*back - px).norm(), 0, 1e-9);
  }
}

TEST(GeometryTest, HomographyMapsGroundPointsToTheirUndistortedPixels) {
  const CameraModel c = TestCamera();
  const Pose3 T_rig_cam = LookAt({-0.35, 0.2, 0.6}, {0, 0, 0});
  const Eigen::Matrix3d H = GroundToImageHomography(c.K(), T_rig_cam);
  for (const Eigen::Vector3d& p_rig : {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.12, -0.07, 0)}) {
    const Eigen::Vector3d p_cam = T_rig_cam.inverse() * p_rig;
    const Eigen::Vector2d undistorted = (c.K() * p_cam).hnormalized();
    const Eigen::Vector2d via_h = (H * Eigen::Vector3d(p_rig.x(), p_rig.y(), 1)).hnormalized();
    EXPECT_NEAR((via_h - undistorted).norm(), 0, 1e-9);
  }
}

TEST(GeometryTest, LookAtPointsTheOpticalAxisAtTheTarget) {
  const Eigen::Vector3d eye(-0.3, 0.25, 0.62), target(0.05, -0.02, 0);
  const Pose3 T_rig_cam = LookAt(eye, target);
  const Eigen::Vector3d p_cam = T_rig_cam.inverse() * target;
  EXPECT_NEAR(p_cam.x(), 0, 1e-12);
  EXPECT_NEAR(p_cam.y(), 0, 1e-12);
  EXPECT_NEAR(p_cam.z(), (target - eye).norm(), 1e-12);
  // Image "down" points toward the ground.
  EXPECT_LT((T_rig_cam.linear() * Eigen::Vector3d::UnitY()).z(), 0);
  EXPECT_NEAR(T_rig_cam.linear().determinant(), 1, 1e-12);
}

TEST(GeometryTest, GroundAlignmentPutsThePlaneAtZeroWithZAlongItsNormal) {
  const double a = 0.05, b = -0.03, c = 0.4;
  const Pose3 T_g_f = GroundAlignment(a, b, c);
  for (const Eigen::Vector2d& xy : {Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 2), Eigen::Vector2d(-3, 0.5)}) {
    const Eigen::Vector3d p_f(xy.x(), xy.y(), a * xy.x() + b * xy.y() + c);
    EXPECT_NEAR((T_g_f * p_f).z(), 0, 1e-12);
  }
  // A point 0.1 m above the plane along its normal is at z = 0.1.
  const Eigen::Vector3d n = Eigen::Vector3d(-a, -b, 1).normalized();
  EXPECT_NEAR((T_g_f * (Eigen::Vector3d(0, 0, c) + 0.1 * n)).z(), 0.1, 1e-12);
  // The origin of f lies straight above the origin of g.
  const Eigen::Vector3d o = T_g_f * Eigen::Vector3d::Zero();
  EXPECT_NEAR(o.x(), 0, 1e-12);
  EXPECT_NEAR(o.y(), 0, 1e-12);
}

TEST(GeometryTest, GroundGridMapsPixelCentres) {
  GroundGrid g{-0.5, -0.4, 0.001, 1000, 800};
  EXPECT_NEAR(g.ToGround({0, 0}).x(), -0.5, 1e-15);
  EXPECT_NEAR(g.ToGround({500, 400}).y(), 0.0, 1e-15);
  EXPECT_NEAR((g.ToPixel(g.ToGround({12.5, 7.25})) - Eigen::Vector2d(12.5, 7.25)).norm(), 0, 1e-9);
  const Eigen::Vector3d m = g.PixelToGround() * Eigen::Vector3d(999, 799, 1);
  EXPECT_NEAR(m.x(), 0.499, 1e-12);
  EXPECT_NEAR(m.y(), 0.399, 1e-12);
}

TEST(GeometryTest, RoundToPixelRoundsAsLroundAndSendsNonFiniteValuesOutside) {
  for (double v : {0.0, 0.49999999999999994, 0.5, 1.5, 2.5, -0.5, -0.49999999999999994, -1.5, -2.5, 799.4999,
                   799.5, -1e-300, 1073741823.4}) {
    EXPECT_EQ(RoundToPixel(v), std::lround(v)) << v;
  }
  EXPECT_EQ(RoundToPixel(std::nan("")), -1073741824);
  EXPECT_EQ(RoundToPixel(1e20), -1073741824);
  EXPECT_EQ(RoundToPixel(-std::numeric_limits<double>::infinity()), -1073741824);
  // Pixel 0's square reaches half a pixel either side of its centre at x = -0.5.
  const GroundGrid g{-0.5, -0.4, 0.001, 1000, 800};
  EXPECT_EQ(g.NearestPixel({-0.50049, -0.4}), Eigen::Vector2i(0, 0));
  EXPECT_EQ(g.NearestPixel({-0.50051, -0.4}), Eigen::Vector2i(-1, 0));
  EXPECT_EQ(g.NearestPixel({0.0123, 0.0}), Eigen::Vector2i(512, 400));
}

TEST(GeometryTest, GroundGridGrowsByWholePixelsAndContainsHalfAPixelPastItsCentres) {
  const GroundGrid g{-0.5, -0.4, 0.001, 1000, 800};
  const GroundGrid grown = g.Grown(100);
  EXPECT_EQ(grown.width_px, 1200);
  EXPECT_EQ(grown.height_px, 1000);
  EXPECT_NEAR((grown.ToPixel(g.ToGround({0, 0})) - Eigen::Vector2d(100, 100)).norm(), 0, 1e-9);
  EXPECT_NEAR(grown.ToGround({1199, 999}).x(), 0.599, 1e-12);
  // Pixel 0's centre is at x = -0.5: the grid reaches from -0.5005 to 0.4995 (half-open).
  EXPECT_TRUE(g.Contains({-0.50049, 0.0}));
  EXPECT_FALSE(g.Contains({-0.50051, 0.0}));
  EXPECT_TRUE(g.Contains({0.49949, 0.39949}));
  EXPECT_FALSE(g.Contains({0.49951, 0.0}));
  EXPECT_FALSE(g.Contains({0.0, 0.39951}));
  EXPECT_FALSE(g.Contains({0.0, -0.40051}));
  EXPECT_TRUE(grown.Contains({0.55, -0.45}));
}

}  // namespace
}  // namespace asparagus
