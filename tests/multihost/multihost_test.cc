// The system as several onboard computers (issue 8): deploy/run_multihost.sh runs it once on one
// host (shared memory, the reference) and then as one network namespace per camera computer and
// one for the central computer, over UDP only, with multicast discovery and with a discovery
// server. The runs are in lockstep pacing (deploy/README.md), so the transport alone differs: the
// multi-host runs' harvest targets and evaluation.json must be the single-host run's, byte for
// byte, also with a camera computer's camera_node or the recorder killed mid-run. The bed is
// rendered once (small: 640x480, 3 m of lab bed, 3 cameras). Needs root (network namespaces).
#include <gtest/gtest.h>
#include <google/protobuf/struct.pb.h>
#include <google/protobuf/util/json_util.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <random>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "fusion_node/run_state.h"
#include "recording/file_io.h"
#include "recording/mcap.h"
#include "tests/multihost/script_run.h"
#include "tests/support/test_support.h"

namespace {

namespace fs = std::filesystem;

using asparagus::testing::FileText;

struct ScriptRun {
  int exit_code = -1;
  std::string output;
  std::string evaluation_json, targets_csv;
  std::string namespaces;  // the "asp<pid>-" prefix of the run's namespaces
  google::protobuf::Struct evaluation;
  bool has_evaluation = false;
};

using asparagus::testing::Tail;

// Runs the script with `options`, its output into `dir`/run.log; parses `dir`/evaluation.json.
ScriptRun RunScript(const std::string& options, const fs::path& dir) {
  asparagus::testing::ScriptOutput script = asparagus::testing::RunMultihostScript(options, dir);
  ScriptRun run;
  run.exit_code = script.exit_code;
  run.output = std::move(script.output);
  const size_t ns = run.output.find("namespaces: ");
  if (ns != std::string::npos) {
    run.namespaces = run.output.substr(ns + 12, run.output.find('*', ns) - ns - 12);
  }
  run.evaluation_json = FileText(dir / "evaluation.json");
  run.targets_csv = FileText(dir / "targets.csv");
  run.has_evaluation = !run.evaluation_json.empty() &&
                       google::protobuf::util::JsonStringToMessage(run.evaluation_json, &run.evaluation).ok();
  return run;
}

double Number(const google::protobuf::Struct& s, const std::string& key) {
  auto it = s.fields().find(key);
  return it == s.fields().end() ? -1e9 : it->second.number_value();
}

class MultiHostTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (geteuid() != 0) return;
    char pattern[] = "/tmp/multihost_test.XXXXXX";
    if (mkdtemp(pattern) == nullptr) return;
    dir_ = new fs::path(pattern);
    // The single-host reference; its first run renders the bed into the test's folder.
    single_ = new ScriptRun(RunScript(Options() + " --single-host", *dir_ / "single"));
  }
  static void TearDownTestSuite() {
    if (dir_ != nullptr && !::testing::UnitTest::GetInstance()->Failed()) fs::remove_all(*dir_);
    delete single_;
    delete dir_;
    single_ = nullptr;
    dir_ = nullptr;
  }
  void SetUp() override {
    if (geteuid() != 0) GTEST_SKIP() << "needs root for network namespaces";
    ASSERT_NE(dir_, nullptr) << "cannot create the test folder";
    ASSERT_EQ(single_->exit_code, 0) << "single-host run failed:\n" << Tail(single_->output, 60);
    ASSERT_TRUE(single_->has_evaluation) << "no evaluation.json from the single-host run";
    // The comparison means something only when the reference decided spears.
    ASSERT_GE(Number(single_->evaluation, "expected_standing"), 3);
    ASSERT_GE(Number(single_->evaluation, "targets"), 3);
  }
  static std::string Options() {
    return "--dataset " + (*dir_ / "bed").string() +
           " --preset lab --resolution 640x480 --length-m 3 --cameras 3 --speed 1.5 --pace lockstep --timeout-s 120";
  }

  // The multi-host run's harvest targets and evaluation are the single host's, byte for byte.
  void ExpectSameTargets(const ScriptRun& multi) {
    ASSERT_EQ(multi.exit_code, 0) << "multi-host run failed:\n" << Tail(multi.output, 60);
    ASSERT_TRUE(multi.has_evaluation) << "no evaluation.json from the multi-host run";
    EXPECT_EQ(Number(multi.evaluation, "lockstep_stalls"), 0) << Tail(multi.output, 60);
    EXPECT_EQ(multi.targets_csv, single_->targets_csv) << "single:\n" << Tail(single_->output, 40) << "\nmulti:\n"
                                                       << Tail(multi.output, 40);
    EXPECT_EQ(multi.evaluation_json, single_->evaluation_json);
    // The run's namespaces (and with them its links and addresses) are gone.
    ASSERT_FALSE(multi.namespaces.empty());
    FILE* list = popen("ip netns list", "r");
    ASSERT_NE(list, nullptr);
    char line[256];
    while (fgets(line, sizeof line, list) != nullptr) {
      EXPECT_NE(std::string(line).rfind(multi.namespaces, 0), 0u) << "left behind: " << line;
    }
    pclose(list);
  }

  static fs::path* dir_;
  static ScriptRun* single_;
};

