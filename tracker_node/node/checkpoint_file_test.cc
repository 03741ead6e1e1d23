// tracker_node's checkpoint file (checkpoint_file.h): a round trip, and every file the node must
// refuse with its reason rather than crash on (issue 34: a node killed mid-write, a foreign file).
#include "tracker_node/node/checkpoint_file.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "tests/support/test_support.h"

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

  ASSERT_EQ(SetAside(path), "");
  EXPECT_FALSE(std::filesystem::exists(path));
  EXPECT_TRUE(std::filesystem::exists(path + ".bad"));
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

}  // namespace
}  // namespace asparagus::tracker
