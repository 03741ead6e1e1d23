// tracker_node's checkpoint file (checkpoint_file.h): a round trip, and every file the node must
// refuse with its reason rather than crash on (issue 34: a node killed mid-write, a foreign file).
#include "tracker_node/node/checkpoint_file.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "tests/support/test_support.h"
#include "tracker_node/tracker.h"

namespace asparagus::tracker {
namespace {

proto::NodeCheckpoint Sample() {
  proto::NodeCheckpoint c;
  c.set_format(kCheckpointFormat);
  c.mutable_tracker()->set_last_stamp_ns(123456789);
  c.mutable_tracker()->set_next_id(42);
  c.mutable_tracker()->mutable_flow()->set_previous_image(std::string(5000, '\x07'));
  c.set_steps(17);
  HarvestTarget t;
  t.track_id = 9;
  t.decision = Decision::kHarvest;
  t.cut_point_rig = {0.1, -0.0, 1e-300};
  t.stem_length_m = 0.2234567890123;
  t.expected_at_cutter_ns = 5;
  *c.add_last_step_targets() = ToProto(t);
  return c;
}

std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void Spit(const std::string& path, const std::string& bytes) { std::ofstream(path, std::ios::binary) << bytes; }

TEST(CheckpointFileTest, RoundTripsBitExactAndLeavesNoTemporaryFile) {
  testing::TempDir dir;
  const std::string path = dir.path() + "/tracker.checkpoint";
  std::string problem, buffer;
  EXPECT_FALSE(ReadCheckpoint(path, &problem));
  EXPECT_EQ(problem, "") << "no file is no problem";
  ASSERT_EQ(WriteCheckpoint(path, Sample(), &buffer), "");
  const auto back = ReadCheckpoint(path, &problem);
  ASSERT_TRUE(back) << problem;
  EXPECT_EQ(back->SerializeAsString(), Sample().SerializeAsString());
  const HarvestTarget t = FromProto(back->last_step_targets(0));
  EXPECT_EQ(t.track_id, 9u);
  EXPECT_EQ(t.decision, Decision::kHarvest);
  EXPECT_TRUE(std::signbit(t.cut_point_rig.y()));
  EXPECT_EQ(t.cut_point_rig.z(), 1e-300);
  EXPECT_EQ(t.stem_length_m, 0.2234567890123);
  EXPECT_EQ(t.expected_at_cutter_ns, 5);
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
}

TEST(CheckpointFileTest, AFileCutShortForeignOrOfAnotherFormatIsRefusedNamingTheReason) {
  testing::TempDir dir;
  const std::string path = dir.path() + "/tracker.checkpoint";
  std::string buffer, problem;
  ASSERT_EQ(WriteCheckpoint(path, Sample(), &buffer), "");
  const std::string whole = Slurp(path);

  Spit(path, whole.substr(0, whole.size() - 1));
  EXPECT_FALSE(ReadCheckpoint(path, &problem));
  EXPECT_EQ(problem, path + ": truncated or padded: " + std::to_string(whole.size() - 17) +
                         " payload bytes, the header says " + std::to_string(whole.size() - 16));
  Spit(path, whole.substr(0, 10));
  EXPECT_FALSE(ReadCheckpoint(path, &problem));
  EXPECT_EQ(problem, path + ": not a tracker checkpoint (no ASPTRCK1 header; 10 bytes)");
  Spit(path, "rig_file: \"rig.pbtxt\"\n");
  EXPECT_FALSE(ReadCheckpoint(path, &problem));
  EXPECT_EQ(problem, path + ": not a tracker checkpoint (no ASPTRCK1 header; 22 bytes)");
  std::string garbage = whole;
  for (size_t i = 16; i < 40; ++i) garbage[i] = '\xff';
  Spit(path, garbage);
  EXPECT_FALSE(ReadCheckpoint(path, &problem));
  EXPECT_EQ(problem, path + ": the payload does not parse as a tracker checkpoint");
  proto::NodeCheckpoint other = Sample();
  other.set_format(2);
  ASSERT_EQ(WriteCheckpoint(path, other, &buffer), "");
  EXPECT_FALSE(ReadCheckpoint(path, &problem));
  EXPECT_EQ(problem, path + ": format 2, this tracker_node reads format 1");
}

TEST(CheckpointFileTest, AnUnwritableFolderIsAProblemAndTheOldFileStays) {
  testing::TempDir dir;
  const std::string path = dir.path() + "/tracker.checkpoint";
  std::string buffer;
  ASSERT_EQ(WriteCheckpoint(path, Sample(), &buffer), "");
  const std::string before = Slurp(path);
  std::filesystem::create_symlink("/dev/full", path + ".tmp");
  proto::NodeCheckpoint next = Sample();
  next.set_steps(18);
  EXPECT_EQ(WriteCheckpoint(path, next, &buffer), path + ".tmp: No space left on device");
  EXPECT_EQ(Slurp(path), before);
  EXPECT_EQ(WriteCheckpoint(dir.path() + "/missing/tracker.checkpoint", next, &buffer),
            dir.path() + "/missing/tracker.checkpoint.tmp: No such file or directory");
}

// A checkpoint of a tracker with these options at `stamp`.
proto::NodeCheckpoint Of(const TrackerOptions& options, TimeNs stamp) {
  Tracker tracker(options);
  StepInput in;
  in.stamp = stamp;
  tracker.Step(in);
  proto::NodeCheckpoint c;
  c.set_format(kCheckpointFormat);
  *c.mutable_tracker() = tracker.Save();
  return c;
}

TEST(CheckpointFileTest, RestoreTrackerRestoresAUsableFileAndSetsAsideEveryOtherNamingWhy) {
  testing::TempDir dir;
  const std::string path = dir.path() + "/state/tracker.checkpoint";  // the folder is made
  const TimeNs wall_now = 1'700'000'000'123'456'789;
  const uint64_t ids_beyond = 1'700'000'000'123'000;  // a thousand per ms of wall_now
  TrackerOptions options;
  {
    Tracker fresh(options);
    const LoadedCheckpoint none = RestoreTracker(path, 60, wall_now, &fresh);
    EXPECT_FALSE(none.checkpoint);
    EXPECT_EQ(none.problem, "");
    EXPECT_EQ(fresh.Save().next_id(), 1u) << "no file: ids from 1";
  }
  std::string buffer;
  ASSERT_EQ(WriteCheckpoint(path, Of(options, 777), &buffer), "");
  {
    Tracker tracker(options);
    const LoadedCheckpoint loaded = RestoreTracker(path, 60, wall_now, &tracker);
    ASSERT_TRUE(loaded.checkpoint) << loaded.problem;
    EXPECT_EQ(tracker.last_stamp(), TimeNs{777});
  }
  {
    TrackerOptions other = options;
    other.tracking.set_gate_chi2(12);
    Tracker tracker(other);
    const LoadedCheckpoint refused = RestoreTracker(path, 60, wall_now, &tracker);
    EXPECT_FALSE(refused.checkpoint);
    EXPECT_NE(refused.problem.find(path + ": the checkpoint was written with other tracker options or another rig: saved 'tracking.gate_chi2="), std::string::npos)
        << refused.problem;
    EXPECT_NE(refused.problem.find("; set aside as " + path + ".bad"), std::string::npos) << refused.problem;
    EXPECT_FALSE(std::filesystem::exists(path));
    EXPECT_TRUE(std::filesystem::exists(path + ".bad"));
    EXPECT_EQ(tracker.Save().next_id(), ids_beyond);
  }
  ASSERT_EQ(WriteCheckpoint(path, Of(options, 777), &buffer), "");
  std::filesystem::last_write_time(path, std::filesystem::file_time_type::clock::now() - std::chrono::seconds(125));
  {
    Tracker tracker(options);
    const LoadedCheckpoint old = RestoreTracker(path, 60, wall_now, &tracker);
    EXPECT_FALSE(old.checkpoint);
    EXPECT_EQ(old.problem, path + ": written 125 s ago, more than checkpoint_max_age_s: of another run; set aside as " +
                               path + ".bad");
    EXPECT_FALSE(tracker.last_stamp());
    EXPECT_EQ(tracker.Save().next_id(), ids_beyond);
  }
}

TEST(CheckpointWriterTest, TheFileHoldsTheNewestSubmittedAndEveryOneIsWrittenOrReplaced) {
  testing::TempDir dir;
  const std::string path = dir.path() + "/tracker.checkpoint";
  CheckpointWriter writer(path);
  constexpr int kSubmitted = 200;
  for (int k = 1; k <= kSubmitted; ++k) {
    proto::NodeCheckpoint c = Sample();
    c.set_steps(k);
    writer.Submit(std::move(c));
  }
  writer.Flush();
  std::string problem;
  const auto back = ReadCheckpoint(path, &problem);
  ASSERT_TRUE(back) << problem;
  EXPECT_EQ(back->steps(), static_cast<uint64_t>(kSubmitted));
  const CheckpointWriter::Stats stats = writer.stats();
  EXPECT_EQ(stats.written + stats.replaced, static_cast<uint64_t>(kSubmitted));
  EXPECT_GE(stats.written, 1u);
  EXPECT_EQ(stats.write_ms.total(), stats.written);
  EXPECT_EQ(stats.failures, 0u);
}

// 50 checkpoints submitted at once with a 10 s interval: the first is written, the next 48 are
// replaced while the interval runs, and Flush writes the last without waiting for it.
TEST(CheckpointWriterTest, WritesBeginAnIntervalApartAndFlushWritesTheNewestAtOnce) {
  testing::TempDir dir;
  const std::string path = dir.path() + "/tracker.checkpoint";
  CheckpointWriter writer(path, std::chrono::seconds(10));
  proto::NodeCheckpoint first = Sample();
  first.set_steps(1);
  writer.Submit(std::move(first));
  writer.Flush();
  for (int k = 2; k <= 50; ++k) {
    proto::NodeCheckpoint c = Sample();
    c.set_steps(k);
    writer.Submit(std::move(c));
  }
  const auto t0 = std::chrono::steady_clock::now();
  writer.Flush();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(5));
  std::string problem;
  const auto back = ReadCheckpoint(path, &problem);
  ASSERT_TRUE(back) << problem;
  EXPECT_EQ(back->steps(), 50u);
  const CheckpointWriter::Stats stats = writer.stats();
  EXPECT_EQ(stats.written, 2u);
  EXPECT_EQ(stats.replaced, 48u);
}

TEST(CheckpointWriterTest, AFailedWriteIsCountedAndNamedAndTheNextOneThatSucceedsClearsIt) {
  testing::TempDir dir;
  const std::string path = dir.path() + "/tracker.checkpoint";
  CheckpointWriter writer(path);
  std::filesystem::create_symlink("/dev/full", path + ".tmp");
  writer.Submit(Sample());
  writer.Flush();
  CheckpointWriter::Stats stats = writer.stats();
  EXPECT_EQ(stats.failures, 1u);
  EXPECT_EQ(stats.problem, path + ".tmp: No space left on device");
  EXPECT_FALSE(std::filesystem::exists(path));
  writer.Submit(Sample());  // the failed write removed the temporary file (the link)
  writer.Flush();
  stats = writer.stats();
  EXPECT_EQ(stats.written, 1u);
  EXPECT_EQ(stats.problem, "");
}

TEST(CheckpointWriterTest, DestructionWritesTheLastSubmitted) {
  testing::TempDir dir;
  const std::string path = dir.path() + "/tracker.checkpoint";
  {
    CheckpointWriter writer(path);
    proto::NodeCheckpoint c = Sample();
    c.set_steps(99);
    writer.Submit(std::move(c));
  }
  std::string problem;
  const auto back = ReadCheckpoint(path, &problem);
  ASSERT_TRUE(back) << problem;
  EXPECT_EQ(back->steps(), 99u);
}

}  // namespace
}  // namespace asparagus::tracker