fs::path* MultiHostTest::dir_ = nullptr;
ScriptRun* MultiHostTest::single_ = nullptr;

TEST_F(MultiHostTest, HostsOverUdpWithMulticastDiscoveryGiveTheSingleHostTargets) {
  ExpectSameTargets(RunScript(Options() + " --discovery multicast", *dir_ / "multicast"));
}

TEST_F(MultiHostTest, HostsWithADiscoveryServerGiveTheSingleHostTargets) {
  ExpectSameTargets(RunScript(Options() + " --discovery server", *dir_ / "server"));
}

// The number after the first `key` that follows `anchor` in a tool's log; -1 when there is none.
long CountAfter(const std::string& text, const std::string& anchor, const std::string& key) {
  const size_t from = text.find(anchor);
  if (from == std::string::npos) return -1;
  const size_t at = text.find(key, from);
  return at == std::string::npos ? -1 : std::strtol(text.c_str() + at + key.size(), nullptr, 10);
}

// A switch that drops 5 % of the Ethernet frames it forwards (issue 34 item 3). In lockstep the tiles
// are reliable (qos.xml's ground_tiles_lockstep); what this tests is multi_host_udp.xml's 8900-byte
// datagrams at MTU 9000, which lose one fragment per lost frame: with 64 KB datagrams at MTU 1500
// (before df87541) this run never finished (docs/notes/network.md). tile_loss_test covers the
// realtime profile.
TEST_F(MultiHostTest, HostsOverANetworkThatLosesFivePercentOfItsFramesGiveTheSingleHostTargets) {
  const ScriptRun lossy = RunScript(Options() + " --loss-percent 5", *dir_ / "loss5");
  ExpectSameTargets(lossy);
  // The switch did drop frames: its counter is in logs/loss.txt ("counter packets N bytes M").
  const std::string counter = FileText(*dir_ / "loss5" / "logs" / "loss.txt");
  EXPECT_GT(CountAfter(counter, "", "packets "), 500) << counter;
}

// Gigabit cables (--link-mbit 1000): an instant's three tiles (3.4 MB) queue behind each other for
// ~27 ms into the central host; in lockstep the targets are still the single host's.
TEST_F(MultiHostTest, HostsBehindGigabitCablesGiveTheSingleHostTargets) {
  const ScriptRun limited = RunScript(Options() + " --link-mbit 1000", *dir_ / "gigabit");
  ExpectSameTargets(limited);
  // The central host's cable did hold frames back: its queue's "overlimits N" in logs/links.txt.
  const std::string links = FileText(*dir_ / "gigabit" / "logs" / "links.txt");
  EXPECT_GT(CountAfter(links, "dev p-central", "overlimits "), 1000) << links;
}

// The number of instants fusion publishes before a test kills a process: random, or repeated with
// ASPARAGUS_CRASH_SEED=N.
uint64_t KillAfter(const std::string& victim) {
  const char* seed_env = std::getenv("ASPARAGUS_CRASH_SEED");
  const uint64_t seed = seed_env ? std::stoull(seed_env) : std::random_device{}();
  std::mt19937_64 random(seed);
  const uint64_t after = std::uniform_int_distribution<uint64_t>(5, 80)(random);
  std::printf("ASPARAGUS_CRASH_SEED=%llu: %s killed once fusion published %llu instants\n",
              static_cast<unsigned long long>(seed), victim.c_str(), static_cast<unsigned long long>(after));
  return after;
}

