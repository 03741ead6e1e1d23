// Replay across hosts (issue 33, items 3 and 4): deploy/run_multihost.sh runs the system once on
// one host in lockstep pacing, records every topic (--record) and has each camera node record its
// raw frames (--record-frames). Then two replays, each from host "replay" (a network namespace of
// its own) over UDP, in lockstep (replay --pace lockstep), with a recorder of the outputs on host
// "central":
//   - tiles: no cameras; the recording's tiles, triggers, odometry and the odometry source's
//     progress go into fusion_node and tracker_node on "central";
//   - frames: camera nodes on the camera hosts take the recorded frames as their source, fed the
//     recording's triggers (a frame goes out once its trigger is announced), odometry and
//     progress; their tiles go to fusion_node and tracker_node on "central".
// The outputs must be the live run's byte for byte (the CDR payloads as recorded): hypotheses,
// tracks and harvest targets in the order they were published, and (frames) every camera's tiles
// (as a set: the recorder interleaves the cameras' writers as they arrive). The live run must have
// made enough of each to mean something. Small: lab seed 1, 640x480, 2 m, 3 cameras. Needs root
// (network namespaces).
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "recording/file_io.h"
#include "recording/mcap.h"
#include "tests/multihost/script_run.h"

namespace {

namespace fs = std::filesystem;
using namespace asparagus::recording;

using asparagus::testing::ScriptOutput;
using asparagus::testing::Tail;

ScriptOutput RunScript(const std::string& options, const fs::path& dir) {
  ScriptOutput run = asparagus::testing::RunMultihostScript(options, dir);
  std::printf("%s: %.1f s\n", dir.filename().c_str(), run.seconds);
  return run;
}

// The payloads of each topic of `topics` in a recording, in the order they were published (the
// writers' source stamps): a sample the recorder lost and got again from a repair was recorded
// after later ones.
using Payloads = std::map<std::string, std::vector<std::vector<uint8_t>>>;
Payloads Read(const fs::path& file, const std::vector<std::string>& topics) {
  FileSource source(file.string());
  const mcap::Summary summary = mcap::ReadSummary(source);
  std::map<std::string, std::multimap<uint64_t, std::vector<uint8_t>>> published;
  for (const std::string& t : topics) published[t];
  mcap::ReadMessages(source, summary, {}, [&](const mcap::Message& m) {
    const std::string& topic = summary.channels.at(m.channel_id).topic;
    if (published.count(topic)) published[topic].emplace(m.publish_time_ns, std::vector<uint8_t>(m.data, m.data + m.size));
    return true;
  });
  Payloads payloads;
  for (auto& [topic, by_time] : published) {
    for (auto& [time, bytes] : by_time) payloads[topic].push_back(std::move(bytes));
  }
  return payloads;
}

const std::vector<std::string> kOutputs = {"rt/asparagus/hypotheses", "rt/asparagus/tracks",
                                           "rt/asparagus/harvest_targets"};
constexpr const char* kTiles = "rt/asparagus/ground_tiles";

// How many messages of `got` differ from `expected`, in order, and the first that does.
void ExpectSamePayloads(const std::string& topic, const std::vector<std::vector<uint8_t>>& expected,
                        const std::vector<std::vector<uint8_t>>& got) {
  EXPECT_EQ(got.size(), expected.size()) << topic;
  size_t differ = 0, first = expected.size();
  for (size_t i = 0; i < std::min(expected.size(), got.size()); ++i) {
    if (expected[i] == got[i]) continue;
    ++differ;
    first = std::min(first, i);
  }
  EXPECT_EQ(differ, 0u) << topic << ": first differing message " << first;
}

// One live lockstep run (renders the bed into the suite's folder) recorded for every replay.
class ReplayMultiHostTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (geteuid() != 0) return;
    char pattern[] = "/tmp/replay_multihost_test.XXXXXX";
    ASSERT_NE(mkdtemp(pattern), nullptr);
    dir_ = new fs::path(pattern);
    common_ = new std::string("--dataset " + (*dir_ / "bed").string() +
                              " --preset lab --seed 1 --resolution 640x480 --length-m 2 --cameras 3 --speed 1.5"
                              " --pace lockstep --timeout-s 120 --domain " + std::to_string(100 + getpid() % 100));
    const ScriptOutput live = RunScript(*common_ + " --single-host --record " + (*dir_ / "live.mcap").string() +
                                     " --record-frames " + (*dir_ / "frames").string(),
                                     *dir_ / "live");
    live_ok_ = live.exit_code == 0;
    if (!live_ok_) std::printf("live run failed:\n%s\n", Tail(live.output, 60).c_str());
    expected_ = new Payloads(Read(*dir_ / "live.mcap", Topics()));
  }
  static void TearDownTestSuite() {
    if (dir_ && !failed_) fs::remove_all(*dir_);
    delete dir_;
    delete common_;
    delete expected_;
  }
  void SetUp() override {
    if (geteuid() != 0) GTEST_SKIP() << "needs root for network namespaces";
    ASSERT_TRUE(live_ok_);
    // The live run fused every instant of the bed (2 m at 1.5 m/s, 55 Hz: 73 triggers) and decided
    // spears: the comparison means something.
    ASSERT_EQ(expected_->at("rt/asparagus/hypotheses").size(), 73u);
    ASSERT_EQ(expected_->at(kTiles).size(), 3 * 73u);
    ASSERT_GE(expected_->at("rt/asparagus/harvest_targets").size(), 3u);
  }
  void TearDown() override { failed_ = failed_ || HasFailure(); }

  static std::vector<std::string> Topics() {
    std::vector<std::string> t = kOutputs;
    t.push_back(kTiles);
    return t;
  }
  // Replays with `options` (the live run's recording added) and reads the outputs recorded.
  static Payloads Replay(const std::string& options, const std::string& name) {
    const ScriptOutput replayed =
        RunScript(*common_ + " --replay " + (*dir_ / "live.mcap").string() + " " + options, *dir_ / name);
    EXPECT_EQ(replayed.exit_code, 0) << Tail(replayed.output, 60);
    if (replayed.exit_code != 0) return {};
    return Read(*dir_ / name / "outputs.mcap", Topics());
  }

  static fs::path* dir_;
  static std::string* common_;
  static Payloads* expected_;
  static bool live_ok_, failed_;
};
fs::path* ReplayMultiHostTest::dir_ = nullptr;
std::string* ReplayMultiHostTest::common_ = nullptr;
Payloads* ReplayMultiHostTest::expected_ = nullptr;
bool ReplayMultiHostTest::live_ok_ = false;
bool ReplayMultiHostTest::failed_ = false;

TEST_F(ReplayMultiHostTest, TilesReplayedFromAnotherHostGiveTheLiveRunsHypothesesTracksAndTargets) {
  const Payloads got = Replay("", "replay");
  ASSERT_FALSE(got.empty());
  for (const std::string& topic : kOutputs) ExpectSamePayloads(topic, expected_->at(topic), got.at(topic));
}

TEST_F(ReplayMultiHostTest, RecordedFramesReplayedIntoCameraNodesOnOtherHostsGiveTheLiveRunsTilesAndOutputs) {
  const Payloads got = Replay("--replay-frames " + (*dir_ / "frames").string(), "replay_frames");
  ASSERT_FALSE(got.empty());
  std::vector<std::vector<uint8_t>> expected_tiles = expected_->at(kTiles), got_tiles = got.at(kTiles);
  std::sort(expected_tiles.begin(), expected_tiles.end());
  std::sort(got_tiles.begin(), got_tiles.end());
  ExpectSamePayloads(kTiles, expected_tiles, got_tiles);
  for (const std::string& topic : kOutputs) ExpectSamePayloads(topic, expected_->at(topic), got.at(topic));
}

}  // namespace
