// recording/lockstep_replay.h: which messages of a recording form trigger instant k, and that
// instant k+1 goes out only once every process fed has finished k (as a lockstep run of
// fusion_node and tracker_node records it: trigger, odometry, the odometry source's progress,
// tiles, then the processes' own progress).
#include "recording/lockstep_replay.h"

#include <gtest/gtest.h>

namespace asparagus::recording {
namespace {

constexpr const char* kTiles = "rt/asparagus/ground_tiles";
constexpr const char* kTriggers = "rt/asparagus/triggers";
constexpr const char* kOdometry = "rt/asparagus/odometry";
constexpr const char* kProgress = "rt/asparagus/progress";
constexpr const char* kCalibration = "rt/asparagus/calibration";
constexpr TimeNs kT0 = 1'000'000'000;
constexpr TimeNs kPeriod = 18'181'818;  // 55 Hz

MessageFacts Stamped(TimeNs stamp) {
  MessageFacts f;
  f.stamp = stamp;
  return f;
}

MessageFacts ProgressOf(const std::string& node, TimeNs stamp) {
  MessageFacts f = Stamped(stamp);
  f.progress_node = node;
  return f;
}

NodeProgress Finished(TimeNs stamp, uint32_t calibration_version = 0) {
  NodeProgress p;
  p.stamp_ns = stamp;
  p.calibration_version = calibration_version;
  return p;
}

class LockstepReplayTest : public ::testing::Test {
 protected:
  LockstepReplayTest() : replay_({{"fusion_node", "tracker_node"}, {"fusion_node"}, {"recorder"}, "", {}}) {}

  // Admits and publishes a message that may go now; false when it must wait (left admitted).
  bool Goes(const std::string& topic, const MessageFacts& facts) {
    EXPECT_TRUE(replay_.Admit(topic, facts)) << topic;
    if (!replay_.MayPublish()) return false;
    replay_.Published();
    return true;
  }
  void Up() {
    replay_.OnProgress("fusion_node", Finished(0));
    replay_.OnProgress("tracker_node", Finished(0));
    replay_.OnProgress("recorder", Finished(0));
  }
  void BothFinish(TimeNs stamp) {
    replay_.OnProgress("fusion_node", Finished(stamp));
    replay_.OnProgress("tracker_node", Finished(stamp));
  }

