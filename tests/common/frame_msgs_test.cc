// A raw frame through its converter to CameraFrame, and through its CDR bytes, and back: every
// field as it went in; bytes that are not a CameraFrame, or a message that does not describe its
// own pixels, are refused with the reason (never anything but std::invalid_argument).
#include "common/frame_msgs.h"

#include <gtest/gtest.h>

#include <cstring>
#include <random>

namespace asparagus {
namespace {

Frame RandomFrame(config::PixelFormat format, int w, int h, uint32_t seed) {
  Frame f;
  f.camera_id = "cam1";
  f.trigger_stamp_ns = 1'700'000'000'123'456'789;
  f.frame_index = 4242;
  f.pixel_format = format;
  f.raw = cv::Mat(h, w, format == config::RGB8 ? CV_8UC3 : CV_8UC1);
  std::mt19937 rng(seed);
  for (size_t i = 0; i < f.raw.total() * f.raw.elemSize(); ++i) f.raw.data[i] = static_cast<uint8_t>(rng());
  return f;
}

void ExpectSame(const Frame& got, const Frame& want) {
  EXPECT_EQ(got.camera_id, want.camera_id);
  EXPECT_EQ(got.trigger_stamp_ns, want.trigger_stamp_ns);
  EXPECT_EQ(got.frame_index, want.frame_index);
  EXPECT_EQ(got.pixel_format, want.pixel_format);
  ASSERT_EQ(got.raw.size(), want.raw.size());
  ASSERT_EQ(got.raw.type(), want.raw.type());
  EXPECT_EQ(0, std::memcmp(got.raw.data, want.raw.data, want.raw.total() * want.raw.elemSize()));
}

TEST(FrameMsgsTest, EachPixelFormatRoundTripsEveryFieldThroughTheMessageAndItsBytes) {
  const std::pair<config::PixelFormat, const char*> formats[] = {
      {config::BAYER_RG8, "bayer_rggb8"}, {config::MONO8, "mono8"}, {config::RGB8, "rgb8"}};
  for (const auto& [format, encoding] : formats) {
    const Frame f = RandomFrame(format, 8, 6, 7);
    asparagus_msgs::msg::CameraFrame m;
    ToMsg(f, &m);
    EXPECT_EQ(m.encoding(), encoding);
    EXPECT_EQ(m.header().frame_id(), "cam1");
    EXPECT_EQ(m.header().stamp().sec(), 1'700'000'000);
    EXPECT_EQ(m.header().stamp().nanosec(), 123'456'789u);
    EXPECT_EQ(m.width(), 8u);
    EXPECT_EQ(m.height(), 6u);
    EXPECT_EQ(m.step(), format == config::RGB8 ? 24u : 8u);
    ExpectSame(FromMsg(m), f);
    std::vector<uint8_t> bytes;
    SerializeFrame(f, &bytes);
    // Encapsulation CDR_LE (0x0001), options 0; then XCDR1 of the fields.
    ASSERT_GE(bytes.size(), 4u);
    EXPECT_EQ(bytes[0], 0);
    EXPECT_EQ(bytes[1], 1);
    ExpectSame(DeserializeFrame(bytes.data(), bytes.size()), f);
  }
}

TEST(FrameMsgsTest, AFrameWithRowPaddingIsRecordedWithoutIt) {
  const Frame whole = RandomFrame(config::MONO8, 10, 4, 3);
  Frame part = whole;
  part.raw = whole.raw(cv::Rect(2, 0, 6, 4));  // rows 10 bytes apart, 6 wide
  asparagus_msgs::msg::CameraFrame m;
  ToMsg(part, &m);
  EXPECT_EQ(m.step(), 6u);
  ASSERT_EQ(m.data().size(), 24u);
  EXPECT_EQ(m.data()[6], whole.raw.at<uint8_t>(1, 2));
}

TEST(FrameMsgsTest, AMessageThatDoesNotDescribeItsPixelsIsRefusedWithTheReason) {
  asparagus_msgs::msg::CameraFrame good;
  ToMsg(RandomFrame(config::BAYER_RG8, 8, 6, 1), &good);
  auto refusal = [](asparagus_msgs::msg::CameraFrame m) {
    try {
      FromMsg(m);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  auto m = good;
  m.encoding("yuv422");
  EXPECT_NE(refusal(m).find("unknown encoding 'yuv422'"), std::string::npos) << refusal(m);
  m = good;
  m.step(9);
  EXPECT_NE(refusal(m).find("step 9"), std::string::npos) << refusal(m);
  m = good;
  m.data().pop_back();
  EXPECT_NE(refusal(m).find("47 bytes of data, 8x6 bayer_rggb8 needs 48"), std::string::npos) << refusal(m);
  m = good;
  m.width(0);
  m.step(0);
  EXPECT_NE(refusal(m).find("outside 1..16384"), std::string::npos) << refusal(m);
}

TEST(FrameMsgsTest, BytesCutShortAtEveryLengthOrWithABadEncapsulationAreRefused) {
  std::vector<uint8_t> bytes;
  SerializeFrame(RandomFrame(config::RGB8, 4, 2, 5), &bytes);
  for (size_t n = 0; n < bytes.size(); ++n) {
    EXPECT_THROW(DeserializeFrame(bytes.data(), n), std::invalid_argument) << n << " bytes";
  }
  std::vector<uint8_t> bad = bytes;
  bad[1] = 0x77;  // no such encapsulation
  EXPECT_THROW(DeserializeFrame(bad.data(), bad.size()), std::invalid_argument);
  bad = bytes;
  bad[bad.size() - 24 - 1] ^= 0x40;  // the top byte of the data's length: far beyond the bytes
  EXPECT_THROW(DeserializeFrame(bad.data(), bad.size()), std::invalid_argument);
}

}  // namespace
}  // namespace asparagus
