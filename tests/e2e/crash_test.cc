// Crash survival of the tracker (issue 34 item 2): the lockstep main job, once as it is and once
// with tracker_node killed (SIGKILL) at a random instant; the supervisor restarts it, it goes on
// from its checkpoint with the instants it had not finished (the writers' history), and the run
// ends with the same harvest targets, none lost, none twice.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <regex>
#include <set>
#include <sstream>
#include <thread>

#include "tests/support/test_support.h"
#include "tracker_node/node/checkpoint_file.h"

namespace {

std::string Slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

const char* kOptions[] = {"--pace", "lockstep", "--resolution", "640x480", "--length-m", "3"};

std::vector<std::string> MainJob(const std::string& out) {
  std::vector<std::string> argv = {"/bin/bash", ASPARAGUS_SOURCE_DIR "/deploy/run_system.sh", "--build",
                                   ASPARAGUS_BINARY_DIR};
  for (const char* o : kOptions) argv.push_back(o);
  argv.push_back("--out");
  argv.push_back(out);
  return argv;
}

// The pid of the tracker_node that runs `config`, or -1.
pid_t TrackerPid(const std::string& config) {
  for (const auto& e : std::filesystem::directory_iterator("/proc")) {
    const std::string name = e.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    const std::string cmdline = Slurp(e.path().string() + "/cmdline");
    const std::string expected = std::string(ASPARAGUS_BINARY_DIR "/bin/tracker_node") + '\0' + config + '\0';
    if (cmdline == expected) return static_cast<pid_t>(std::stol(name));
  }
  return -1;
}

// The instants the tracker has handled, from its checkpoint; -1 when there is none yet.
int64_t InstantsHandled(const std::string& path) {
  std::string problem;
  const auto checkpoint = asparagus::tracker::ReadCheckpoint(path, &problem);
  return checkpoint ? static_cast<int64_t>(checkpoint->progress_inputs()) : -1;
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
  std::string log, evaluation, targets, tracker_log, trigger_log;
};

JobRun Finish(asparagus::testing::ChildProcess& job, const std::string& out, const std::string& log) {
  JobRun r;
  EXPECT_TRUE(asparagus::testing::WaitUntil([&] { return !job.Running(&r.status); }, std::chrono::seconds(900),
                                            std::chrono::milliseconds(100)))
      << "the main job did not end within 900 s";
  r.log = Slurp(log);
  r.evaluation = Slurp(out + "/evaluation.json");
  r.targets = Slurp(out + "/targets.csv");
  r.tracker_log = Slurp(out + "/logs/tracker_node.log");
  r.trigger_log = Slurp(out + "/logs/sim_serve.log");
  return r;
}

TEST(CrashTest, TrackerKilledAtARandomInstantLosesAndRepeatsNoTarget) {
  asparagus::testing::TempDir dir;
  // The run without a kill.
  const std::string plain_out = dir.path() + "/plain";
  asparagus::testing::ChildProcess plain_job(MainJob(plain_out), dir.path() + "/plain.log");
  const JobRun plain = Finish(plain_job, plain_out, dir.path() + "/plain.log");
  ASSERT_TRUE(WIFEXITED(plain.status) && WEXITSTATUS(plain.status) == 0) << plain.log;
  ASSERT_FALSE(plain.evaluation.empty()) << plain.log;
  const int64_t instants = std::stoll(std::regex_replace(
      plain.evaluation, std::regex(R"([\s\S]*"instants": ([0-9]+)[\s\S]*)"), "$1"));
  ASSERT_GT(instants, 40) << plain.evaluation;

  // The instant: ASPARAGUS_CRASH_SEED=N repeats a run.
  const char* seed_env = std::getenv("ASPARAGUS_CRASH_SEED");
  const uint64_t seed = seed_env ? std::stoull(seed_env) : std::random_device{}();
  std::mt19937_64 random(seed);
  const int64_t kill_after = std::uniform_int_distribution<int64_t>(5, instants - 10)(random);
  const int delay_ms = std::uniform_int_distribution<int>(0, 40)(random);
  std::printf("ASPARAGUS_CRASH_SEED=%llu: tracker_node killed %d ms after it handled instant %lld of %lld\n",
              static_cast<unsigned long long>(seed), delay_ms, static_cast<long long>(kill_after),
              static_cast<long long>(instants));
  std::fflush(stdout);

  const std::string out = dir.path() + "/killed";
  const std::string log = dir.path() + "/killed.log";
  asparagus::testing::ChildProcess job(MainJob(out), log);
  const std::string checkpoint = out + "/state/tracker.checkpoint";
  struct stat seen = {};
  int64_t handled = -1;
  ASSERT_TRUE(asparagus::testing::WaitUntil(
      [&] {
        struct stat now = {};
        if (::stat(checkpoint.c_str(), &now) != 0) return false;
        if (now.st_mtim.tv_sec == seen.st_mtim.tv_sec && now.st_mtim.tv_nsec == seen.st_mtim.tv_nsec) return false;
        seen = now;  // read once per write
        handled = InstantsHandled(checkpoint);
        return handled >= kill_after;
      },
      std::chrono::seconds(600), std::chrono::milliseconds(2)))
      << "the tracker never handled instant " << kill_after << "\n" << Slurp(log);
  // Part of the chosen moment (anywhere in the tracker's cycle), not a synchronisation.
  std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms));
  const pid_t pid = TrackerPid(out + "/config/tracker_node.pbtxt");
  ASSERT_GT(pid, 0);
  ASSERT_EQ(::kill(pid, SIGKILL), 0);
  const JobRun killed = Finish(job, out, log);
  ASSERT_TRUE(WIFEXITED(killed.status) && WEXITSTATUS(killed.status) == 0) << killed.log;
  const std::string context = killed.log + "\n--- tracker_node.log\n" + killed.tracker_log + "\n--- sim_serve.log\n" +
                              killed.trigger_log;
  // What the restart did: its log line and the tracker's figures in the summary.
  std::smatch m;
  if (std::regex_search(killed.tracker_log, m, std::regex("[^\n]*(restored the checkpoint|starting empty)[^\n]*"))) {
    std::printf("%s\n", m.str().c_str());
  }
  if (std::regex_search(killed.log, m, std::regex("\n  tracker_node \\[[^\n]*"))) std::printf("%s\n", m.str().c_str());

  EXPECT_NE(killed.log.find("tracker_node: restarted 1 time(s)"), std::string::npos) << context;
  EXPECT_NE(killed.tracker_log.find("restored the checkpoint"), std::string::npos) << context;
  EXPECT_NE(killed.evaluation.find("\"lockstep_stalls\": 0"), std::string::npos) << killed.evaluation;
  const std::vector<std::string> ids = TargetIds(killed.targets);
  EXPECT_EQ(std::set<std::string>(ids.begin(), ids.end()).size(), ids.size()) << "a target twice\n" << killed.targets;
  EXPECT_GE(ids.size(), 3u) << killed.targets;
  // The same targets (ids, decisions, positions, every figure) as the run without a kill.
  EXPECT_EQ(killed.targets, plain.targets) << context;
  EXPECT_EQ(killed.evaluation, plain.evaluation) << context;
}

}  // namespace
