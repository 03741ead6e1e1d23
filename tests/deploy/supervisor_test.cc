// The supervisor with real processes: restarts with back-off, ends with the done process, stops
// every process, and kills the one that ignores SIGINT.
#include <gtest/gtest.h>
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

TEST(DescribeExitTest, NamesCodesAndSignals) {
  EXPECT_EQ(DescribeExit(3 << 8), "exit code 3");
  EXPECT_EQ(DescribeExit(9), "killed by signal 9 (Killed)");
}

}  // namespace
}  // namespace asparagus::deploy
