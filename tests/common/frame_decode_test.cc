#include "common/frame_decode.h"

#include <gtest/gtest.h>

#include <stdexcept>
#include <vector>

namespace asparagus {
namespace {

Frame MakeFrame(config::PixelFormat format, cv::Mat raw) {
  Frame f;
  f.camera_id = "cam0";
  f.pixel_format = format;
  f.raw = std::move(raw);
  return f;
}

// An RGGB mosaic of a uniform colour (r, g1 on the R row, g2 on the B row, b).
cv::Mat Mosaic(int w, int h, uint8_t r, uint8_t g1, uint8_t g2, uint8_t b) {
  cv::Mat m(h, w, CV_8UC1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      m.at<uint8_t>(y, x) = (y % 2 == 0) ? (x % 2 == 0 ? r : g1) : (x % 2 == 0 ? g2 : b);
  return m;
}

TEST(Decode, BayerRggbDemosaicsToTheMosaicColour) {
  const cv::Mat rgb = DecodeRgb(MakeFrame(config::BAYER_RG8, Mosaic(16, 12, 200, 90, 90, 30)));
  ASSERT_EQ(rgb.type(), CV_8UC3);
  const cv::Vec3b centre = rgb.at<cv::Vec3b>(6, 8);
  EXPECT_EQ(centre[0], 200);  // R first: the R sample is at (0, 0)
  EXPECT_EQ(centre[1], 90);
  EXPECT_EQ(centre[2], 30);
}

TEST(Decode, BayerBinningTakesRMeanGreenAndB) {
  const Frame f = MakeFrame(config::BAYER_RG8, Mosaic(8, 4, 200, 91, 100, 30));
  std::vector<uint8_t> r(4), g(4), b(4);
  BinRow(f, 1, r.data(), g.data(), b.data());
  EXPECT_EQ(r[2], 200);
  EXPECT_EQ(g[2], 96);  // (91 + 100 + 1) / 2
  EXPECT_EQ(b[2], 30);
  const cv::Mat binned = BinRgb(f);
  EXPECT_EQ(binned.size(), cv::Size(4, 2));
  EXPECT_EQ(binned.at<cv::Vec3b>(0, 0), cv::Vec3b(200, 96, 30));
}

TEST(Decode, Rgb8KeepsChannelOrderAndBinsByMean) {
  cv::Mat raw(2, 2, CV_8UC3);
  raw.at<cv::Vec3b>(0, 0) = {10, 20, 30};
  raw.at<cv::Vec3b>(0, 1) = {20, 30, 40};
  raw.at<cv::Vec3b>(1, 0) = {30, 40, 50};
  raw.at<cv::Vec3b>(1, 1) = {41, 50, 60};
  const Frame f = MakeFrame(config::RGB8, raw);
  EXPECT_EQ(DecodeRgb(f).at<cv::Vec3b>(1, 1), cv::Vec3b(41, 50, 60));
  EXPECT_EQ(BinRgb(f).at<cv::Vec3b>(0, 0), cv::Vec3b(25, 35, 45));  // 101 / 4 rounds to 25
}

TEST(Decode, Mono8GivesGrey) {
  cv::Mat raw(2, 4, CV_8UC1, cv::Scalar(77));
  raw.at<uint8_t>(0, 0) = 81;
  const Frame f = MakeFrame(config::MONO8, raw);
  EXPECT_EQ(DecodeRgb(f).at<cv::Vec3b>(0, 0), cv::Vec3b(81, 81, 81));
  EXPECT_EQ(BinRgb(f).at<cv::Vec3b>(0, 0), cv::Vec3b(78, 78, 78));
}

TEST(Decode, RejectsBufferThatDoesNotMatchTheFormat) {
  const Frame f = MakeFrame(config::RGB8, cv::Mat(4, 4, CV_8UC1, cv::Scalar(0)));
  try {
    CheckFrame(f);
    FAIL() << "accepted a 1-channel RGB8 buffer";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("cam0"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("RGB8"), std::string::npos) << e.what();
  }
  EXPECT_THROW(CheckFrame(MakeFrame(config::MONO8, cv::Mat(3, 4, CV_8UC1))), std::invalid_argument);
  EXPECT_THROW(CheckFrame(MakeFrame(config::PIXEL_FORMAT_UNSPECIFIED, cv::Mat(4, 4, CV_8UC1))),
               std::invalid_argument);
}

config::Camera SmallCamera(config::PixelFormat format) {
  config::Camera c;
  c.set_id("cam1");
  c.set_pixel_format(format);
  c.set_width_px(4);
  c.set_height_px(2);
  return c;
}

TEST(FrameFromBuffer, CopiesABufferOfTheConfiguredFormatAndSize) {
  std::vector<uint8_t> pixels(4 * 2 * 3);
  for (size_t i = 0; i < pixels.size(); ++i) pixels[i] = static_cast<uint8_t>(i);
  StreamBuffer b{config::RGB8, 4, 2, pixels.data(), pixels.size(), 123, 9};
  std::string problem;
  const std::optional<Frame> f = FrameFromBuffer(SmallCamera(config::RGB8), b, &problem);
  ASSERT_TRUE(f) << problem;
  EXPECT_EQ(f->camera_id, "cam1");
  EXPECT_EQ(f->trigger_stamp_ns, 123);
  EXPECT_EQ(f->frame_index, 9u);
  ASSERT_EQ(f->raw.type(), CV_8UC3);
  EXPECT_EQ(f->raw.size(), cv::Size(4, 2));
  EXPECT_EQ(f->raw.at<cv::Vec3b>(1, 3), cv::Vec3b(21, 22, 23));
  pixels[21] = 0;  // copied, not wrapped
  EXPECT_EQ(f->raw.at<cv::Vec3b>(1, 3)[0], 21);
}

TEST(FrameFromBuffer, RefusesAnotherFormatSizeOrTooFewBytes) {
  std::vector<uint8_t> pixels(4 * 2 * 3);
  const config::Camera camera = SmallCamera(config::RGB8);
  std::string problem;
  EXPECT_FALSE(FrameFromBuffer(camera, {config::MONO8, 4, 2, pixels.data(), pixels.size(), 1, 1}, &problem));
  EXPECT_EQ(problem, "camera cam1: frame 4x2 of 24 bytes does not match the configured size and pixel format");
  EXPECT_FALSE(FrameFromBuffer(camera, {config::RGB8, 2, 4, pixels.data(), pixels.size(), 1, 1}, &problem));
  EXPECT_FALSE(FrameFromBuffer(camera, {config::RGB8, 4, 2, pixels.data(), 23, 1, 1}, &problem));
  EXPECT_EQ(problem, "camera cam1: frame 4x2 of 23 bytes does not match the configured size and pixel format");
  EXPECT_FALSE(FrameFromBuffer(camera, {config::RGB8, 4, 2, nullptr, 0, 1, 1}, &problem));
  EXPECT_FALSE(FrameFromBuffer(camera, {config::RGB8, -4, -2, pixels.data(), pixels.size(), 1, 1}, &problem));
}

}  // namespace
}  // namespace asparagus
