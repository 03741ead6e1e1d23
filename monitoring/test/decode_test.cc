#include "monitoring/decode.h"

#include <gtest/gtest.h>

#include <random>

namespace asparagus::monitoring {
namespace {

template <class PubSubType>
std::vector<uint8_t> Serialize(typename PubSubType::type sample) {
  PubSubType type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&sample)());
  EXPECT_TRUE(type.serialize(&sample, &payload));
  return std::vector<uint8_t>(payload.data, payload.data + payload.length);
}

diagnostic_msgs::msg::DiagnosticArray Diagnostics() {
  diagnostic_msgs::msg::DiagnosticArray a;
  diagnostic_msgs::msg::DiagnosticStatus s;
  s.level(1);
  s.name("camera_node/cam0");
  s.message("late frames");
  s.hardware_id("serial-1");
  diagnostic_msgs::msg::KeyValue kv;
  kv.key("frames_late");
  kv.value("12");
  s.values({kv});
  a.status({s});
  return a;
}

TEST(Decode, RoundTripOfDiagnostics) {
  std::string error;
  const auto m = Decode<topics::Diagnostics::PubSubType>(Serialize<topics::Diagnostics::PubSubType>(Diagnostics()), &error);
  ASSERT_TRUE(m) << error;
  const auto reports = ToStatusReports(*m);
  ASSERT_EQ(reports.size(), 1u);
  EXPECT_EQ(reports[0].name, "camera_node/cam0");
  EXPECT_EQ(reports[0].level, 1);
  EXPECT_EQ(reports[0].hardware_id, "serial-1");
  EXPECT_EQ(reports[0].values, (KeyValues{{"frames_late", "12"}}));
}

TEST(Decode, RefusesBadBytesWithTheReason) {
  std::string error;
  EXPECT_FALSE(Decode<topics::Diagnostics::PubSubType>({0, 1}, &error));
  EXPECT_EQ(error, "2 bytes, shorter than the 4-byte encapsulation header");
  EXPECT_FALSE(Decode<topics::Diagnostics::PubSubType>({7, 7, 0, 0, 1, 2, 3, 4}, &error));
  EXPECT_EQ(error, "encapsulation 7,7 is not CDR (0,0 or 0,1)");
  std::vector<uint8_t> bytes = Serialize<topics::Diagnostics::PubSubType>(Diagnostics());
  bytes.resize(bytes.size() - 6);
  EXPECT_FALSE(Decode<topics::Diagnostics::PubSubType>(bytes, &error));
  EXPECT_EQ(error.rfind("cut short", 0), 0u) << error;
  EXPECT_FALSE(DecodesAsTopic("rt/diagnostics", bytes, &error));
  EXPECT_TRUE(DecodesAsTopic("rt/not_ours", bytes, &error));
}

TEST(Decode, EveryTopicSurvivesRandomAndCutBytes) {
  std::mt19937 random(1);
  const std::vector<uint8_t> good = Serialize<topics::Diagnostics::PubSubType>(Diagnostics());
  for (const char* topic : {"rt/asparagus/ground_tiles", "rt/asparagus/ground_image", "rt/asparagus/hypotheses",
                            "rt/asparagus/tracks", "rt/asparagus/harvest_targets", "rt/asparagus/calibration",
                            "rt/asparagus/calib_features", "rt/asparagus/odometry", "rt/asparagus/progress",
                            "rt/asparagus/triggers", "rt/diagnostics"}) {
    for (int n = 0; n < 200; ++n) {
      std::vector<uint8_t> bytes(4 + random() % 200);
      for (uint8_t& b : bytes) b = static_cast<uint8_t>(random());
      bytes[0] = 0;
      bytes[1] = 1;
      std::string error;
      DecodesAsTopic(topic, bytes, &error);  // must return, whatever it says
      std::vector<uint8_t> cut(good.begin(), good.begin() + static_cast<long>(random() % good.size()));
      DecodesAsTopic(topic, cut, &error);
    }
  }
}

TEST(Decode, ImageWhoseDataIsNotHeightTimesStep) {
  sensor_msgs::msg::Image image;
  image.height(2);
  image.width(3);
  image.step(3);
  image.encoding("mono8");
  image.data(std::vector<uint8_t>(5));
  EXPECT_EQ(*ImageProblem(image), "data holds 5 bytes, height x step is 6");
  image.data(std::vector<uint8_t>(6));
  EXPECT_FALSE(ImageProblem(image));
  image.step(2);
  image.data(std::vector<uint8_t>(4));
  EXPECT_EQ(*ImageProblem(image), "step 2 is less than the width 3");
}

}  // namespace
}  // namespace asparagus::monitoring
