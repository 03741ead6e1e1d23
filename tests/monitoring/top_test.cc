// asparagus_top as a process over real DDS: --once against nodes publishing rt/diagnostics (their
// figures, a node that left, rt/diagnostics without writer or with a sample that does not decode),
// and the interactive screen in a pseudo-terminal, ended by q and by Ctrl-C.
#include <gtest/gtest.h>
#include <poll.h>
#include <pty.h>
#include <sys/wait.h>
#include <unistd.h>


#include "common/topic_catalogue.h"
#include "tests/monitoring/monitoring_support.h"

namespace asparagus::testing {
namespace {

using std::chrono::milliseconds;
using std::chrono::seconds;

const std::string kTop = ASPARAGUS_BINARY_DIR "/bin/asparagus_top";

// asparagus_top --once: its exit status and output.
std::pair<int, std::string> Once(uint32_t domain, const std::string& log, double wait_s = 1.5) {
  ChildProcess top({kTop, "--profiles", kProfiles, "--domain", std::to_string(domain), "--once", "--wait-s",
                    std::to_string(wait_s)},
                   log);
  int status = -1;
  WaitUntil([&] { return !top.Running(&status); }, seconds(20));
  return {status, FileText(log)};
}

// The start of a node's line: its name and state in their columns.
std::string Row(const std::string& name, const std::string& state) {
  char row[64];
  std::snprintf(row, sizeof row, "%-26s %-5s", name.c_str(), state.c_str());
  return row;
}

class TopTest : public ::testing::Test {
 protected:
  void SetUp() override {
    LoadSourceProfiles();
    domain_ = TestDomainId();
  }
  TempDir dir_;
  uint32_t domain_ = 0;
};

TEST_F(TopTest, OnceShowsEveryNodesStateRatesDropsAndLatencies) {
  FakeNode camera(domain_, "camera_node/cam0");
  FakeNode fusion(domain_, "fusion_node");
  Repeat reports(milliseconds(200), [&](int) {
    camera.Report(dds::Health::kOk, "streaming",
                  dds::DiagnosticValues()
                      .Add("frame_rate_hz", 55.0)
                      .Add("frames_dropped", int64_t{2})
                      .Add("trigger_to_tile_ms_p50", 12.5)
                      .Add("trigger_to_tile_ms_p99", 20.0)
                      .Add("trigger_to_tile_ms_max", 31.0));
    fusion.Report(dds::Health::kWarn, "degraded instants", dds::DiagnosticValues().Add("tiles_late", int64_t{4}));
  });
  const auto [status, out] = Once(domain_, dir_.path() + "/top.log");
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << out;
  EXPECT_NE(out.find(Row("camera_node/cam0", "OK")), std::string::npos) << out;
  EXPECT_NE(out.find(Row("fusion_node", "WARN")), std::string::npos) << out;
  EXPECT_NE(out.find("degraded instants"), std::string::npos) << out;
  EXPECT_NE(out.find("rates    frame_rate_hz=55"), std::string::npos) << out;
  EXPECT_NE(out.find("drops    frames_dropped=2"), std::string::npos) << out;
  EXPECT_NE(out.find("drops    tiles_late=4"), std::string::npos) << out;
  EXPECT_NE(out.find("latency  trigger_to_tile 12.5/20/31  (ms p50/p99/max)"), std::string::npos) << out;
  EXPECT_EQ(out.find("! rt/diagnostics"), std::string::npos) << out;
}

TEST_F(TopTest, OnceSaysWhenRtDiagnosticsHasNoWriter) {
  const auto [status, out] = Once(domain_, dir_.path() + "/top.log", 0.5);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << out;
  EXPECT_NE(out.find("! rt/diagnostics: no writer"), std::string::npos) << out;
  EXPECT_NE(out.find("no node has reported on rt/diagnostics yet"), std::string::npos) << out;
}

TEST_F(TopTest, OnceNamesASampleThatDoesNotDecodeAndANodeThatLeft) {
  dds::Participant participant(domain_, "bad_writer");
  const dds::CatalogueTopic* d = dds::FindCatalogueTopic("rt/diagnostics");
  dds::RawWriter writer(participant, d->name, d->dds_type, dds::WriterProfileQos(participant, d->qos_profile));
  auto node = std::make_unique<FakeNode>(domain_, "tracker_node");
  const std::vector<uint8_t> bad = {0, 1, 0, 0, 9, 0, 0, 0};  // a stamp cut short
  // A window of 8 s: top must see the node and then its leaving within it, after its own start and
  // discovery, which took more than 2 s on a loaded machine (3 s failed there).
  ChildProcess top({kTop, "--profiles", kProfiles, "--domain", std::to_string(domain_), "--once", "--wait-s", "8"},
                   dir_.path() + "/top.log");
  ASSERT_TRUE(WaitUntil([&] { return writer.MatchedReaders() >= 1; }, seconds(10)));
  writer.Write(bad.data(), bad.size());
  for (int i = 0; i < 10; ++i) {
    node->Report(dds::Health::kOk, "tracking", {});
    std::this_thread::sleep_for(milliseconds(100));  // reports at 10 Hz for 1 s, then it leaves
  }
  node.reset();  // leaves: its writers are removed from discovery at once
  int status = -1;
  ASSERT_TRUE(WaitUntil([&] { return !top.Running(&status); }, seconds(20)));
  const std::string out = FileText(dir_.path() + "/top.log");
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << out;
  EXPECT_NE(out.find("! rt/diagnostics: malformed: 1 of "), std::string::npos) << out;
  EXPECT_NE(out.find(Row("tracker_node", "GONE")), std::string::npos) << out;
}

// The interactive screen in a pseudo-terminal: it draws in place, then `key` ends it with status 0.
void RunInteractive(uint32_t domain, char key) {
  FakeNode node(domain, "camera_node/cam0");
  Repeat reports(milliseconds(200), [&](int) { node.Report(dds::Health::kOk, "streaming", {}); });
  int master = -1;
  const pid_t pid = forkpty(&master, nullptr, nullptr, nullptr);
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    execl(kTop.c_str(), kTop.c_str(), "--profiles", kProfiles.c_str(), "--domain", std::to_string(domain).c_str(),
          "--refresh-s", "0.2", static_cast<char*>(nullptr));
    _exit(127);
  }
  std::string screen;
  const bool drawn = WaitUntil(
      [&] {
        char buffer[4096];
        pollfd p{master, POLLIN, 0};
        while (poll(&p, 1, 0) > 0) {
          const ssize_t n = read(master, buffer, sizeof buffer);
          if (n <= 0) break;
          screen.append(buffer, static_cast<size_t>(n));
        }
        return screen.find("camera_node/cam0") != std::string::npos;
      },
      seconds(10));
  EXPECT_TRUE(drawn) << screen;
  EXPECT_NE(screen.find("\x1b[H\x1b[2J"), std::string::npos) << "not drawn in place";
  ASSERT_EQ(write(master, &key, 1), 1);
  int status = -1;
  const bool ended = WaitUntil([&] { return waitpid(pid, &status, WNOHANG) == pid; }, seconds(5));
  if (!ended) kill(pid, SIGKILL), waitpid(pid, &status, 0);
  close(master);
  ASSERT_TRUE(ended) << "still running after the key";
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
}

TEST_F(TopTest, InteractiveEndsWithQ) { RunInteractive(domain_, 'q'); }
TEST_F(TopTest, InteractiveEndsWithCtrlC) { RunInteractive(domain_, '\x03'); }

TEST(TopCommandLine, HelpAndBadOptions) {
  EXPECT_EQ(WEXITSTATUS(std::system((kTop + " --help > /dev/null").c_str())), 0);
  EXPECT_EQ(WEXITSTATUS(std::system((kTop + " --once 2> /dev/null").c_str())), 2);  // no --profiles
  EXPECT_EQ(WEXITSTATUS(std::system((kTop + " --profiles x --wait-s -1 2> /dev/null").c_str())), 2);
}

}  // namespace
}  // namespace asparagus::testing
