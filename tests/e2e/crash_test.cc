// Crash survival of every node (issue 34 item 2): the lockstep main job, once as it is and once
// with tracker_node, fusion_node, a camera_node, then calib_node killed (SIGKILL) at a random
// instant; the supervisor restarts it, it goes on where it stopped with the instants it had
// not finished (the writers' history), and the run ends with the same harvest targets, none lost,
// none twice.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <random>
#include <regex>
#include <set>
#include <sstream>
#include <thread>

#include "tests/support/test_support.h"
#include "fusion_node/run_state.h"
#include "tracker_node/node/checkpoint_file.h"

namespace {

using asparagus::testing::FileText;

const char* kOptions[] = {"--pace", "lockstep", "--resolution", "640x480", "--length-m", "3"};

std::vector<std::string> MainJob(const std::string& out) {
  std::vector<std::string> argv = {"/bin/bash", ASPARAGUS_SOURCE_DIR "/deploy/run_system.sh", "--build",
                                   ASPARAGUS_BINARY_DIR};
  for (const char* o : kOptions) argv.push_back(o);
  argv.push_back("--out");
  argv.push_back(out);
  return argv;
}

// The instants the tracker has handled, from its checkpoint; -1 when there is none yet.
int64_t TrackerHandled(const std::string& path) {
  std::string problem;
  const auto checkpoint = asparagus::tracker::ReadCheckpoint(path, &problem);
  return checkpoint ? static_cast<int64_t>(checkpoint->progress_inputs()) : -1;
}

// The instants fusion has published, from its state file; -1 when there is none yet.
int64_t FusionPublished(const std::string& path, const std::vector<std::string>& cameras) {
  std::string problem;
  const auto state = asparagus::fusion::ParseRunState(FileText(path), cameras, &problem);
  return state ? static_cast<int64_t>(state->outputs) : -1;
}

// The rig's camera ids (its `  id: "..."` lines, as run_system.sh reads them).
std::vector<std::string> Cameras(const std::string& rig) {
  std::vector<std::string> ids;
  const std::string text = FileText(rig);
  const std::regex id(R"re(\n  id: "([^"]+)")re");
  for (auto it = std::sregex_iterator(text.begin(), text.end(), id); it != std::sregex_iterator(); ++it) {
    ids.push_back((*it)[1]);
  }
  return ids;
}

// Track ids of targets.csv (first column), in order.
std::vector<std::string> TargetIds(const std::string& csv) {
  std::vector<std::string> ids;
  std::istringstream in(csv);
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) ids.push_back(line.substr(0, line.find(',')));
  return ids;
}

struct JobRun {
  int status = -1;
  std::string log, evaluation, targets, trigger_log;
  std::string node_log;  // the killed node's
};

JobRun Finish(asparagus::testing::ChildProcess& job, const std::string& out, const std::string& log,
             const std::string& node = "tracker_node") {
  JobRun r;
  EXPECT_TRUE(asparagus::testing::WaitUntil([&] { return !job.Running(&r.status); }, std::chrono::seconds(900),
                                            std::chrono::milliseconds(100)))
      << "the main job did not end within 900 s";
  r.log = FileText(log);
  r.evaluation = FileText(out + "/evaluation.json");
  r.targets = FileText(out + "/targets.csv");
  r.node_log = FileText(out + "/logs/" + node + ".log");
  r.trigger_log = FileText(out + "/logs/sim_serve.log");
  return r;
}

// The node a test kills: its executable, its name in the supervisor and in OUT/config and OUT/logs,
// a state file (under OUT/state) and how many instants that file says are finished (the moment to
// kill), and the log line of its restart.
struct Victim {
  std::string binary, process, file_name, state_file;
  std::function<int64_t(const std::string& path)> finished;
  std::string restart_line;  // a regular expression
};

// The run without a kill, shared by the tests (they compare against it).
class CrashTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new asparagus::testing::TempDir;
    const std::string out = dir_->path() + "/plain";
    asparagus::testing::ChildProcess job(MainJob(out), dir_->path() + "/plain.log");
    plain_ = new JobRun(Finish(job, out, dir_->path() + "/plain.log"));
  }
  static void TearDownTestSuite() {
    delete plain_;
    delete dir_;
  }
  static int64_t PlainInstants() {
    return std::stoll(std::regex_replace(plain_->evaluation, std::regex(R"([\s\S]*"instants": ([0-9]+)[\s\S]*)"), "$1"));
  }
  void KillOnceAndCompare(const Victim& victim);

