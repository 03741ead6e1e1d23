#include "common/features.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

namespace asparagus {
namespace {

config::CalibFeatureOptions Options() {
  config::CalibFeatureOptions o;
  o.set_max_keypoints(800);
  o.set_grid_cols(8);
  o.set_grid_rows(6);
  o.set_fast_threshold(10);
  o.set_pyramid_levels(4);
  return o;
}

// Soil-like texture: blurred noise, stronger in the left half, so that an unspread detector
// would put nearly all its keypoints there.
cv::Mat Texture() {
  cv::Mat noise(480, 640, CV_8UC1);
  cv::setRNGSeed(3);
  cv::randu(noise, 0, 255);
  cv::GaussianBlur(noise, noise, cv::Size(5, 5), 1.2);
  cv::Mat right = noise(cv::Rect(320, 0, 320, 480));
  right.convertTo(right, CV_8UC1, 0.6, 50);
  return noise;
}

TEST(FeaturesTest, OrbKeypointsSpreadOverTheGrid) {
  const CameraFeatures f = ExtractFeatures(Texture(), "cam0", 42, Options());
  EXPECT_EQ(f.camera_id, "cam0");
  EXPECT_EQ(f.stamp_ns, 42);
  EXPECT_EQ(f.image_width_px, 640);
  ASSERT_GT(f.keypoints.size(), 300u);
  EXPECT_LE(f.keypoints.size(), 800u);
  EXPECT_EQ(f.descriptors.rows, static_cast<int>(f.keypoints.size()));
  EXPECT_EQ(f.descriptors.cols, 32);
  std::vector<int> per_cell(48, 0);
  int right = 0;
  for (const Keypoint& k : f.keypoints) {
    ++per_cell[static_cast<size_t>(static_cast<int>(k.y_px / 80) * 8 + static_cast<int>(k.x_px / 80))];
    right += k.x_px >= 320;
  }
  int empty_cells = 0;
  for (int n : per_cell) empty_cells += n < 3;
  std::printf("%zu keypoints, %d right, %d cells under 3\n", f.keypoints.size(), right, empty_cells);
  EXPECT_EQ(empty_cells, 0);
  EXPECT_GT(right, 0.3 * static_cast<double>(f.keypoints.size()));
}

TEST(FeaturesTest, RejectsColourImage) {
  EXPECT_THROW(ExtractFeatures(cv::Mat(10, 10, CV_8UC3), "cam1", 0, Options()), std::invalid_argument);
}

}  // namespace
}  // namespace asparagus
