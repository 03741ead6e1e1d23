#include "camera_node/camera_pipeline.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <thread>

#include "camera_node/test/test_scene.h"

namespace asparagus::camera {
namespace {

using testing::GroundPointAt;
using testing::TestCalibration;
using testing::TestRegion;

// A BayerRG8 frame of soil with small green discs (radius in full-resolution pixels) centred at
// the given pixels, each pixel's colour anti-aliased by 4x4 supersampling.
Frame GreenDiscs(const std::vector<Eigen::Vector2d>& centres, double radius, uint64_t index) {
  Frame f;
  f.camera_id = "cam0";
  f.frame_index = index;
  f.trigger_stamp_ns = 1'000'000'000 + static_cast<int64_t>(index) * 18'181'818;
  f.pixel_format = config::BAYER_RG8;
  f.raw.create(480, 640, CV_8UC1);
  const double soil[3] = {120, 95, 70}, green[3] = {70, 160, 40};
  for (int y = 0; y < 480; ++y)
    for (int x = 0; x < 640; ++x) {
      double cover = 0;
      for (const auto& c : centres) {
        if (std::abs(x - c.x()) > radius + 2 || std::abs(y - c.y()) > radius + 2) continue;
        for (int sy = 0; sy < 4; ++sy)
          for (int sx = 0; sx < 4; ++sx) {
            const double dx = x - 0.375 + 0.25 * sx - c.x(), dy = y - 0.375 + 0.25 * sy - c.y();
            if (dx * dx + dy * dy <= radius * radius) cover += 1.0 / 16;
          }
      }
      const int channel = (y % 2 == 0) ? (x % 2 == 0 ? 0 : 1) : (x % 2 == 0 ? 1 : 2);
      f.raw.at<uint8_t>(y, x) =
          cv::saturate_cast<uint8_t>(soil[channel] + cover * (green[channel] - soil[channel]));
    }
  return f;
}

// Soil maps to 0 (so the centroid sees only the discs), the green to 255.
ProbabilityMapper Chroma() {
  config::MapOptions o;
  o.set_chroma_offset(18);
  o.set_chroma_gain(8);
  return ProbabilityMapper(config::CHROMA, o);
}

// The tile of one frame, for tests that take one at a time.
GroundTile TileOf(CameraPipeline& pipeline, const Frame& frame) {
  GroundTile tile;
  pipeline.Process(frame, &tile);
  return tile;
}

// The centroid of the tile around a ground point, as a ground point.
Eigen::Vector2d CentroidNear(const GroundTile& tile, const Eigen::Vector2d& g, int half = 25) {
  const Eigen::Vector2d uv = tile.grid.ToPixel(g);
  const cv::Rect window(static_cast<int>(uv.x()) - half, static_cast<int>(uv.y()) - half,
                        2 * half + 1, 2 * half + 1);
  const cv::Mat patch = tile.probability(window & cv::Rect(0, 0, tile.probability.cols, tile.probability.rows));
  const cv::Moments m = cv::moments(patch);
  return tile.grid.ToGround({window.x + m.m10 / m.m00, window.y + m.m01 / m.m00});
}

// Paper procedure 2 end to end: spear bases (green discs) seen anywhere in the image, near the
// corners too, land in the tile within 1 mm of their true ground position.
TEST(CameraPipeline, GroundPointsLandWithinOneMillimetre) {
  const auto c = TestCalibration();
  CameraPipeline pipeline(Chroma(), GroundWarp::Build(c, TestRegion(), kMapBinning));
  const std::vector<Eigen::Vector2d> pixels = {{22, 22},   {617, 22},  {22, 457}, {617, 457},
                                               {320, 240}, {160, 120}, {480, 360}};
  const GroundTile tile = TileOf(pipeline, GreenDiscs(pixels, 6, 3));
  EXPECT_EQ(tile.camera_id, "cam0");
  EXPECT_EQ(tile.frame_index, 3u);
  EXPECT_EQ(tile.trigger_stamp_ns, 1'054'545'454);
  EXPECT_EQ(tile.calibration_version, 0u);
  EXPECT_EQ(tile.probability.cols, tile.grid.width_px);
  EXPECT_EQ(tile.probability.rows, tile.grid.height_px);
  EXPECT_EQ(tile.working_threshold, 128u);
  for (const auto& px : pixels) {
    const Eigen::Vector2d g = GroundPointAt(c, px);
    const Eigen::Vector2d found = CentroidNear(tile, g);
    EXPECT_LT((found - g).norm(), 0.001)
        << "pixel " << px.transpose() << ": " << (found - g).norm() * 1000 << " mm";
  }
}

// A new calibration is built on another thread and swapped in between frames; the next tile
// uses it (its version, its region) and still puts the disc at its true place.
TEST(CameraPipeline, RebuildsTheWarpWhenTheCalibrationChanges) {
  const auto nominal = TestCalibration();
  CameraPipeline pipeline(Chroma(), GroundWarp::Build(nominal, TestRegion(), kMapBinning));
  const Frame frame = GreenDiscs({{300, 200}}, 6, 1);
  const GroundTile before = TileOf(pipeline, frame);

  const auto moved = TestCalibration(0.03, 7);
  std::shared_ptr<const GroundWarp> rebuilt;
  std::thread builder([&] { rebuilt = GroundWarp::Build(moved, TestRegion(), kMapBinning); });
  builder.join();
  const auto old_warp = pipeline.warp();
  pipeline.SetWarp(rebuilt);
  const GroundTile after = TileOf(pipeline, frame);

  EXPECT_EQ(before.calibration_version, 0u);
  EXPECT_EQ(after.calibration_version, 7u);
  EXPECT_NEAR(after.grid.origin_x_m - before.grid.origin_x_m, 0.03, 0.0015);
  EXPECT_NEAR(after.camera_position_rig.x() - before.camera_position_rig.x(), 0.03, 1e-12);
  EXPECT_LT((CentroidNear(after, GroundPointAt(moved, {300, 200})) -
             GroundPointAt(moved, {300, 200})).norm(), 0.001);
  EXPECT_EQ(old_warp->calibration().calibration_version, 0u);  // still usable by its holders
}

// A calibration applies from its apply_from stamp on: earlier frames keep the warp they had, and a
// newer warp waiting replaces an older one.
TEST(CameraPipeline, ANewWarpAppliesFromItsStampOn) {
  CameraPipeline pipeline(Chroma(), GroundWarp::Build(TestCalibration(), TestRegion(), kMapBinning));
  const Frame f1 = GreenDiscs({}, 1, 1), f2 = GreenDiscs({}, 1, 2), f3 = GreenDiscs({}, 1, 3);
  pipeline.SetWarp(GroundWarp::Build(TestCalibration(0.01, 4), TestRegion(), kMapBinning), f3.trigger_stamp_ns);
  pipeline.SetWarp(GroundWarp::Build(TestCalibration(0.02, 5), TestRegion(), kMapBinning), f2.trigger_stamp_ns);
  EXPECT_EQ(TileOf(pipeline, f1).calibration_version, 0u);
  EXPECT_EQ(TileOf(pipeline, f2).calibration_version, 5u);
  EXPECT_EQ(TileOf(pipeline, f3).calibration_version, 5u);
}

TEST(CameraPipeline, RejectsFramesOfAnotherCameraOrSize) {
  CameraPipeline pipeline(Chroma(), GroundWarp::Build(TestCalibration(), TestRegion(), kMapBinning));
  Frame other = GreenDiscs({}, 1, 0);
  other.camera_id = "cam1";
  EXPECT_THROW(TileOf(pipeline, other), std::invalid_argument);
  Frame small = GreenDiscs({}, 1, 0);
  small.raw = small.raw(cv::Rect(0, 0, 320, 240)).clone();
  EXPECT_THROW(TileOf(pipeline, small), std::invalid_argument);
}

}  // namespace
}  // namespace asparagus::camera