  static asparagus::testing::TempDir* dir_;
  static JobRun* plain_;
};
asparagus::testing::TempDir* CrashTest::dir_ = nullptr;
JobRun* CrashTest::plain_ = nullptr;

// The lockstep main job with `victim` killed (SIGKILL) at a random instant: the supervisor restarts
// it once, no trigger stalls, and the run ends with the same targets.csv and evaluation.json.
void CrashTest::KillOnceAndCompare(const Victim& victim) {
  const JobRun& plain = *plain_;
  ASSERT_TRUE(WIFEXITED(plain.status) && WEXITSTATUS(plain.status) == 0) << plain.log;
  ASSERT_FALSE(plain.evaluation.empty()) << plain.log;
  const int64_t instants = PlainInstants();
  ASSERT_GT(instants, 40) << plain.evaluation;

  // The instant: ASPARAGUS_CRASH_SEED=N repeats a run.
  const char* seed_env = std::getenv("ASPARAGUS_CRASH_SEED");
  const uint64_t seed = seed_env ? std::stoull(seed_env) : std::random_device{}();
  std::mt19937_64 random(seed);
  const int64_t kill_after = std::uniform_int_distribution<int64_t>(5, instants - 10)(random);
  const int delay_ms = std::uniform_int_distribution<int>(0, 40)(random);
  std::printf("ASPARAGUS_CRASH_SEED=%llu: %s killed %d ms after %s recorded instant %lld of %lld\n",
              static_cast<unsigned long long>(seed), victim.process.c_str(), delay_ms, victim.state_file.c_str(),
              static_cast<long long>(kill_after), static_cast<long long>(instants));
  std::fflush(stdout);

  const std::string out = dir_->path() + "/killed-" + victim.file_name;
  const std::string log = out + ".log";
  asparagus::testing::ChildProcess job(MainJob(out), log);
  const std::string state = out + "/state/" + victim.state_file;
  struct stat seen = {};
  int64_t finished = -1;
  ASSERT_TRUE(asparagus::testing::WaitUntil(
      [&] {
        struct stat now = {};
        if (::stat(state.c_str(), &now) != 0) return false;
        if (now.st_mtim.tv_sec == seen.st_mtim.tv_sec && now.st_mtim.tv_nsec == seen.st_mtim.tv_nsec) return false;
        seen = now;  // read once per write
        finished = victim.finished(state);
        return finished >= kill_after;
      },
      std::chrono::seconds(600), std::chrono::milliseconds(2)))
      << victim.process << " never finished instant " << kill_after << "\n" << FileText(log);
  // Part of the chosen moment (anywhere in the node's cycle), not a synchronisation.
  std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms));
  const pid_t pid = asparagus::testing::PidOf(std::string(ASPARAGUS_BINARY_DIR "/bin/") + victim.binary,
                                              {out + "/config/" + victim.file_name + ".pbtxt"});
  ASSERT_GT(pid, 0);
  ASSERT_EQ(::kill(pid, SIGKILL), 0);
  const JobRun killed = Finish(job, out, log, victim.file_name);
  ASSERT_TRUE(WIFEXITED(killed.status) && WEXITSTATUS(killed.status) == 0) << killed.log;
  const std::string context = killed.log + "\n--- " + victim.file_name + ".log\n" + killed.node_log +
                              "\n--- sim_serve.log\n" + killed.trigger_log;
  // What the restart did: its log line and the node's figures in the summary.
  std::smatch m;
  if (std::regex_search(killed.node_log, m, std::regex("[^\n]*(" + victim.restart_line + "|starting)[^\n]*"))) {
    std::printf("%s\n", m.str().c_str());
  }
  if (std::regex_search(killed.log, m, std::regex("\n  " + victim.process + " \\[[^\n]*"))) {
    std::printf("%s\n", m.str().c_str());
  }

  EXPECT_NE(killed.log.find(victim.process + ": restarted 1 time(s)"), std::string::npos) << context;
  EXPECT_TRUE(std::regex_search(killed.node_log, std::regex(victim.restart_line))) << context;
  EXPECT_NE(killed.evaluation.find("\"lockstep_stalls\": 0"), std::string::npos) << killed.evaluation;
  const std::vector<std::string> ids = TargetIds(killed.targets);
  EXPECT_EQ(std::set<std::string>(ids.begin(), ids.end()).size(), ids.size()) << "a target twice\n" << killed.targets;
  EXPECT_GE(ids.size(), 3u) << killed.targets;
  // The same targets (ids, decisions, positions, every figure) as the run without a kill.
  EXPECT_EQ(killed.targets, plain.targets) << context;
  EXPECT_EQ(killed.evaluation, plain.evaluation) << context;
}

