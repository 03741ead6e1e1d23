// The supervisor with real processes: restarts with back-off, ends with the done process, stops
// every process, and kills the one that ignores SIGINT.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "common/config.h"
#include "deploy/supervisor/supervisor.h"

namespace asparagus::deploy {
namespace {

class SupervisorTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("supervisor_test_" + std::to_string(getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  config::SupervisorConfig Parse(const std::string& text) {
    return ParseConfig<config::SupervisorConfig>(text, "test.pbtxt");
  }
  std::filesystem::path dir_;
};

int CountLines(const std::filesystem::path& file) {
  std::ifstream in(file);
  int n = 0;
  for (std::string line; std::getline(in, line);) ++n;
  return n;
}

TEST_F(SupervisorTest, RestartsADyingProcessUntilTheDoneProcessExits) {
  const std::string starts = (dir_ / "starts").string();
  // The crasher notes each start and dies; the done process waits until it has started 3 times.
  const std::string text = R"(
    process { name: "crasher" argv: ["sh", "-c", "echo x >> )" + starts + R"(; exit 3"] restart: true }
    process { name: "done" restart: false
              argv: ["sh", "-c", "while [ $(cat )" + starts + R"( 2>/dev/null | wc -l) -lt 3 ]; do sleep 0.01; done; exit 7"] }
    done_when_exits: "done"
    restart_backoff_s: 0.01
    max_backoff_s: 0.05
    stop_timeout_s: 5
  )";
  Supervisor supervisor(Parse(text));
  const int code = supervisor.Run([] { return false; });
  EXPECT_EQ(code, 7);
  EXPECT_GE(CountLines(starts), 3);
  const auto restarts = supervisor.Restarts();
  EXPECT_EQ(restarts[0].first, "crasher");
  EXPECT_GE(restarts[0].second, 2);
  EXPECT_EQ(restarts[1].second, 0);
  EXPECT_NE(supervisor.Summary().find("crasher: restarted"), std::string::npos) << supervisor.Summary();
  EXPECT_NE(supervisor.Summary().find("exit code 3"), std::string::npos) << supervisor.Summary();
}

// The process that should write another's wait_for_file may die first: it is restarted during
// the wait (the start used to wait 120 s per waiting process without noticing).
TEST_F(SupervisorTest, ProcessesAreSupervisedWhileAnotherWaitsForItsFile) {
  const std::string starts = (dir_ / "starts").string(), ready = (dir_ / "ready").string();
  // The writer dies twice, and on its third start writes the file and stays.
  const std::string text = R"(
    process { name: "writer" restart: true
              argv: ["sh", "-c", "echo x >> )" + starts + R"(; [ $(wc -l < )" + starts + R"() -ge 3 ] || exit 3; touch )" + ready + R"(; exec sleep 30"] }
    process { name: "waiter" wait_for_file: ")" + ready + R"(" argv: ["sh", "-c", "exit 7"] restart: false }
    done_when_exits: "waiter"
    restart_backoff_s: 0.01
    max_backoff_s: 0.05
    stop_timeout_s: 5
  )";
  Supervisor supervisor(Parse(text));
  EXPECT_EQ(supervisor.Run([] { return false; }), 7);
  EXPECT_EQ(CountLines(starts), 3);
  EXPECT_EQ(supervisor.Restarts()[0].second, 2);
  for (const auto& e : supervisor.events()) {
    EXPECT_EQ(e.what.find("started without"), std::string::npos) << e.process << ": " << e.what;
  }
}

TEST_F(SupervisorTest, StopRequestStopsEveryProcess) {
  const std::string ready = (dir_ / "ready").string();
  const std::string text = R"(
    process { name: "worker" argv: ["sh", "-c", "touch )" + ready + R"(; exec sleep 1000"] restart: true }
    restart_backoff_s: 0.01
    max_backoff_s: 0.05
    stop_timeout_s: 5
  )";
  Supervisor supervisor(Parse(text));
  const int code = supervisor.Run([&] { return std::filesystem::exists(ready); });
  EXPECT_EQ(code, 130);
  ASSERT_FALSE(supervisor.events().empty());
  EXPECT_EQ(supervisor.events().back().what, "stopped (killed by signal 2 (Interrupt))");
  EXPECT_EQ(supervisor.Restarts()[0].second, 0);
}

TEST_F(SupervisorTest, ProcessIgnoringSigintIsKilledAfterTheTimeout) {
  const std::string ready = (dir_ / "ready").string();
  const std::string text = R"(
    process { name: "stubborn" restart: true
              argv: ["sh", "-c", "trap '' INT; touch )" + ready + R"(; while :; do sleep 0.01; done"] }
    restart_backoff_s: 0.01
    max_backoff_s: 0.05
    stop_timeout_s: 0.2
  )";
  Supervisor supervisor(Parse(text));
  supervisor.Run([&] { return std::filesystem::exists(ready); });
  EXPECT_EQ(supervisor.events().back().what, "did not stop in time: killed");
}

