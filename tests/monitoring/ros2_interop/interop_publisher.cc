// Our Fast DDS writers of rt/asparagus/ground_image and rt/diagnostics (common/dds.h, the QoS of
// deploy/dds/qos.xml, UDP only: multi_host_udp.xml) publishing known samples at 20 Hz until SIGINT,
// for ros2_interop_test's Cyclone DDS readers.
//   interop_publisher DOMAIN
// Sample k: image 64 x 48 mono8, stamp (1000 + k) s + 500 ns, frame "rig", pixel i = (i + k) % 251;
// diagnostics: one status "camera_node/cam0", level WARN, message "late frames", hardware "serial-7",
// values frames_late = k, frame_rate_hz = 55.
#include <cstdio>
#include <cstdlib>

#include "common/dds.h"
#include "common/node_main.h"
#include "common/topics.h"

int main(int argc, char** argv) {
  namespace dds = asparagus::dds;
  namespace topics = asparagus::topics;
  using asparagus::RunMain;
  using asparagus::WaitForShutdown;
  if (argc != 2) {
    std::fprintf(stderr, "usage: interop_publisher DOMAIN\n");
    return 2;
  }
  return RunMain("interop_publisher", [&]() -> int {
    dds::LoadProfiles({ASPARAGUS_SOURCE_DIR "/deploy/dds/qos.xml", ASPARAGUS_SOURCE_DIR "/deploy/dds/multi_host_udp.xml"});
    dds::Participant participant(static_cast<uint32_t>(std::atoi(argv[1])), "interop_publisher");
    dds::Writer<topics::GroundImage> images(participant);
    dds::Writer<topics::Diagnostics> diagnostics(participant);
    for (uint32_t k = 0; !WaitForShutdown(std::chrono::milliseconds(50)); ++k) {
      sensor_msgs::msg::Image image;
      image.header().stamp().sec(static_cast<int32_t>(1000 + k));
      image.header().stamp().nanosec(500);
      image.header().frame_id("rig");
      image.height(48);
      image.width(64);
      image.encoding("mono8");
      image.is_bigendian(0);
      image.step(64);
      std::vector<uint8_t> data(64 * 48);
      for (size_t i = 0; i < data.size(); ++i) data[i] = static_cast<uint8_t>((i + k) % 251);
      image.data(std::move(data));
      images.Write(image);
      diagnostic_msgs::msg::DiagnosticArray array;
      array.header().stamp().sec(static_cast<int32_t>(1000 + k));
      diagnostic_msgs::msg::DiagnosticStatus status;
      status.level(1);
      status.name("camera_node/cam0");
      status.message("late frames");
      status.hardware_id("serial-7");
      diagnostic_msgs::msg::KeyValue late, rate;
      late.key("frames_late");
      late.value(std::to_string(k));
      rate.key("frame_rate_hz");
      rate.value("55");
      status.values({late, rate});
      array.status({status});
      diagnostics.Write(array);
    }
    return 0;
  });
}
