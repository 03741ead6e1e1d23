// The system as several onboard computers (issue 8): deploy/run_multihost.sh runs it once on one
// host (shared memory, the reference) and then as one network namespace per camera computer and
// one for the central computer, over UDP only, with multicast discovery and with a discovery
// server. Each run's monitor scores the harvest targets against the simulator's truth
// (evaluation.json); the multi-host runs must score as the single-host run does. The bed is
// rendered once (small: 640x480, 2 m of lab bed, 3 cameras). Needs root (network namespaces).
#include <gtest/gtest.h>
#include <google/protobuf/struct.pb.h>
#include <google/protobuf/util/json_util.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace {

namespace fs = std::filesystem;

struct ScriptRun {
  int exit_code = -1;
  std::string output;
  std::string namespaces;  // the "asp<pid>-" prefix of the run's namespaces
  google::protobuf::Struct evaluation;
  bool has_evaluation = false;
};

std::string Tail(const std::string& text, size_t lines) {
  size_t pos = text.size();
  for (size_t n = 0; n <= lines && pos != std::string::npos && pos > 0; ++n) pos = text.rfind('\n', pos - 1);
  return pos == std::string::npos ? text : text.substr(pos + 1);
}

// Runs the script with `options`, its output into `dir`/run.log; parses `dir`/evaluation.json.
ScriptRun RunScript(const std::string& options, const fs::path& dir) {
  const std::string command = std::string("bash ") + ASPARAGUS_SOURCE_DIR + "/deploy/run_multihost.sh --build " +
                              ASPARAGUS_BUILD_DIR + " --out " + dir.string() + " " + options + " 2>&1";
  ScriptRun run;
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) {
    run.output = "popen failed: " + command;
    return run;
  }
  char buffer[4096];
  while (fgets(buffer, sizeof buffer, pipe) != nullptr) run.output += buffer;
  const int status = pclose(pipe);
  run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ofstream(dir.string() + ".log") << command << "\n" << run.output;
  const size_t ns = run.output.find("namespaces: ");
  if (ns != std::string::npos) {
    run.namespaces = run.output.substr(ns + 12, run.output.find('*', ns) - ns - 12);
  }
  std::ifstream in(dir / "evaluation.json");
  if (in) {
    std::stringstream json;
    json << in.rdbuf();
    run.has_evaluation = google::protobuf::util::JsonStringToMessage(json.str(), &run.evaluation).ok();
  }
  return run;
}

double Number(const google::protobuf::Struct& s, const std::string& key) {
  auto it = s.fields().find(key);
  return it == s.fields().end() ? -1e9 : it->second.number_value();
}

// confusion[truth][decision] of evaluation.json.
double Confusion(const google::protobuf::Struct& s, const std::string& truth, const std::string& decision) {
  auto c = s.fields().find("confusion");
  if (c == s.fields().end()) return -1e9;
  auto t = c->second.struct_value().fields().find(truth);
  if (t == c->second.struct_value().fields().end()) return -1e9;
  return Number(t->second.struct_value(), decision);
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
           " --preset lab --resolution 640x480 --length-m 3 --cameras 3 --speed 1.5 --rate-hz 27.5 --timeout-s 60";
  }

  // The multi-host run's harvest targets come out as the single host's.
  void ExpectSameTargets(const ScriptRun& multi) {
    ASSERT_EQ(multi.exit_code, 0) << "multi-host run failed:\n" << Tail(multi.output, 60);
    ASSERT_TRUE(multi.has_evaluation) << "no evaluation.json from the multi-host run";
    const auto& s = single_->evaluation;
    const auto& m = multi.evaluation;
    EXPECT_EQ(Number(m, "expected_standing"), Number(s, "expected_standing"));
    // Duplicate targets (a track lost and found again) vary from run to run; the spears that got a
    // target must not.
    EXPECT_NEAR(Number(m, "targets") - Number(m, "duplicate_targets"),
                Number(s, "targets") - Number(s, "duplicate_targets"), kTargetsTolerance);
    // Decisions per truth class: the spears of each class get the same decisions.
    double differing = 0;
    for (const char* truth : {"harvest", "discard", "leave", "never"}) {
      for (const char* decision : {"harvest", "discard", "leave", "none"}) {
        const double a = Confusion(s, truth, decision), b = Confusion(m, truth, decision);
        ASSERT_GT(a, -1) << "evaluation.json has no confusion." << truth << "." << decision;
        differing += std::abs(a - b);
      }
    }
    // A spear decided differently moves one count out of a cell and into another.
    EXPECT_LE(differing / 2, kDecisionTolerance) << "single:\n" << Tail(single_->output, 40) << "\nmulti:\n"
                                                 << Tail(multi.output, 40);
    // Which frames a track saw depends on when each camera began streaming, so base errors
    // move from run to run on one host too: single-host runs of this bed measured 1.13-1.93 mm,
    // one spear alone (object 11) at 1.6 or 4.5 mm, which moves the RMSE by 0.7 mm.
    EXPECT_NEAR(Number(m, "base_rmse_mm"), Number(s, "base_rmse_mm"), 1.0);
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

  static constexpr double kTargetsTolerance = 1;
  static constexpr double kDecisionTolerance = 1;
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

}  // namespace