// Kills (SIGKILL) the process `find` names once the run in `out` has fused `after` instants (its
// fusion state file says so); Join() gives its pid, or -1 when it was not found.
class Killer {
 public:
  Killer(const fs::path& out, uint64_t after, std::function<pid_t()> find)
      : thread_([this, state = out / "state/fusion.state", after, find = std::move(find)] {
          const std::vector<std::string> cameras = {"cam0", "cam1", "cam2"};
          while (!run_over_) {
            std::string problem;
            const auto fused = asparagus::fusion::ParseRunState(FileText(state), cameras, &problem);
            if (fused && fused->outputs >= after) {
              killed_ = find();
              if (killed_ > 0) ::kill(killed_, SIGKILL);
              return;
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(2));  // polling a file, not a synchronisation
          }
        }) {}
  ~Killer() { Join(); }
  pid_t Join() {
    run_over_ = true;
    if (thread_.joinable()) thread_.join();
    return killed_;
  }

 private:
  std::atomic<bool> run_over_{false};
  pid_t killed_ = -1;
  std::thread thread_;
};

// Crash survival across hosts (issue 34 item 2): camera computer cam1's camera_node killed
// (SIGKILL) once fusion has published a random number of instants. Its host's supervisor restarts
// it, it takes the camera over from the dead client, and the run ends with the single host's
// targets. 13 of 13 runs passed (10 of them after b9767a3), where crash_test's single-host camera
// kill, over shared memory, stalls in about 1 run of 40.
TEST_F(MultiHostTest, ACameraNodeKilledOnItsHostLosesNoTarget) {
  const fs::path out = *dir_ / "killed";
  const std::string config = (out / "hosts/cam1/camera_node-cam1.pbtxt").string();
  Killer killer(out, KillAfter("camera_node of host cam1"), [&] { return asparagus::testing::PidOf("camera_node", {config}); });
  const ScriptRun run = RunScript(Options() + " --discovery multicast", out);
  ASSERT_GT(killer.Join(), 0) << "camera_node of cam1 was not found to kill\n" << Tail(run.output, 40);
  ExpectSameTargets(run);
  const std::string supervisor = FileText(out / "logs/supervisor-cam1.log");
  EXPECT_NE(supervisor.find("camera_node/cam1: restarted 1 time(s)"), std::string::npos) << supervisor;
  EXPECT_NE(run.output.find("Restarts on the other hosts:\n  host cam1: camera_node/cam1: restarting (restart 1)"),
            std::string::npos)
      << Tail(run.output, 20);
}

// The recorder (--record) killed on the central host mid-run: its supervisor restarts it, the
// file it was writing is kept (a restarted recorder goes on in REC_001.mcap, never over it), the
// new file has every harvest target of the run (the targets writer's history), and the targets
// are the single host's.
TEST_F(MultiHostTest, ARecorderKilledMidRunKeepsItsFileAndItsSuccessorHasEveryTarget) {
  const fs::path out = *dir_ / "recorder_killed";
  const std::string recording = (out / "rec.mcap").string();
  Killer killer(out, KillAfter("the recorder"), [&] { return asparagus::testing::PidOf("recorder", {"--out", recording}); });
  const ScriptRun run = RunScript(Options() + " --discovery multicast --record " + recording, out);
  ASSERT_GT(killer.Join(), 0) << "the recorder was not found to kill\n" << Tail(run.output, 40);
  ExpectSameTargets(run);
  const std::string supervisor = FileText(out / "logs/supervisor-central.log");
  EXPECT_NE(supervisor.find("recorder: restarted 1 time(s)"), std::string::npos) << supervisor;
  ASSERT_TRUE(fs::exists(recording));
  EXPECT_GT(fs::file_size(recording), 0u);  // what the killed recorder had written
  const std::string successor = (out / "rec_001.mcap").string();
  ASSERT_TRUE(fs::exists(successor)) << FileText(out / "logs/recorder.log");
  asparagus::recording::FileSource source(successor);
  const asparagus::recording::mcap::Summary summary = asparagus::recording::mcap::ReadSummary(source);
  size_t targets = 0;
  asparagus::recording::mcap::ReadMessages(source, summary, {}, [&](const asparagus::recording::mcap::Message& m) {
    targets += summary.channels.at(m.channel_id).topic == "rt/asparagus/harvest_targets";
    return true;
  });
  const size_t rows = std::count(single_->targets_csv.begin(), single_->targets_csv.end(), '\n') - 1;  // a header
  ASSERT_GE(rows, 3u);
  EXPECT_EQ(targets, rows);
}

}  // namespace
