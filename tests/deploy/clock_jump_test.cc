// A step of one host's wall clock (issue 34 item 6), on a real tracker_node: libfaketime in front
// of the process steps its CLOCK_REALTIME by an hour (its monotonic clock is left alone, as an NTP
// step leaves it). The node's next diagnostics report is a warning that names the step, and it
// goes on reporting; its stamps show the hour, so the step did reach the process.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <mutex>
#include <regex>
#include <sstream>

#include "common/dds.h"
#include "common/diagnostics.h"
#include "common/msg_conversions.h"
#include "common/topics.h"
#include "tests/support/test_support.h"

namespace asparagus {
namespace {

using namespace std::chrono_literals;

std::string Value(const diagnostic_msgs::msg::DiagnosticStatus& s, const std::string& key) {
  for (const auto& kv : s.values()) {
    if (kv.key() == key) return kv.value();
  }
  return "absent";
}

std::string TrackerConfig(uint32_t domain) {
  std::ifstream in(std::string(ASPARAGUS_SOURCE_DIR) + "/deploy/config/tracker_node.pbtxt");
  std::stringstream text;
  text << in.rdbuf();
  const std::string deploy = std::string(ASPARAGUS_SOURCE_DIR) + "/deploy/";
  std::string config = std::regex_replace(text.str(), std::regex("rig_file: \"rig.pbtxt\""),
                                          "rig_file: \"" + deploy + "config/rig.pbtxt\"");
  return std::regex_replace(config, std::regex("dds \\{[^}]*\\}"),
                            "dds { domain_id: " + std::to_string(domain) + " profiles_file: \"" + deploy +
                                "dds/qos.xml\" profiles_file: \"" + deploy + "dds/single_host.xml\" }");
}

TEST(ClockJumpTest, ANodeWhoseWallClockStepsSaysSoAndGoesOn) {
  ASSERT_TRUE(std::filesystem::exists(ASPARAGUS_FAKETIME_LIB))
      << ASPARAGUS_FAKETIME_LIB << " is missing (Debian's libfaketime; scripts/setup.sh installs it)";
  testing::LoadSourceProfiles();
  const uint32_t domain = testing::TestDomainId();
  testing::TempDir dir;
  const std::string offset = dir.Write("offset", "+0\n");
  const std::string config = dir.Write("tracker_node.pbtxt", TrackerConfig(domain));

  dds::Participant participant(domain, "clock_jump_test");
  std::mutex mutex;
  std::vector<diagnostic_msgs::msg::DiagnosticStatus> reports;
  std::vector<TimeNs> stamps;
  dds::Reader<topics::Diagnostics> reader(participant, [&](const auto& array, const auto&) {
    if (array.status().empty() || array.status().at(0).name() != "tracker_node") return;
    std::lock_guard<std::mutex> lock(mutex);
    reports.push_back(array.status().at(0));
    stamps.push_back(FromMsgTime(array.header().stamp()));
  });
  testing::ChildProcess node({"/usr/bin/env", std::string("LD_PRELOAD=") + ASPARAGUS_FAKETIME_LIB,
                              "FAKETIME_TIMESTAMP_FILE=" + offset, "FAKETIME_NO_CACHE=1",
                              "FAKETIME_DONT_FAKE_MONOTONIC=1", std::string(ASPARAGUS_BINARY_DIR) + "/bin/tracker_node",
                              config},
                             dir.path() + "/tracker_node.log");
  auto count = [&] { std::lock_guard<std::mutex> lock(mutex); return reports.size(); };
  ASSERT_TRUE(testing::WaitUntil([&] { return count() >= 1; }, 30s)) << "no report from tracker_node";
  const size_t before = count();
  dir.Write("offset", "+3600\n");
  // The diagnostics come at 1 Hz: the first report after the step, then one more.
  ASSERT_TRUE(testing::WaitUntil([&] { return count() >= before + 2; }, 30s));

  std::lock_guard<std::mutex> lock(mutex);
  EXPECT_EQ(Value(reports[0], "wall_clock_jumps"), "0");
  EXPECT_EQ(reports[0].level(), static_cast<uint8_t>(dds::Health::kOk)) << reports[0].message();
  size_t stepped = before;
  while (stepped < reports.size() && Value(reports[stepped], "wall_clock_jumps") == "0") ++stepped;
  ASSERT_LT(stepped, reports.size()) << "no report saw the step";
  const auto& r = reports[stepped];
  EXPECT_EQ(Value(r, "wall_clock_jumps"), "1");
  EXPECT_NEAR(std::stod(Value(r, "wall_clock_last_jump_s")), 3600, 0.5);
  EXPECT_EQ(r.level(), static_cast<uint8_t>(dds::Health::kWarn));
  EXPECT_NE(r.message().find("the wall clock jumped by +3600.0"), std::string::npos) << r.message();
  EXPECT_NEAR(ToSeconds(stamps[stepped] - stamps[0]), 3600, 60);
  int status = 0;
  EXPECT_TRUE(node.Running(&status)) << "tracker_node exited: " << status;
}

}  // namespace
}  // namespace asparagus
