// Tracker::Save / Restore (tracker_checkpoint.proto): a tracker restored from the state after N
// steps gives exactly the outputs of the uninterrupted run for the next M steps (every field, bit
// for bit), and a state of other options or a malformed one is refused with its reason.
#include <gtest/gtest.h>

#include <cstring>

#include "tracker_node/test/scenario.h"
#include "tracker_node/tracker.h"
#include "tracker_node/tracker_checkpoint.pb.h"

namespace asparagus::tracker {
namespace {

using testing::Scenario;
using testing::ScenarioOptions;

// Bit-exact equality of doubles (== would pass -0.0 against 0.0).
template <typename A>
bool Same(const A& a, const A& b) {
  return std::memcmp(&a, &b, sizeof(A)) == 0;
}
template <typename Derived>
bool SameMatrix(const Eigen::MatrixBase<Derived>& a, const Eigen::MatrixBase<Derived>& b) {
  for (int i = 0; i < a.size(); ++i) {
    if (!Same(a.derived().data()[i], b.derived().data()[i])) return false;
  }
  return true;
}

void ExpectSameMotion(const EgoMotion& a, const EgoMotion& b) {
  EXPECT_TRUE(SameMatrix(a.motion.translation_m, b.motion.translation_m));
  EXPECT_TRUE(SameMatrix(a.motion.covariance_m2, b.motion.covariance_m2));
  EXPECT_TRUE(Same(a.yaw_rad, b.yaw_rad));
  EXPECT_EQ(a.flow_ok, b.flow_ok);
  EXPECT_EQ(a.odometry_used, b.odometry_used);
  EXPECT_EQ(a.odometry_rejected, b.odometry_rejected);
  EXPECT_EQ(a.predicted, b.predicted);
  EXPECT_EQ(a.flow.ok, b.flow.ok);
  EXPECT_TRUE(SameMatrix(a.flow.motion.translation_m, b.flow.motion.translation_m));
  EXPECT_TRUE(SameMatrix(a.flow.motion.covariance_m2, b.flow.motion.covariance_m2));
  EXPECT_EQ(a.flow.patches, b.flow.patches);
  EXPECT_EQ(a.flow.tracked, b.flow.tracked);
  EXPECT_EQ(a.flow.inliers, b.flow.inliers);
  EXPECT_EQ(a.flow.used_phase_correlation, b.flow.used_phase_correlation);
  EXPECT_EQ(a.flow.failure, b.flow.failure);
  EXPECT_TRUE(SameMatrix(a.velocity_m_s, b.velocity_m_s));
}

void ExpectSameTrack(const Track& a, const Track& b) {
  EXPECT_EQ(a.id, b.id);
  EXPECT_EQ(a.state, b.state);
  EXPECT_TRUE(SameMatrix(a.base_field, b.base_field));
  EXPECT_TRUE(SameMatrix(a.base_rig, b.base_rig));
  EXPECT_TRUE(SameMatrix(a.base_covariance_m2, b.base_covariance_m2));
  EXPECT_TRUE(Same(a.stem_length_m, b.stem_length_m));
  EXPECT_TRUE(Same(a.stem_length_variance_m2, b.stem_length_variance_m2));
  EXPECT_EQ(a.associated_frames, b.associated_frames);
  EXPECT_EQ(a.missed_frames, b.missed_frames);
  EXPECT_EQ(a.decision, b.decision);
}

void ExpectSameTarget(const HarvestTarget& a, const HarvestTarget& b) {
  EXPECT_EQ(a.trigger_stamp_ns, b.trigger_stamp_ns);
  EXPECT_EQ(a.track_id, b.track_id);
  EXPECT_EQ(a.decision, b.decision);
  EXPECT_TRUE(SameMatrix(a.cut_point_rig, b.cut_point_rig));
  EXPECT_TRUE(SameMatrix(a.cut_point_field, b.cut_point_field));
  EXPECT_TRUE(Same(a.stem_length_m, b.stem_length_m));
  EXPECT_TRUE(Same(a.stem_length_sigma_m, b.stem_length_sigma_m));
  EXPECT_TRUE(SameMatrix(a.base_covariance_m2, b.base_covariance_m2));
  EXPECT_EQ(a.expected_at_cutter_ns, b.expected_at_cutter_ns);
  EXPECT_EQ(a.uncertain, b.uncertain);
  EXPECT_EQ(a.reachable, b.reachable);
}

void ExpectSameResult(const StepResult& a, const StepResult& b) {
  EXPECT_EQ(a.stamp, b.stamp);
  EXPECT_TRUE(SameMatrix(a.T_field_rig.matrix(), b.T_field_rig.matrix()));
  ExpectSameMotion(a.ego_motion, b.ego_motion);
  ASSERT_EQ(a.tracks.size(), b.tracks.size());
  for (size_t i = 0; i < a.tracks.size(); ++i) ExpectSameTrack(a.tracks[i], b.tracks[i]);
  ASSERT_EQ(a.targets.size(), b.targets.size());
  for (size_t i = 0; i < a.targets.size(); ++i) ExpectSameTarget(a.targets[i], b.targets[i]);
  EXPECT_EQ(a.hypotheses_used, b.hypotheses_used);
  EXPECT_EQ(a.hypotheses_rejected, b.hypotheses_rejected);
  EXPECT_EQ(a.births, b.births);
  EXPECT_EQ(a.deletions, b.deletions);
}

// A scenario that exercises every part of the state: flow on ground images (with dropped
// images, so the motion since the last image is carried), odometry with a slip (the gate's
// window), tracks born, decided and deleted, cuts scheduled.
ScenarioOptions Busy() {
  ScenarioOptions s;
  s.seed = 7;
  s.ground_images = true;
  s.odometry = true;
  s.frames = 80;
  s.dropped_frames = {30, 31};
  return s;
}

TrackerOptions OptionsOf(const ScenarioOptions& s) {
  TrackerOptions o;
  o.rig.view_x_min_m = s.view_x_min_m;
  o.rig.view_x_max_m = s.view_x_max_m;
  return o;
}

std::vector<StepInput> Inputs(const Scenario& scenario) {
  std::vector<StepInput> inputs;
  for (int k = 0; k < scenario.frames(); ++k) {
    if (scenario.Dropped(k)) continue;
    testing::ScenarioFrame f = scenario.Frame(k);
    if (k % 9 == 4) f.input.ground.reset();  // an image lost now and then
    if (k >= 40 && k < 55 && f.input.odometry) f.input.odometry->velocity_rig_m_s *= 1.15;  // slipping
    inputs.push_back(std::move(f.input));
  }
  return inputs;
}

TEST(TrackerCheckpointTest, RestoredAfterAnyStepGivesTheUninterruptedOutputs) {
  const ScenarioOptions s = Busy();
  const Scenario scenario(s, testing::RandomRow(s.seed, 10, 0.55, 0.04, 0.1, 0.3, 0.12, 0.34));
  const std::vector<StepInput> inputs = Inputs(scenario);
  const TrackerOptions options = OptionsOf(s);
  Tracker whole(options);
  std::vector<StepResult> expected;
  int targets = 0, deletions = 0, rejected = 0;
  for (const StepInput& in : inputs) {
    expected.push_back(whole.Step(in));
    targets += static_cast<int>(expected.back().targets.size());
    deletions += expected.back().deletions;
    rejected += expected.back().ego_motion.odometry_rejected;
  }
  // The scenario reaches every part of the state.
  ASSERT_GE(targets, 4);
  ASSERT_GE(deletions, 1);
  ASSERT_GE(rejected, 1);

  for (const size_t n : {size_t{1}, size_t{17}, size_t{29}, size_t{44}, size_t{60}}) {
    SCOPED_TRACE("restored after " + std::to_string(n) + " steps");
    Tracker first(options);
    for (size_t k = 0; k < n; ++k) first.Step(inputs[k]);
    // Through bytes, as the node's file does.
    std::string bytes;
    ASSERT_TRUE(first.Save().SerializeToString(&bytes));
    proto::TrackerState state;
    ASSERT_TRUE(state.ParseFromString(bytes));
    Tracker second(options);
    second.Restore(state);
    EXPECT_EQ(second.last_stamp(), inputs[n - 1].stamp);
    for (size_t k = n; k < inputs.size(); ++k) {
      SCOPED_TRACE("step " + std::to_string(k));
      ExpectSameResult(second.Step(inputs[k]), expected[k]);
      if (::testing::Test::HasFailure()) return;
    }
  }
}

// The guard: a tracker that starts empty at step N, or one restored without the flow's image,
// gives other outputs (so the comparison above can fail).
TEST(TrackerCheckpointTest, WithoutTheStateTheOutputsDiffer) {
  const ScenarioOptions s = Busy();
  const Scenario scenario(s, testing::RandomRow(s.seed, 10, 0.55, 0.04, 0.1, 0.3, 0.12, 0.34));
  const std::vector<StepInput> inputs = Inputs(scenario);
  const TrackerOptions options = OptionsOf(s);
  const size_t n = 29;
  Tracker whole(options);
  std::vector<StepResult> expected;
  for (const StepInput& in : inputs) expected.push_back(whole.Step(in));

  Tracker empty(options);
  const StepResult fresh = empty.Step(inputs[n]);
  EXPECT_NE(fresh.tracks.size(), expected[n].tracks.size());

  Tracker first(options);
  for (size_t k = 0; k < n; ++k) first.Step(inputs[k]);
  proto::TrackerState state = first.Save();
  ASSERT_TRUE(state.flow().have_previous());
  state.clear_flow();
  Tracker no_image(options);
  no_image.Restore(state);
  const StepResult r = no_image.Step(inputs[n]);
  ASSERT_TRUE(inputs[n].ground.has_value());
  EXPECT_TRUE(expected[n].ego_motion.flow_ok);
  EXPECT_FALSE(r.ego_motion.flow_ok);
  EXPECT_EQ(r.ego_motion.flow.failure, "no previous ground image on the same grid");
}

TEST(TrackerCheckpointTest, AStateOfOtherOptionsIsRefusedNamingTheOption) {
  TrackerOptions options;
  Tracker first(options);
  const proto::TrackerState state = first.Save();
  options.tracking.set_gate_chi2(12);
  Tracker other(options);
  try {
    other.Restore(state);
    FAIL() << "restored a state of other options";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("other tracker options or another rig: saved 'tracking.gate_chi2=0x1.04ccccccccccdp+4'"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("configured 'tracking.gate_chi2=0x1.8p+3'"), std::string::npos) << e.what();
  }
  options = TrackerOptions();
  options.rig.cutter_x_m = -0.7;  // another rig
  Tracker rig(options);
  EXPECT_THROW(rig.Restore(state), std::invalid_argument);
}

TEST(TrackerCheckpointTest, AMalformedStateIsRefusedAndChangesNothing) {
  const TrackerOptions options;
  Tracker first(options);
  proto::TrackerState state = first.Save();
  state.mutable_t_field_rig()->RemoveLast();
  Tracker second(options);
  try {
    second.Restore(state);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "tracker state: t_field_rig has 15 values, expected 16");
  }
  EXPECT_FALSE(second.last_stamp().has_value());