// The tracker goes on from its checkpoint with the instants it had not finished (the writers' history).
TEST_F(CrashTest, TrackerKilledAtARandomInstantLosesAndRepeatsNoTarget) {
  KillOnceAndCompare(
      {"tracker_node", "tracker_node", "tracker_node", "tracker.checkpoint", &TrackerHandled, "restored the checkpoint"});
}

// Fusion skips the instants its state file says it published and fuses the one it had not finished
// from the camera writers' history.
TEST_F(CrashTest, FusionKilledAtARandomInstantLosesAndRepeatsNoInstant) {
  const std::vector<std::string> cameras = Cameras(dir_->path() + "/plain/config/rig.pbtxt");
  ASSERT_FALSE(cameras.empty());
  KillOnceAndCompare({"fusion_node", "fusion_node", "fusion_node", "fusion.state",
                      [cameras](const std::string& path) { return FusionPublished(path, cameras); },
                      "resumed from the state file"});
}

// A camera node has no state: its successor takes the camera over once the dead client's heartbeat
// times out and gets the newest released trigger (the one it may not have finished); the camera's
// calibration comes again from the calibration topic's history (received over UDP,
// deploy/dds/single_host_udp_in.xml), and its first frame waits for it (calibrator_node,
// common/lockstep.h CalibrationFollower). Killed at an instant fusion has published (its state file
// is the clock).
TEST_F(CrashTest, CameraKilledAtARandomInstantLosesNoTile) {
  const std::vector<std::string> cameras = Cameras(dir_->path() + "/plain/config/rig.pbtxt");
  ASSERT_GE(cameras.size(), 2u);
  const std::string id = cameras[1];
  KillOnceAndCompare({"camera_node", "camera_node/" + id, "camera_node-" + id, "fusion.state",
                      [cameras](const std::string& path) { return FusionPublished(path, cameras); },
                      "started \\(3 cameras[\\s\\S]*started \\(3 cameras"});
}

// calib_node goes on from its state file (the calibration it published) and takes the camera
// nodes' features again from their writers' history.
TEST_F(CrashTest, CalibKilledAtARandomInstantChangesNoTarget) {
  const std::vector<std::string> cameras = Cameras(dir_->path() + "/plain/config/rig.pbtxt");
  KillOnceAndCompare({"calib_node", "calib_node", "calib_node", "fusion.state",
                      [cameras](const std::string& path) { return FusionPublished(path, cameras); },
                      "started: [\\s\\S]*started: "});
}

}  // namespace
