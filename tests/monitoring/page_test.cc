// The live page in Debian's headless Chromium (tests/monitoring/page_check/check_page.mjs), fed by a
// scene and three nodes published on real DDS: it shows the image, the tracks table updates, and a
// node that stops reporting shows as STALE within 2 s; a node that leaves, a topic without writer and
// a malformed sample are shown as such. The screenshot stays in build/tests/monitoring/page_test/page.png.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>

#include "common/topic_catalogue.h"
#include "tests/monitoring/monitoring_support.h"

namespace asparagus::testing {
namespace {

using std::chrono::milliseconds;
using std::chrono::seconds;

// A node reporting its diagnostics at 5 Hz and its progress at 10 Hz until stopped.
struct ReportingNode {
  ReportingNode(uint32_t domain, const std::string& name, dds::Health level)
      : node(domain, name), repeat(milliseconds(100), [this, level](int k) {
          node.Progress(WallClockNow());
          if (k % 2 == 0) {
            node.Report(level, "running",
                        dds::DiagnosticValues().Add("frame_rate_hz", 55.0).Add("frames_dropped", int64_t{k / 10}));
          }
        }) {}
  FakeNode node;
  Repeat repeat;
};

TEST(PageTest, ShowsTheImageUpdatesTheTracksAndAStoppedNodeGoesStaleWithinTwoSeconds) {
  const std::string check = ASPARAGUS_SOURCE_DIR "/tests/monitoring/page_check";
  ASSERT_TRUE(std::filesystem::exists(check + "/node_modules/playwright-core"))
      << "run scripts/setup.sh: it installs the npm packages of " << check;
  ASSERT_TRUE(std::filesystem::exists("/usr/bin/chromium")) << "run scripts/setup.sh: it installs Debian's chromium";
  LoadSourceProfiles();
  const uint32_t domain = TestDomainId();
  TempDir dir;
  const std::string out = ASPARAGUS_BINARY_DIR "/tests/monitoring/page_test";
  std::filesystem::create_directories(out);
  std::filesystem::remove(out + "/page.png");
  Bridge bridge(domain, out + "/bridge.log");
  ASSERT_NE(bridge.port(), 0);
  ScenePublisher scene(domain);
  Repeat instants(milliseconds(100), [&](int k) { scene.PublishInstant(k); });
  ReportingNode camera(domain, "camera_node/cam0", dds::Health::kOk);
  auto tracker = std::make_unique<ReportingNode>(domain, "tracker_node", dds::Health::kOk);
  auto fusion = std::make_unique<ReportingNode>(domain, "fusion_node", dds::Health::kOk);
  const std::string stop_file = dir.path() + "/stop";
  const std::string log = out + "/check_page.log";
  ChildProcess browser({"/usr/bin/env", "node", check + "/check_page.mjs",
                        "http://127.0.0.1:" + std::to_string(bridge.port()) + "/", stop_file, out + "/page.png"},
                       log);
  ASSERT_TRUE(WaitUntil([&] { return FileText(log).find("ready to stop") != std::string::npos || !browser.Running(); },
                        seconds(60)))
      << FileText(log);
  ASSERT_NE(FileText(log).find("ready to stop"), std::string::npos) << FileText(log);
  // A second writer of rt/asparagus/tracks sends samples cut short after the header, 10 Hz.
  dds::Participant bad_participant(domain, "bad_writer");
  const dds::CatalogueTopic* tracks = dds::FindCatalogueTopic("rt/asparagus/tracks");
  dds::RawWriter bad_writer(bad_participant, tracks->name, tracks->dds_type,
                            dds::WriterProfileQos(bad_participant, tracks->qos_profile));
  ASSERT_TRUE(WaitUntil([&] { return bad_writer.MatchedReaders() >= 1; }, seconds(10)));
  const std::vector<uint8_t> bad = {0, 1, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
  Repeat bad_samples(milliseconds(100), [&](int) { bad_writer.Write(bad.data(), bad.size()); });
  // fusion_node stops reporting (its participant stays: a hung process, not one that left);
  // tracker_node leaves (GONE).
  fusion->repeat.Stop();
  const TimeNs stopped = WallClockNow();
  tracker.reset();
  std::ofstream(stop_file) << "stopped\n";
  int status = 0;
  ASSERT_TRUE(WaitUntil([&] { return !browser.Running(&status); }, seconds(30))) << FileText(log);
  const std::string text = FileText(log);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << text;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(text, m, std::regex(R"(stale seen at (\d+))"))) << text;
  const double stale_after_s = (std::stod(m[1]) * 1e6 - static_cast<double>(stopped)) * 1e-9;
  RecordProperty("stale_after_s", std::to_string(stale_after_s));
  std::printf("fusion_node stale on the page %.2f s after its last report\n", stale_after_s);
  EXPECT_LT(stale_after_s, 2.0);
  EXPECT_GT(stale_after_s, 0.5);  // not before it was due: 1 s after its last report at 5 Hz
  EXPECT_TRUE(std::filesystem::file_size(out + "/page.png") > 10000) << "no screenshot";
}

}  // namespace
}  // namespace asparagus::testing
