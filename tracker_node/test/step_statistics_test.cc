#include "tracker_node/step_statistics.h"

#include <gtest/gtest.h>

#include "tracker_node/tracker_checkpoint.pb.h"

namespace asparagus::tracker {
namespace {

constexpr TimeNs kMs = 1'000'000;

// An instant at `stamp_ms` with a fused image and the odometry's speed `v_m_s` along x.
StepInput WithImage(int64_t stamp_ms, double v_m_s) {
  StepInput in;
  in.stamp = stamp_ms * kMs;
  in.ground.emplace();
  in.odometry.emplace();
  in.odometry->velocity_rig_m_s = {v_m_s, 0};
  return in;
}

// A step whose flow held: `dx_m` along x with the variances (4e-8, 5e-8) m^2 (sigma sqrt(9e-8) m = 0.3 mm).
StepResult FlowOk(double dx_m, int patches, int tracked, int inliers) {
  StepResult r;
  r.ego_motion.flow_ok = true;
  r.ego_motion.flow.ok = true;
  r.ego_motion.flow.motion.translation_m = {dx_m, 0};
  r.ego_motion.flow.motion.covariance_m2 << 4e-8, 0, 0, 5e-8;
  r.ego_motion.flow.patches = patches;
  r.ego_motion.flow.tracked = tracked;
  r.ego_motion.flow.inliers = inliers;
  return r;
}

StepResult FlowFailed(const std::string& why) {
  StepResult r;
  r.ego_motion.odometry_used = true;
  r.ego_motion.flow.patches = 40;
  r.ego_motion.flow.failure = why;
  return r;
}

HarvestTarget Target(Decision d, int64_t trigger_ms) {
  HarvestTarget t;
  t.decision = d;
  t.trigger_stamp_ns = trigger_ms * kMs;
  return t;
}

TEST(StepStatisticsTest, TheFlowAgainstTheOdometryOverTheTimeSinceThePreviousImage) {
  StepStatistics s;
  s.Record(WithImage(100, 1.0), FlowOk(0.0195, 200, 180, 150), 2 * kMs);
  // 20 ms at 1 m/s: the odometry moved 20 mm, the flow 21 mm.
  s.Record(WithImage(120, 1.0), FlowOk(0.021, 210, 190, 160), 4 * kMs);
  s.Record(WithImage(140, 1.0), FlowFailed("7 inliers < 10"), 3 * kMs);
  const StepFigures& f = s.figures();
  ASSERT_EQ(f.flow_minus_odometry_mm.size(), 1u) << "the first image has no previous one; the failed flow none";
  EXPECT_NEAR(f.flow_minus_odometry_mm.Max(), 1.0, 1e-9);
  ASSERT_EQ(f.flow_sigma_mm.size(), 2u);
  EXPECT_NEAR(f.flow_sigma_mm.Max(), 0.3, 1e-9);
  EXPECT_EQ(f.flow_patches.size(), 3u);
  EXPECT_EQ(f.flow_patches.Quantile(0.5), 200);
  EXPECT_EQ(f.flow_tracked.Max(), 190);
  EXPECT_EQ(f.flow_inliers.Quantile(0), 0) << "the failed step's 0 inliers";
  EXPECT_EQ(f.step_ms.Quantile(0.5), 3.0);
  EXPECT_EQ(f.step_ms.Max(), 4.0);
  EXPECT_EQ(s.motion().flow_used, 2u);
  EXPECT_EQ(s.motion().odometry_used, 1u);
  EXPECT_EQ(s.motion().flow_failed, 1u);
  EXPECT_EQ(s.motion().last_flow_failure, "7 inliers < 10");
  EXPECT_EQ(s.counters().steps, 3u);
  EXPECT_EQ(s.counters().with_image, 3u);
}

TEST(StepStatisticsTest, AFailedStepKeepsThePreviousImageForTheNextFlow) {
  StepStatistics s;
  s.Record(WithImage(100, 2.0), FlowOk(0.04, 1, 1, 1), kMs);
  s.RecordFailure(WithImage(120, 2.0));
  // 40 ms since the last stepped image at 2 m/s: 80 mm by the odometry, 83 by the flow.
  s.Record(WithImage(140, 2.0), FlowOk(0.083, 1, 1, 1), kMs);
  ASSERT_EQ(s.figures().flow_minus_odometry_mm.size(), 1u);
  EXPECT_NEAR(s.figures().flow_minus_odometry_mm.Max(), 3.0, 1e-9);
  EXPECT_EQ(s.counters().steps, 2u);
  EXPECT_EQ(s.counters().failed_steps, 1u);
  EXPECT_EQ(s.counters().with_image, 3u) << "a failed step with its image counts too";
  EXPECT_EQ(s.figures().step_ms.size(), 2u) << "a failed step has no step time";
}

TEST(StepStatisticsTest, AStepWithoutAnImageHasNoFlowFigures) {
  StepStatistics s;
  StepInput in;
  in.stamp = 5 * kMs;
  StepResult r;
  r.ego_motion.predicted = true;
  s.Record(in, r, kMs);
  EXPECT_EQ(s.counters().steps, 1u);
  EXPECT_EQ(s.counters().with_image, 0u);
  EXPECT_EQ(s.motion().predicted, 1u);
  EXPECT_EQ(s.motion().flow_failed, 0u) << "no image: no flow to fail";
  EXPECT_EQ(s.figures().flow_patches.size(), 0u);
}

TEST(StepStatisticsTest, TargetsPerDecisionAndTheirLatency) {
  StepStatistics s;
  StepResult r;
  r.targets = {Target(Decision::kHarvest, 100), Target(Decision::kHarvest, 100), Target(Decision::kLeave, 100)};
  s.Record(StepInput{}, r, kMs);
  r.targets = {Target(Decision::kDiscard, 120)};
  s.Record(StepInput{}, r, kMs);
  EXPECT_EQ(s.counters().targets, 4u);
  EXPECT_EQ(s.counters().decisions[0], 0u);
  EXPECT_EQ(s.counters().decisions[1], 2u);
  EXPECT_EQ(s.counters().decisions[2], 1u);
  EXPECT_EQ(s.counters().decisions[3], 1u);
  s.RecordTargetOut(Target(Decision::kHarvest, 100), 137 * kMs);
  s.RecordTransfer(1000 * kMs, 1002 * kMs + 500'000);
  EXPECT_NEAR(s.figures().trigger_to_target_ms.Max(), 37.0, 1e-9);
  EXPECT_NEAR(s.figures().hypotheses_transfer_ms.Max(), 2.5, 1e-9);
  s.RecordBadImage();
  EXPECT_EQ(s.bad_images(), 1u);
}

TEST(StepStatisticsTest, TheCountersGoThroughTheCheckpoint) {
  StepStatistics s;
  StepResult r;
  r.targets = {Target(Decision::kHarvest, 1), Target(Decision::kDiscard, 1)};
  s.Record(WithImage(100, 1.0), r, kMs);
  s.RecordFailure(StepInput{});
  proto::NodeCheckpoint checkpoint;
  s.Save(&checkpoint);
  EXPECT_EQ(checkpoint.steps(), 1u);
  EXPECT_EQ(checkpoint.steps_failed(), 1u);
  EXPECT_EQ(checkpoint.steps_with_image(), 1u);
  EXPECT_EQ(checkpoint.targets(), 2u);
  ASSERT_EQ(checkpoint.decisions_size(), 4);
  EXPECT_EQ(checkpoint.decisions(1), 1u);
  EXPECT_EQ(checkpoint.decisions(2), 1u);

  StepStatistics restored;
  restored.Record(WithImage(5, 1.0), FlowFailed("first"), kMs);  // what Restore replaces
  restored.Restore(checkpoint);
  EXPECT_EQ(restored.counters().steps, 1u);
  EXPECT_EQ(restored.counters().failed_steps, 1u);
  EXPECT_EQ(restored.counters().with_image, 1u);
  EXPECT_EQ(restored.counters().targets, 2u);
  EXPECT_EQ(restored.counters().decisions[1], 1u);
  EXPECT_EQ(restored.counters().decisions[2], 1u);
  EXPECT_EQ(restored.motion().flow_failed, 0u) << "the ego-motion's health starts afresh";
  EXPECT_EQ(restored.figures().step_ms.size(), 0u);
  proto::NodeCheckpoint again;
  restored.Save(&again);
  EXPECT_EQ(again.SerializeAsString(), checkpoint.SerializeAsString());
}

}  // namespace
}  // namespace asparagus::tracker
