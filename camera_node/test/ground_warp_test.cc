#include "camera_node/ground_warp.h"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "camera_node/test/test_scene.h"

namespace asparagus::camera {
namespace {

using testing::GroundPointAt;
using testing::TestCalibration;
using testing::TestRegion;

// Pixels all over the image, the corners (where the distortion is largest) included.
const std::vector<Eigen::Vector2d> kPixels = {{4, 4},     {635, 4},  {4, 475}, {635, 475},
                                              {320, 240}, {100, 50}, {550, 400}, {320, 10}};

TEST(GroundWarp, TileIsTheVisiblePartOfTheRegion) {
  const auto c = TestCalibration();
  const auto warp = GroundWarp::Build(c, TestRegion(), 2);
  const GroundGrid& t = warp->tile_grid();
  EXPECT_DOUBLE_EQ(t.resolution_m_per_px, 0.001);
  // Same lattice as the region.
  EXPECT_NEAR(std::remainder(t.origin_x_m + 0.6, 0.001), 0, 1e-12);
  EXPECT_LT(t.width_px, 1800);
  EXPECT_LT(t.height_px, 1600);
  for (const auto& px : kPixels) {
    const Eigen::Vector2d uv = t.ToPixel(GroundPointAt(c, px));
    EXPECT_GE(uv.x(), 0);
    EXPECT_GE(uv.y(), 0);
    EXPECT_LT(uv.x(), t.width_px);
    EXPECT_LT(uv.y(), t.height_px);
  }
  EXPECT_EQ(warp->camera_position_rig(), c.T_rig_cam.translation());
}

// The footprint is the tile's pixels whose ground point the camera images (CameraModel::Project):
// those inside its spans, and not those just outside them.
TEST(GroundWarp, FootprintIsThePixelsTheCameraSees) {
  const auto c = TestCalibration();
  const auto warp = GroundWarp::Build(c, TestRegion(), 2);
  const GroundGrid& t = warp->tile_grid();
  const TileFootprint& f = warp->footprint();
  ASSERT_EQ(f.Problem(t), "");
  ASSERT_FALSE(f.whole());
  const Pose3 T_cam_rig = c.T_rig_cam.inverse();
  auto sees = [&](int u, int v) {
    const Eigen::Vector2d g = t.ToGround({u, v});
    const auto p = c.model.Project(T_cam_rig * Eigen::Vector3d(g.x(), g.y(), 0));
    return p.has_value() && c.model.InImage(*p);
  };
  int edges_inside = 0;
  for (size_t i = 0; i < f.spans.size(); i += 5) {
    const PixelSpan& s = f.spans[i];
    for (int u = s.begin; u < s.end; u += 13) EXPECT_TRUE(sees(u, s.v)) << u << ", " << s.v;
    EXPECT_TRUE(sees(s.begin, s.v) && sees(s.end - 1, s.v)) << s.v;
    if (s.begin > 0) {
      EXPECT_FALSE(sees(s.begin - 1, s.v)) << s.v;
      ++edges_inside;
    }
    if (s.end < t.width_px) {
      EXPECT_FALSE(sees(s.end, s.v)) << s.v;
      ++edges_inside;
    }
  }
  EXPECT_GT(edges_inside, 0) << "the test camera's footprint should not fill its tile";
  // The test lens's barrel distortion bows the footprint's near edge inward.
  int split_rows = 0;
  for (size_t i = 1; i < f.spans.size(); ++i) split_rows += f.spans[i - 1].v == f.spans[i].v;
  EXPECT_GT(split_rows, 0);
}

// Each tile pixel samples the binned map where CameraModel::Project (with distortion) sees its
// ground point, to the 1/32 px of OpenCV's fixed-point maps.
TEST(GroundWarp, MapPositionsFollowTheDistortedProjection) {
  const auto c = TestCalibration();
  const auto warp = GroundWarp::Build(c, TestRegion(), 2);
  const GroundGrid& t = warp->tile_grid();
  const Pose3 T_cam_rig = c.T_rig_cam.inverse();
  for (const auto& px : kPixels) {
    const Eigen::Vector2d uv = t.ToPixel(GroundPointAt(c, px));
    const int u = static_cast<int>(std::lround(uv.x())), v = static_cast<int>(std::lround(uv.y()));
    const Eigen::Vector2d g = t.ToGround({u, v});
    const auto projected = c.model.Project(T_cam_rig * Eigen::Vector3d(g.x(), g.y(), 0));
    ASSERT_TRUE(projected);
    const auto sampled = warp->MapPosition(u, v);
    ASSERT_TRUE(sampled) << px.transpose();
    const Eigen::Vector2d expected = (*projected - Eigen::Vector2d(0.5, 0.5)) / 2;
    EXPECT_NEAR((*sampled - expected).norm(), 0, 0.03) << px.transpose();
  }
}

// A blob in the map at a known ground point's projection lands in the tile within 1 mm of the
// point, near the corners too.
TEST(GroundWarp, GroundPointLandsWithinOneMillimetre) {
  const auto c = TestCalibration();
  const auto warp = GroundWarp::Build(c, TestRegion(), 2);
  const GroundGrid& t = warp->tile_grid();
  const Pose3 T_cam_rig = c.T_rig_cam.inverse();
  for (const auto& px : kPixels) {
    if (px.x() < 10 || px.y() < 10 || px.x() > 630 || px.y() > 470) continue;  // blob needs room
    const Eigen::Vector2d g = GroundPointAt(c, px);
    const Eigen::Vector2d p = *c.model.Project(T_cam_rig * Eigen::Vector3d(g.x(), g.y(), 0));
    cv::Mat map(240, 320, CV_32F, cv::Scalar(0));
    const Eigen::Vector2d q = (p - Eigen::Vector2d(0.5, 0.5)) / 2;
    for (int y = 0; y < map.rows; ++y)
      for (int x = 0; x < map.cols; ++x)
        map.at<float>(y, x) = 250.f * std::exp(-((x - q.x()) * (x - q.x()) +
                                                  (y - q.y()) * (y - q.y())) / (2 * 1.5 * 1.5));
    cv::Mat map8;
    map.convertTo(map8, CV_8U);
    cv::Mat tile;
    warp->Apply(map8, tile);
    const cv::Moments m = cv::moments(tile);
    ASSERT_GT(m.m00, 0);
    const Eigen::Vector2d found = t.ToGround({m.m10 / m.m00, m.m01 / m.m00});
    EXPECT_LT((found - g).norm(), 0.001) << "pixel " << px.transpose() << " error "
                                         << (found - g).norm() * 1000 << " mm";
  }
}

// The vector path (map padded by a row, as CameraPipeline allocates it) and the scalar path
// give the same tile.
TEST(GroundWarp, VectorAndScalarSamplingAgree) {
  const auto warp = GroundWarp::Build(TestCalibration(), TestRegion(), 2);
  cv::Mat storage(241, 320, CV_8UC1);
  cv::randu(storage, 0, 256);
  const cv::Mat padded = storage.rowRange(0, 240);
  const cv::Mat tight = padded.clone();
  cv::Mat a, b;
  warp->Apply(padded, a);
  warp->Apply(tight, b);
  EXPECT_EQ(cv::countNonZero(a != b), 0);
  EXPECT_GT(cv::countNonZero(a), a.total() / 2);
}

TEST(GroundWarp, RejectsBadInputs) {
  auto c = TestCalibration();
  EXPECT_THROW(GroundWarp::Build(c, TestRegion(), 3), std::invalid_argument);
  GroundGrid far = TestRegion();
  far.origin_x_m = 8;
  EXPECT_THROW(GroundWarp::Build(c, far, 2), std::invalid_argument);
  const auto warp = GroundWarp::Build(c, TestRegion(), 2);
  cv::Mat tile;
  EXPECT_THROW(warp->Apply(cv::Mat(480, 640, CV_8UC1), tile), std::invalid_argument);
}

}  // namespace
}  // namespace asparagus::camera
