// Replay across hosts (issue 33, item 4): deploy/run_multihost.sh runs the system once on one host
// in lockstep pacing and records every topic (--record); then it runs no cameras: host "replay" (a
// network namespace of its own) replays that recording's tiles, triggers, odometry and the
// odometry source's progress over UDP into fusion_node and tracker_node on host "central", in
// lockstep (replay --pace lockstep), and a recorder there records their outputs. The hypotheses,
// tracks and harvest targets must be the live run's byte for byte (the CDR payloads as recorded,
// in the order they were published), and the live run must have made enough of each to mean
// something. Small: lab seed 1, 640x480, 2 m, 3 cameras. Needs root (network namespaces).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "recording/file_io.h"
#include "recording/mcap.h"

namespace {

namespace fs = std::filesystem;
using namespace asparagus::recording;

struct ScriptRun {
  int exit_code = -1;
  std::string output;
  double seconds = 0;
};

std::string Tail(const std::string& text, size_t lines) {
  size_t pos = text.size();
  for (size_t n = 0; n <= lines && pos != std::string::npos && pos > 0; ++n) pos = text.rfind('\n', pos - 1);
  return pos == std::string::npos ? text : text.substr(pos + 1);
}

ScriptRun RunScript(const std::string& options, const fs::path& dir) {
  const std::string command = std::string("bash ") + ASPARAGUS_SOURCE_DIR + "/deploy/run_multihost.sh --build " +
                              ASPARAGUS_BUILD_DIR + " --out " + dir.string() + " " + options + " 2>&1";
  ScriptRun run;
  const auto start = std::chrono::steady_clock::now();
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return run;
  char buffer[4096];
  while (fgets(buffer, sizeof buffer, pipe) != nullptr) run.output += buffer;
  const int status = pclose(pipe);
  run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::ofstream(dir.string() + ".log") << command << "\n" << run.output;
  std::printf("%s: %.1f s\n", dir.filename().c_str(), run.seconds);
  return run;
}

// The payloads of each topic of `topics` in a recording, in log-time order.
using Payloads = std::map<std::string, std::vector<std::vector<uint8_t>>>;
Payloads Read(const fs::path& file, const std::vector<std::string>& topics) {
  FileSource source(file.string());
  const mcap::Summary summary = mcap::ReadSummary(source);
  Payloads payloads;
  for (const std::string& t : topics) payloads[t];
  mcap::ReadMessages(source, summary, {}, [&](const mcap::Message& m) {
    const std::string& topic = summary.channels.at(m.channel_id).topic;
    if (payloads.count(topic)) payloads[topic].emplace_back(m.data, m.data + m.size);
    return true;
  });
  return payloads;
}

const std::vector<std::string> kOutputs = {"rt/asparagus/hypotheses", "rt/asparagus/tracks",
                                           "rt/asparagus/harvest_targets"};

TEST(ReplayMultiHostTest, TilesReplayedFromAnotherHostGiveTheLiveRunsHypothesesTracksAndTargets) {
  if (geteuid() != 0) GTEST_SKIP() << "needs root for network namespaces";
  char pattern[] = "/tmp/replay_multihost_test.XXXXXX";
  ASSERT_NE(mkdtemp(pattern), nullptr);
  const fs::path dir = pattern;
  const std::string domain = std::to_string(100 + getpid() % 100);
  const std::string common = "--dataset " + (dir / "bed").string() +
                             " --preset lab --seed 1 --resolution 640x480 --length-m 2 --cameras 3 --speed 1.5"
                             " --pace lockstep --timeout-s 120 --domain " + domain;
  const fs::path recording = dir / "live.mcap";
  // The first run renders the bed into the test's folder.
  const ScriptRun live = RunScript(common + " --single-host --record " + recording.string(), dir / "live");
  ASSERT_EQ(live.exit_code, 0) << Tail(live.output, 60);
  const ScriptRun replayed = RunScript(common + " --replay " + recording.string(), dir / "replay");
  ASSERT_EQ(replayed.exit_code, 0) << Tail(replayed.output, 60);

  const Payloads expected = Read(recording, kOutputs);
  const Payloads got = Read(dir / "replay" / "outputs.mcap", kOutputs);
  // The live run fused every instant of the bed (2 m at 1.5 m/s, 55 Hz: 73 triggers) and decided
  // spears: the comparison means something.
  EXPECT_EQ(expected.at("rt/asparagus/hypotheses").size(), 73u);
  EXPECT_GE(expected.at("rt/asparagus/harvest_targets").size(), 3u);
  for (const std::string& topic : kOutputs) {
    const auto& e = expected.at(topic);
    const auto& g = got.at(topic);
    EXPECT_EQ(g.size(), e.size()) << topic;
    size_t differ = 0, first = e.size();
    for (size_t i = 0; i < std::min(e.size(), g.size()); ++i) {
      if (e[i] == g[i]) continue;
      ++differ;
      first = std::min(first, i);
    }
    EXPECT_EQ(differ, 0u) << topic << ": first differing message " << first;
  }
  if (!::testing::Test::HasFailure()) fs::remove_all(dir);
}

}  // namespace
