#include "tracker_node/step_inputs.h"

#include <gtest/gtest.h>

namespace asparagus::tracker {
namespace {

// The schema's defaults: a 5 ms image wait, odometry up to 0.2 s old.
config::TrackerNodeConfig Options(config::Pacing pacing, bool wait_for_odometry = false) {
  config::TrackerNodeConfig o;
  o.set_pacing(pacing);
  if (wait_for_odometry) o.set_odometry_node("sim_odometry");
  return o;
}

std::vector<Hypothesis> One() { return std::vector<Hypothesis>(1); }

GroundImage Image(TimeNs stamp) {
  GroundImage g;
  g.trigger_stamp_ns = stamp;
  g.image = cv::Mat(8, 8, CV_8UC1, cv::Scalar(7));
  return g;
}

// Measured at `stamp`, `v` m/s along x.
Odometry Speed(TimeNs stamp, double v) {
  Odometry o;
  o.stamp_ns = stamp;
  o.velocity_rig_m_s = {v, 0};
  return o;
}

TEST(StepInputsTest, HypothesesWithoutAnImageGoAtOnceWithOneTheyWaitForIt) {
  StepInputs in(Options(config::LOCKSTEP));
  std::vector<StepInput> ready;
  in.AddHypotheses(10, One(), false, 0, &ready);
  ASSERT_EQ(ready.size(), 1u);
  EXPECT_FALSE(ready[0].ground);
  in.AddHypotheses(20, One(), true, 0, &ready);
  EXPECT_FALSE(in.NextPoll()) << "lockstep: nothing to poll for";
  in.Poll(1'000'000'000, &ready);
  EXPECT_EQ(ready.size(), 1u) << "lockstep waits for the image";
  in.AddImage(Image(20), 0, &ready);
  ASSERT_EQ(ready.size(), 2u);
  ASSERT_TRUE(ready[1].ground);
  EXPECT_EQ(ready[1].ground->image.at<uint8_t>(0, 0), 7);
}

TEST(StepInputsTest, RealtimeStepsWithoutTheImageOnceItsWaitRanOut) {
  StepInputs in(Options(config::REALTIME));
  std::vector<StepInput> ready;
  in.AddImage(Image(10), 0, &ready);  // the image first, as fusion sends it
  in.AddHypotheses(10, One(), true, 1, &ready);
  ASSERT_EQ(ready.size(), 1u);
  EXPECT_TRUE(ready[0].ground);
  EXPECT_FALSE(in.NextPoll());
  in.AddHypotheses(20, One(), true, 100, &ready);
  EXPECT_EQ(in.NextPoll(), 100 + 5'000'000);
  in.Poll(100 + 4'999'999, &ready);
  EXPECT_EQ(ready.size(), 1u);
  in.Poll(100 + 5'000'000, &ready);
  ASSERT_EQ(ready.size(), 2u);
  EXPECT_FALSE(ready[1].ground);
  EXPECT_FALSE(in.NextPoll());
  in.AddHypotheses(20, One(), true, 0, &ready);
  EXPECT_EQ(in.late_hypotheses(), 1u);
  in.AddImage(Image(20), 0, &ready);
  EXPECT_EQ(in.unused_images(), 1u);
}

TEST(StepInputsTest, TheOdometryAtAnInstantIsTheNewestNotAfterIt) {
  StepInputs in(Options(config::REALTIME));
  std::vector<StepInput> ready;
  in.AddOdometry(Speed(100, 1), 1, &ready);
  in.AddOdometry(Speed(200, 2), 2, &ready);
  in.AddOdometry(Speed(300, 3), 3, &ready);
  in.AddOdometry(Speed(250, 9), 4, &ready);  // older than the last: dropped
  in.AddHypotheses(250, One(), false, 0, &ready);
  ASSERT_EQ(ready.size(), 1u);
  ASSERT_TRUE(ready[0].odometry);
  EXPECT_EQ(ready[0].odometry->velocity_rig_m_s.x(), 2);
  // Older than the maximum age: none.
  in.AddHypotheses(300 + 200'000'001, One(), false, 0, &ready);
  ASSERT_EQ(ready.size(), 2u);
  EXPECT_FALSE(ready[1].odometry);
}

TEST(StepInputsTest, LockstepWaitsForTheOdometrySourcesProgress) {
  StepInputs in(Options(config::LOCKSTEP, true));
  std::vector<StepInput> ready;
  in.AddHypotheses(10, One(), false, 0, &ready);
  in.AddHypotheses(20, One(), false, 0, &ready);
  EXPECT_TRUE(ready.empty());
  in.AddOdometry(Speed(15, 1.5), 1, &ready);
  in.OdometryPublishedThrough(10, 1, &ready);
  ASSERT_EQ(ready.size(), 1u);
  EXPECT_FALSE(ready[0].odometry) << "the sample at 15 is after the instant at 10";
  // The source published a second sample by 20: the instant waits for it too.
  in.OdometryPublishedThrough(20, 2, &ready);
  ASSERT_EQ(ready.size(), 1u);
  in.AddOdometry(Speed(18, 1.8), 2, &ready);
  ASSERT_EQ(ready.size(), 2u);
  ASSERT_TRUE(ready[1].odometry);
  EXPECT_EQ(ready[1].odometry->velocity_rig_m_s.x(), 1.8);
}

TEST(StepInputsTest, AnOptionThatBreaksItsRuleIsNamed) {
  config::TrackerNodeConfig o = Options(config::REALTIME);
  o.set_image_wait_s(0);
  o.set_max_pending_instants(0);
  try {
    StepInputs in(o);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()),
              "StepInputs: image_wait_s: must be > 0, got 0\nStepInputs: max_pending_instants: must be >= 1, got 0\n");
  }
  // The fields StepInputs does not read (rig_file, dds, ego_motion, tracking: required in a file) are
  // not its to check.
  EXPECT_NO_THROW(StepInputs{Options(config::LOCKSTEP)});
}

// A tracker restarted from its checkpoint of instant 20 gets the writers' history again: what it
// had stepped is dropped, and the odometry it never saw counts by its sequence numbers.
TEST(StepInputsTest, ARestartedTrackerSkipsWhatItSteppedAndCountsOdometryBySequence) {
  StepInputs in(Options(config::LOCKSTEP, true));
  in.SkipThrough(20);
  std::vector<StepInput> ready;
  in.AddHypotheses(10, One(), true, 0, &ready);
  in.AddImage(Image(20), 0, &ready);
  in.AddHypotheses(20, One(), true, 0, &ready);
  EXPECT_EQ(in.replayed_inputs(), 3u);
  EXPECT_EQ(in.late_hypotheses(), 0u);
  in.AddHypotheses(30, One(), true, 0, &ready);
  in.AddImage(Image(30), 0, &ready);
  // The source published 40 samples through 30; the restarted tracker receives the last few.
  in.OdometryPublishedThrough(30, 40, &ready);
  in.AddOdometry(Speed(25, 2.5), 39, &ready);
  EXPECT_TRUE(ready.empty()) << "sample 40 is still on its way";
  in.AddOdometry(Speed(29, 2.9), 40, &ready);
  ASSERT_EQ(ready.size(), 1u);
  EXPECT_EQ(ready[0].stamp, 30);
  ASSERT_TRUE(ready[0].ground);
  ASSERT_TRUE(ready[0].odometry);
  EXPECT_EQ(ready[0].odometry->velocity_rig_m_s.x(), 2.9);
}

}  // namespace
}  // namespace asparagus::tracker