  LockstepReplay replay_;
};

TEST_F(LockstepReplayTest, NothingGoesBeforeEveryProcessIsUp) {
  EXPECT_FALSE(Goes(kTriggers, Stamped(kT0)));
  EXPECT_EQ(replay_.Waiting(), "fusion_node to start; tracker_node to start; recorder to start");
  replay_.OnProgress("fusion_node", Finished(0));
  replay_.OnProgress("tracker_node", Finished(0));
  EXPECT_FALSE(replay_.MayPublish());
  EXPECT_EQ(replay_.Waiting(), "recorder to start");
  replay_.OnProgress("recorder", Finished(0));  // a process to wait for only before the first message
  EXPECT_TRUE(replay_.MayPublish());
}

TEST_F(LockstepReplayTest, TheNextInstantWaitsUntilEveryProcessFinishedThisOne) {
  Up();
  const TimeNs k0 = kT0, k1 = kT0 + kPeriod;
  EXPECT_TRUE(Goes(kTriggers, Stamped(k0)));
  EXPECT_TRUE(Goes(kOdometry, Stamped(k0 - 1000)));  // before the first instant
  for (int camera = 0; camera < 3; ++camera) EXPECT_TRUE(Goes(kTiles, Stamped(k0))) << camera;
  EXPECT_EQ(replay_.last_instant(), k0);
  // Instant 1 starts with its trigger: it waits for both processes to finish instant 0.
  EXPECT_FALSE(Goes(kTriggers, Stamped(k1)));
  replay_.OnProgress("fusion_node", Finished(k0));
  EXPECT_FALSE(replay_.MayPublish());
  EXPECT_EQ(replay_.Waiting(), "tracker_node to finish " + std::to_string(k0));
  replay_.OnProgress("tracker_node", Finished(k0));
  ASSERT_TRUE(replay_.MayPublish());
  replay_.Published();
  // The rest of instant 1 goes at once: its stamp is the instant published last.
  EXPECT_TRUE(Goes(kTiles, Stamped(k1)));
  EXPECT_TRUE(Goes(kTiles, Stamped(k1)));
}

// As sim_odometry records a lockstep run: a sample reaches the vehicle's bus after its stamp, so
// the sample stamped at trigger 0 goes out with trigger 1's batch, after both processes finished
// instant 0, and the recorder may log it before their progress (each writer's messages reach it on
// their own). Its place comes from the source's progress: by trigger 0 no sample, by 1 two.
TEST(LockstepReplayOdometryTest, ASampleGoesWithTheBatchThatCountsIt) {
  const TimeNs k0 = kT0, k1 = kT0 + kPeriod, k2 = kT0 + 2 * kPeriod;
  LockstepReplayOptions options{{"fusion_node", "tracker_node"}, {"fusion_node"}, {}, "sim_odometry", {}};
  options.batches = {{0, 0}, {k0, 0}, {k1, 2}, {k2, 3}};
  LockstepReplay replay(options);
  for (const char* node : {"fusion_node", "tracker_node"}) replay.OnProgress(node, Finished(0));
  auto goes = [&](const std::string& topic, MessageFacts facts) {
    EXPECT_TRUE(replay.Admit(topic, facts));
    if (!replay.MayPublish()) return false;
    replay.Published();
    return true;
  };
  auto sample = [](uint64_t sequence, TimeNs stamp) {
    MessageFacts f = Stamped(stamp);
    f.sequence = sequence;
    return f;
  };
  EXPECT_TRUE(goes(kTriggers, Stamped(k0)));
  EXPECT_TRUE(goes(kProgress, ProgressOf("sim_odometry", k0)));
  EXPECT_TRUE(goes(kTiles, Stamped(k0)));
  EXPECT_FALSE(goes(kOdometry, sample(1, k0)));  // batch k1: after instant 0
  EXPECT_EQ(replay.Waiting(), "fusion_node to finish " + std::to_string(k0) + "; tracker_node to finish " +
                                  std::to_string(k0));
  replay.OnProgress("fusion_node", Finished(k0));
  replay.OnProgress("tracker_node", Finished(k0));
  ASSERT_TRUE(replay.MayPublish());
  replay.Published();
  EXPECT_TRUE(goes(kTriggers, Stamped(k1)));
  // The batch's second sample, logged after its trigger.
  EXPECT_TRUE(goes(kOdometry, sample(2, k0 + 20'000'000)));
  EXPECT_TRUE(goes(kProgress, ProgressOf("sim_odometry", k1)));
  EXPECT_TRUE(goes(kTiles, Stamped(k1)));
  EXPECT_FALSE(goes(kOdometry, sample(3, k0 + 40'000'000)));  // batch k2: after instant 1
  // Past the last batch recorded: after the last instant.
  EXPECT_FALSE(replay.Admit(kOdometry, sample(4, k2)) && replay.MayPublish());
}

TEST_F(LockstepReplayTest, TheFedProcessesRecordedProgressIsNotReplayedOthersIs) {
  Up();
  EXPECT_FALSE(replay_.Admit(kProgress, ProgressOf("fusion_node", kT0)));
  EXPECT_FALSE(replay_.Admit(kProgress, ProgressOf("tracker_node", kT0)));
  EXPECT_FALSE(replay_.Admit(kProgress, ProgressOf("recorder", 0)));
  EXPECT_TRUE(replay_.Admit(kProgress, ProgressOf("sim_odometry", kT0)));
  EXPECT_TRUE(replay_.Admit(kProgress, ProgressOf("camera_node/cam0", kT0)));
}

TEST_F(LockstepReplayTest, TopicsWithoutInstantsGoInOrder) {
  Up();
  EXPECT_TRUE(Goes(kTriggers, Stamped(kT0)));
  // A diagnostics report carries the wall clock, a topic outside the catalogue no stamp at all:
  // neither waits for an instant, nor starts one.
  EXPECT_TRUE(Goes("rt/diagnostics", Stamped(kT0 + 1'000'000'000'000)));
  EXPECT_TRUE(Goes("rt/other", MessageFacts{}));
  EXPECT_EQ(replay_.last_instant(), kT0);
  // Without an odometry source to place them, samples go in recorded order.
  EXPECT_TRUE(Goes(kOdometry, Stamped(kT0 + 5 * kPeriod)));
  EXPECT_FALSE(IsInstantTopic(kOdometry));
  EXPECT_FALSE(IsInstantTopic(kProgress));
  EXPECT_FALSE(IsInstantTopic(kCalibration));
  EXPECT_FALSE(IsInstantTopic("rt/asparagus/harvest_targets"));
  EXPECT_TRUE(IsInstantTopic("rt/asparagus/ground_image"));
  EXPECT_TRUE(IsInstantTopic("rt/asparagus/hypotheses"));
}

TEST_F(LockstepReplayTest, AnInstantACalibrationAppliesToWaitsUntilItsUsersHoldIt) {
  Up();
  const TimeNs k0 = kT0, k1 = kT0 + kPeriod, k2 = kT0 + 2 * kPeriod;
  EXPECT_TRUE(Goes(kTriggers, Stamped(k0)));
  MessageFacts calibration;
  calibration.calibration_version = 3;
  calibration.calibration_apply_from_ns = k2;
  EXPECT_TRUE(Goes(kCalibration, calibration));
  BothFinish(k0);
  EXPECT_TRUE(Goes(kTriggers, Stamped(k1)));  // before the calibration applies
  BothFinish(k1);
  EXPECT_FALSE(Goes(kTriggers, Stamped(k2)));
  EXPECT_EQ(replay_.Waiting(), "fusion_node to take calibration version 3");
  replay_.OnProgress("fusion_node", Finished(k1, 3));
  EXPECT_TRUE(replay_.MayPublish());
}

TEST_F(LockstepReplayTest, TheReplayIsDoneWhenEveryProcessFinishedTheLastInstant) {
  EXPECT_FALSE(replay_.Done());
  Up();
  EXPECT_TRUE(replay_.Done());  // nothing published
  EXPECT_TRUE(Goes(kTriggers, Stamped(kT0)));
  EXPECT_TRUE(Goes(kTiles, Stamped(kT0)));
  EXPECT_FALSE(replay_.Done());
  replay_.OnProgress("tracker_node", Finished(kT0));
  EXPECT_FALSE(replay_.Done());
  replay_.OnProgress("fusion_node", Finished(kT0));
  EXPECT_TRUE(replay_.Done());
}

TEST(LockstepReplayOptionsTest, UnusableOptionsAreNamed) {
  try {
    LockstepReplay r({{}, {}, {}, "", {}});
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "lockstep replay: no process to wait for");
  }
  try {
    LockstepReplay r({{"tracker_node"}, {"fusion_node"}, {}, "", {}});
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "lockstep replay: calibration user fusion_node is not a process waited for");
  }
}

}  // namespace
}  // namespace asparagus::recording
