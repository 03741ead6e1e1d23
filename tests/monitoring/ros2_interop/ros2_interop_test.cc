// ROS 2 interop: Cyclone DDS readers set up as rmw_cyclonedds sets up a ROS 2 subscription (rosidl's
// type names pkg::msg::dds_::Type_, XCDR1 only, no type information, KEEP_LAST best-effort and
// reliable readers) receive rt/asparagus/ground_image as sensor_msgs/Image and rt/diagnostics as
// diagnostic_msgs/DiagnosticArray from our Fast DDS writers (interop_publisher), field for field.
// A change of our IDL, QoS or discovery data that a ROS 2 tool would not read fails here. Runs in a
// network namespace of its own (in_netns.sh).
#include <dds/dds.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include "ros2_types.h"
#include "tests/monitoring/ros2_interop/rmw_reader.h"
#include "tests/support/test_support.h"

namespace asparagus::testing {
namespace {

using std::chrono::seconds;

class CycloneReaders : public ::testing::Test {
 protected:
  void SetUp() override {
    setenv("CYCLONEDDS_URI", ros2_interop::kCycloneConfig, 1);
    domain_ = TestDomainId();
    participant_ = dds_create_participant(domain_, nullptr, nullptr);
    ASSERT_GT(participant_, 0) << dds_strretcode(participant_);
  }
  void TearDown() override { dds_delete(participant_); }

  dds_entity_t Reader(const dds_topic_descriptor_t* type, const char* topic, dds_reliability_kind_t reliability,
                      std::string* type_name) {
    const dds_entity_t r = ros2_interop::RmwReader(participant_, type, topic, reliability, type_name);
    EXPECT_GT(r, 0) << dds_strretcode(r);
    return r;
  }

  // Takes samples of `reader` until `check` accepts one (true) or the deadline passes.
  template <class T, class Check>
  bool TakeUntil(dds_entity_t reader, Check check) {
    return WaitUntil(
        [&] {
          void* samples[1] = {nullptr};
          dds_sample_info_t info[1];
          const int n = dds_take(reader, samples, info, 1, 1);
          bool ok = n > 0 && info[0].valid_data && check(*static_cast<const T*>(samples[0]));
          if (n > 0) dds_return_loan(reader, samples, n);
          return ok;
        },
        seconds(30), std::chrono::milliseconds(10));
  }

  void StartPublisher() {
    publisher_ = std::make_unique<ChildProcess>(
        std::vector<std::string>{INTEROP_PUBLISHER_BINARY, std::to_string(domain_)}, log_.path() + "/publisher.log");
  }

  uint32_t domain_ = 0;
  dds_entity_t participant_ = 0;
  TempDir log_;
  std::unique_ptr<ChildProcess> publisher_;
};

TEST_F(CycloneReaders, ReceiveTheGroundImageAsSensorMsgsImage) {
  std::string type_name;
  const dds_entity_t reader = Reader(&sensor_msgs_msg_dds__Image__desc, "rt/asparagus/ground_image",
                                     DDS_RELIABILITY_BEST_EFFORT, &type_name);
  EXPECT_EQ(type_name, "sensor_msgs::msg::dds_::Image_");
  StartPublisher();
  int images = 0;
  const bool received = TakeUntil<sensor_msgs_msg_dds__Image_>(reader, [&](const sensor_msgs_msg_dds__Image_& m) {
    const int k = m.header.stamp.sec - 1000;
    EXPECT_GE(k, 0);
    EXPECT_EQ(m.header.stamp.nanosec, 500u);
    EXPECT_STREQ(m.header.frame_id, "rig");
    EXPECT_EQ(m.height, 48u);
    EXPECT_EQ(m.width, 64u);
    EXPECT_STREQ(m.encoding, "mono8");
    EXPECT_EQ(m.is_bigendian, 0);
    EXPECT_EQ(m.step, 64u);
    EXPECT_EQ(m.data._length, 64u * 48u);
    int wrong = 0;
    for (uint32_t i = 0; i < m.data._length; ++i) wrong += m.data._buffer[i] != static_cast<uint8_t>((i + k) % 251);
    EXPECT_EQ(wrong, 0);
    return ++images >= 3;  // three in a row, each checked
  });
  EXPECT_TRUE(received) << "no sensor_msgs/Image from our writer within 30 s";
}

TEST_F(CycloneReaders, ReceiveTheDiagnosticsWithReliableAndBestEffortReaders) {
  std::string reliable_type, best_effort_type;
  const dds_entity_t reliable = Reader(&diagnostic_msgs_msg_dds__DiagnosticArray__desc, "rt/diagnostics",
                                       DDS_RELIABILITY_RELIABLE, &reliable_type);
  const dds_entity_t best_effort = Reader(&diagnostic_msgs_msg_dds__DiagnosticArray__desc, "rt/diagnostics",
                                          DDS_RELIABILITY_BEST_EFFORT, &best_effort_type);
  EXPECT_EQ(reliable_type, "diagnostic_msgs::msg::dds_::DiagnosticArray_");
  StartPublisher();
  auto check = [](const diagnostic_msgs_msg_dds__DiagnosticArray_& m) {
    EXPECT_EQ(m.status._length, 1u);
    if (m.status._length != 1) return false;
    const auto& s = m.status._buffer[0];
    EXPECT_EQ(s.level, 1);
    EXPECT_STREQ(s.name, "camera_node/cam0");
    EXPECT_STREQ(s.message, "late frames");
    EXPECT_STREQ(s.hardware_id, "serial-7");
    EXPECT_EQ(s.values._length, 2u);
    if (s.values._length != 2) return false;
    EXPECT_STREQ(s.values._buffer[0].key, "frames_late");
    EXPECT_EQ(std::string(s.values._buffer[0].value), std::to_string(m.header.stamp.sec - 1000));
    EXPECT_STREQ(s.values._buffer[1].key, "frame_rate_hz");
    EXPECT_STREQ(s.values._buffer[1].value, "55");
    return true;
  };
  EXPECT_TRUE(TakeUntil<diagnostic_msgs_msg_dds__DiagnosticArray_>(reliable, check)) << "reliable reader";
  EXPECT_TRUE(TakeUntil<diagnostic_msgs_msg_dds__DiagnosticArray_>(best_effort, check)) << "best-effort reader";
}

}  // namespace
}  // namespace asparagus::testing