  state = first.Save();
  proto::Flow* flow = state.mutable_flow();
  flow->set_have_previous(true);
  flow->mutable_grid()->set_width_px(100);
  flow->mutable_grid()->set_height_px(80);
  flow->mutable_grid()->set_resolution_m_per_px(0.001);
  flow->set_previous_image(std::string(100, '\0'));
  EXPECT_THROW(second.Restore(state), std::invalid_argument);

  // Restoring into a tracker that has stepped would mix two histories.
  StepInput in;
  in.stamp = 1;
  second.Step(in);
  EXPECT_THROW(second.Restore(first.Save()), std::invalid_argument);
}

// A node that lost its checkpoint numbers its tracks beyond its earlier life's.
TEST(TrackerCheckpointTest, IdsCanStartBeyondAnEarlierLifes) {
  const ScenarioOptions s = Busy();
  const Scenario scenario(s, testing::RandomRow(s.seed, 10, 0.55, 0.04, 0.1, 0.3, 0.12, 0.34));
  const std::vector<StepInput> inputs = Inputs(scenario);
  Tracker tracker(OptionsOf(s));
  tracker.StartIdsAt(5000);
  uint64_t lowest = UINT64_MAX;
  for (size_t k = 0; k < 20; ++k) {
    for (const Track& t : tracker.Step(inputs[k]).tracks) lowest = std::min(lowest, t.id);
  }
  EXPECT_EQ(lowest, 5000u);
  EXPECT_THROW(tracker.StartIdsAt(9000), std::invalid_argument);
  Tracker fresh(OptionsOf(s));
  EXPECT_THROW(fresh.StartIdsAt(0), std::invalid_argument);
}

}  // namespace
}  // namespace asparagus::tracker