TEST_F(SupervisorTest, MissingProgramIsReportedAsExit127) {
  const std::string text = R"(
    process { name: "ghost" argv: ["/nonexistent/program"] restart: false }
    done_when_exits: "ghost"
    restart_backoff_s: 0.01
    max_backoff_s: 0.05
    stop_timeout_s: 1
  )";
  Supervisor supervisor(Parse(text));
  EXPECT_EQ(supervisor.Run([] { return false; }), 127);
}

std::string ReadFile(const std::filesystem::path& file) {
  std::ifstream in(file);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// The process reports its own CPU set, nice value, scheduler and memlock limit.
std::string Probe(const std::string& name, const std::string& log, const std::string& settings) {
  return "process { name: \"" + name + "\" restart: false log_file: \"" + log + "\" " + settings +
         R"sh( argv: ["sh", "-c", "grep Cpus_allowed_list /proc/self/status; echo nice $(nice); chrt -p $$; echo memlock $(ulimit -l)"] })sh";
}

// The tests run as root (scripts/test.sh installs packages), which may apply every setting.
TEST_F(SupervisorTest, RealTimeSettingsReachTheProcess) {
  const std::string tuned = (dir_ / "tuned").string(), plain = (dir_ / "plain").string();
  Supervisor supervisor(Parse(Probe("plain", plain, "") + "\n" +
                              Probe("tuned", tuned, "cpu: [0] nice: 5 fifo_priority: 1 memlock_mib: 3") + R"(
    done_when_exits: "tuned"
    restart_backoff_s: 0.01
    max_backoff_s: 0.05
    stop_timeout_s: 5
  )"));
  ASSERT_EQ(supervisor.Run([] { return false; }), 0) << ReadFile(tuned);
  const std::string got = ReadFile(tuned);
  EXPECT_NE(got.find("Cpus_allowed_list:\t0\n"), std::string::npos) << got;
  EXPECT_NE(got.find("nice 5\n"), std::string::npos) << got;
  EXPECT_NE(got.find("scheduling policy: SCHED_FIFO"), std::string::npos) << got;
  EXPECT_NE(got.find("scheduling priority: 1\n"), std::string::npos) << got;
  EXPECT_NE(got.find("memlock 3072\n"), std::string::npos) << got;
  // Without settings the same probe reports the defaults, so each check above can fail.
  const std::string defaults = ReadFile(plain);
  EXPECT_NE(defaults.find("nice 0\n"), std::string::npos) << defaults;
  EXPECT_NE(defaults.find("scheduling policy: SCHED_OTHER"), std::string::npos) << defaults;
  if (sysconf(_SC_NPROCESSORS_ONLN) > 1) {
    EXPECT_EQ(defaults.find("Cpus_allowed_list:\t0\n"), std::string::npos) << defaults;
  }
}

// A setting the supervisor is not allowed to apply stops that process with exit code 126 and the
// reason in its log, instead of running it without the setting.
TEST_F(SupervisorTest, ARefusedSettingIsExit126WithTheReason) {
  const std::string log = (dir_ / "log").string();
  std::filesystem::permissions(dir_, std::filesystem::perms::all);
  const auto config = Parse(Probe("rt", log, "fifo_priority: 50") + R"(
    done_when_exits: "rt"
    restart_backoff_s: 0.01
    max_backoff_s: 0.05
    stop_timeout_s: 5
  )");
  // As an unprivileged user, in a child, so that the test process keeps root.
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    if (setgid(65534) != 0 || setuid(65534) != 0) _exit(99);
    Supervisor supervisor(config);
    _exit(supervisor.Run([] { return false; }));
  }
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 126);
  EXPECT_EQ(ReadFile(log),
            "supervisor: rt: cannot run under SCHED_FIFO at priority 50: Operation not permitted\n");
}

TEST_F(SupervisorTest, ACpuTheMachineLacksIsAConfigurationError) {
  try {
    Supervisor supervisor(Parse(Probe("rt", "/dev/null", "cpu: [4000]") + "restart_backoff_s: 0.01 max_backoff_s: 0.05 stop_timeout_s: 1"));
    FAIL() << "accepted cpu 4000";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("process \"rt\": cpu 4000 does not exist"), std::string::npos) << e.what();
  }
}

TEST(DescribeExitTest, NamesCodesAndSignals) {
  EXPECT_EQ(DescribeExit(3 << 8), "exit code 3");
  EXPECT_EQ(DescribeExit(9), "killed by signal 9 (Killed)");
}

}  // namespace
}  // namespace asparagus::deploy
