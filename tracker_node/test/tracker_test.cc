#include "tracker_node/tracker.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "tracker_node/test/scenario.h"

namespace asparagus::tracker {
namespace {

using testing::Scenario;
using testing::ScenarioOptions;
using testing::SpearTruth;

TrackerOptions OptionsFor(const ScenarioOptions& s) {
  TrackerOptions o;
  o.rig.view_x_min_m = s.view_x_min_m;
  o.rig.view_x_max_m = s.view_x_max_m;
  return o;
}

Decision TrueDecision(const TrackerOptions& o, double h) {
  if (h > o.rig.harvest_max_m) return Decision::kDiscard;
  if (h > o.rig.harvest_min_m) return Decision::kHarvest;
  return Decision::kLeave;
}

double BoundaryDistance(const TrackerOptions& o, double h) {
  return std::min(std::abs(h - o.rig.harvest_min_m), std::abs(h - o.rig.harvest_max_m));
}

struct Outcome {
  struct Target {
    int frame;
    HarvestTarget target;
    int spear_id;  // nearest true spear within 10 mm, else -1
    double cut_error_rig_m;
    double cut_error_field_m;
  };
  std::vector<Target> targets;
  std::map<int, int> first_seen;            // spear id -> first frame with a hypothesis
  std::map<int, std::set<uint64_t>> spear_tracks;  // spear id -> ids of confirmed tracks on it
  std::map<uint64_t, std::set<int>> track_spears;
  double max_pose_error_m = 0;
  double cutter_time_error_max_s = 0;  // at constant speed only
};

// Runs the tracker over every delivered frame and matches its output against the truth.
Outcome RunTracker(const Scenario& scenario, Tracker& tracker, bool check_cutter_time = false) {
  Outcome out;
  const Pose3 T0 = scenario.TruePose(0);
  const TrackerOptions& o = tracker.options();
  for (int k = 0; k < scenario.frames(); ++k) {
    if (scenario.Dropped(k)) continue;
    const testing::ScenarioFrame f = scenario.Frame(k);
    for (size_t i = 0; i < f.truth_ids.size(); ++i) {
      if (f.truth_ids[i] > 0) out.first_seen.emplace(f.truth_ids[i], k);
    }
    const StepResult r = tracker.Step(f.input);
    // The tracker's field frame is the rig's pose at its first step.
    const Pose3 T_field_rig_true = T0.inverse() * f.T_field_rig;
    out.max_pose_error_m = std::max(out.max_pose_error_m,
                                    (r.T_field_rig.translation() - T_field_rig_true.translation()).norm());
    const Pose3 T_rig_field = f.T_field_rig.inverse();
    auto nearest = [&](const Eigen::Vector2d& p_rig, double* distance) {
      int best = -1;
      double best_d = 0.01;
      for (const SpearTruth& s : scenario.spears()) {
        const Eigen::Vector2d q = (T_rig_field * Eigen::Vector3d(s.base_field.x(), s.base_field.y(), 0)).head<2>();
        const double d = (q - p_rig).norm();
        if (d < best_d) {
          best_d = d;
          best = s.id;
        }
      }
      if (distance) *distance = best_d;
      return best;
    };
    for (const Track& t : r.tracks) {
      if (t.state == TrackState::kTentative) continue;
      const int id = nearest(t.base_rig, nullptr);
      out.track_spears[t.id].insert(id);
      if (id > 0) out.spear_tracks[id].insert(t.id);
    }
    for (const HarvestTarget& t : r.targets) {
      Outcome::Target x{k, t, -1, 0, 0};
      x.spear_id = nearest(t.cut_point_rig.head<2>(), &x.cut_error_rig_m);
      if (x.spear_id > 0) {
        const SpearTruth& s = scenario.spears()[x.spear_id - 1];
        const Eigen::Vector3d truth_field = T0.inverse() * Eigen::Vector3d(s.base_field.x(), s.base_field.y(), o.rig.cut_height_m);
        x.cut_error_field_m = (t.cut_point_field - truth_field).norm();
        if (check_cutter_time && t.expected_at_cutter_ns) {
          const double truth_s = (x.target.cut_point_rig.x() - o.rig.cutter_x_m) / scenario.options().speed_m_s;
          const double stated_s = ToSeconds(*t.expected_at_cutter_ns - t.trigger_stamp_ns);
          out.cutter_time_error_max_s = std::max(out.cutter_time_error_max_s, std::abs(stated_s - truth_s));
        }
      }
      out.targets.push_back(x);
    }
  }
  return out;
}

struct Evaluation {
  int confusion[3][3] = {};  // [true decision - 1][decided - 1], spears > 5 mm from a boundary
  int clear = 0, clear_right = 0;
  int spears_without_target = 0, spears_with_several = 0, false_targets = 0, uncertain = 0;
  double cut_rmse_rig_m = 0, cut_rmse_field_m = 0;
  std::map<int, int> latency;  // frames from first hypothesis to decision -> count
  int max_latency = 0;
};

Evaluation Evaluate(const Scenario& scenario, const TrackerOptions& o, const Outcome& out, const char* name) {
  Evaluation e;
  std::map<int, std::vector<const Outcome::Target*>> per_spear;
  double sum_rig = 0, sum_field = 0;
  int n = 0;
  for (const Outcome::Target& t : out.targets) {
    if (t.spear_id < 0) {
      ++e.false_targets;
      continue;
    }
    per_spear[t.spear_id].push_back(&t);
    sum_rig += t.cut_error_rig_m * t.cut_error_rig_m;
    sum_field += t.cut_error_field_m * t.cut_error_field_m;
    ++n;
    if (t.target.uncertain) ++e.uncertain;
  }
  e.cut_rmse_rig_m = n ? std::sqrt(sum_rig / n) : 0;
  e.cut_rmse_field_m = n ? std::sqrt(sum_field / n) : 0;
  for (const SpearTruth& s : scenario.spears()) {
    if (!out.first_seen.count(s.id)) continue;  // never in view
    auto it = per_spear.find(s.id);
    if (it == per_spear.end()) {
      ++e.spears_without_target;
      continue;
    }
    if (it->second.size() > 1) {
      ++e.spears_with_several;
      for (const Outcome::Target* t : it->second) {
        std::printf("[%s] spear %d (x %.3f, y %.3f, height %.3f): target of track %llu at frame %d, height %.4f, "
                    "error %.1f mm, first seen %d\n", name, s.id, s.base_field.x(), s.base_field.y(), s.height_m,
                    static_cast<unsigned long long>(t->target.track_id), t->frame, t->target.stem_length_m,
                    t->cut_error_rig_m * 1e3, out.first_seen.at(s.id));
      }
    }
    const Outcome::Target& t = *it->second.front();
    const int latency = t.frame - out.first_seen.at(s.id);
    ++e.latency[latency];
    e.max_latency = std::max(e.max_latency, latency);
    if (BoundaryDistance(o, s.height_m) > 0.005) {
      const int truth = static_cast<int>(TrueDecision(o, s.height_m)) - 1;
      const int decided = static_cast<int>(t.target.decision) - 1;
      ++e.confusion[truth][decided];
      ++e.clear;
      if (truth == decided) ++e.clear_right;
    }
  }
  std::printf("[%s] %zu spears, %zu targets; decisions right %d/%d (%.1f%%) for spears > 5 mm from a boundary\n",
              name, scenario.spears().size(), out.targets.size(), e.clear_right, e.clear,
              e.clear ? 100.0 * e.clear_right / e.clear : 0.0);
  std::printf("[%s] confusion (rows truth, columns decided: harvest discard leave):\n", name);
  const char* names[3] = {"harvest", "discard", "leave  "};
  for (int i = 0; i < 3; ++i) std::printf("    %s %4d %4d %4d\n", names[i], e.confusion[i][0], e.confusion[i][1], e.confusion[i][2]);
  std::printf("[%s] cut point RMSE rig %.2f mm, field %.2f mm; max ego pose error %.2f mm; uncertain %d; "
              "missing %d, several %d, false %d\n",
              name, e.cut_rmse_rig_m * 1e3, e.cut_rmse_field_m * 1e3, out.max_pose_error_m * 1e3, e.uncertain,
              e.spears_without_target, e.spears_with_several, e.false_targets);
  std::printf("[%s] frames from first hypothesis to decision:", name);
  for (const auto& [frames, count] : e.latency) std::printf(" %d:%d", frames, count);
  std::printf("\n");
  return e;
}

void ExpectGood(const Evaluation& e) {
  EXPECT_EQ(e.spears_without_target, 0);
  EXPECT_EQ(e.spears_with_several, 0);
  EXPECT_EQ(e.false_targets, 0);
  EXPECT_GE(e.clear_right, 0.98 * e.clear);
  EXPECT_LT(e.cut_rmse_rig_m, 0.002);
  EXPECT_LE(e.max_latency, 10);
}

struct SpeedCase {
  double speed_m_s;
  bool images;
};

class TrackerSpeedTest : public ::testing::TestWithParam<SpeedCase> {};

// Issue 6, "done when": every spear decided once, >= 98% right away from the boundaries, cut point
// RMSE < 2 mm, decided within 10 frames.
TEST_P(TrackerSpeedTest, DecidesEverySpearOnce) {
  const SpeedCase c = GetParam();
  ScenarioOptions s;
  s.seed = c.images ? 11 : 7;
  s.speed_m_s = c.speed_m_s;
  s.ground_images = c.images;
  s.odometry = !c.images;
  const int spears = c.images ? 30 : 300;
  const auto row = testing::RandomRow(s.seed, spears, 0.7, 0.04, 0.12, 0.3, 0.10, 0.35);
  s.frames = static_cast<int>((row.back().base_field.x() + 0.7) / c.speed_m_s * s.frame_rate_hz);
  Scenario scenario(s, row);
  TrackerOptions o = OptionsFor(s);
  Tracker tracker(o);
  const Outcome out = RunTracker(scenario, tracker, true);
  const Evaluation e = Evaluate(scenario, o, out, c.images ? "LK flow" : "odometry");
  ExpectGood(e);
  // Every harvestable spear clear of the boundaries has exactly one harvest target.
  for (const SpearTruth& sp : row) {
    if (TrueDecision(o, sp.height_m) != Decision::kHarvest || BoundaryDistance(o, sp.height_m) <= 0.005) continue;
    int harvest = 0;
    for (const auto& t : out.targets) harvest += t.spear_id == sp.id && t.target.decision == Decision::kHarvest;
    EXPECT_EQ(harvest, 1) << "spear " << sp.id << " height " << sp.height_m;
  }
  // The integrated pose drifts as a random walk of the per-frame errors. The flow works on a 4 mm
  // working level (only that moves rigidly in a real fused image), so on this synthetic 1 mm grain
  // it is a little less precise than full-resolution LK was: measured 5.6 mm (1.5 m/s) and 3.2 mm
  // (2 m/s) over the run; odometry 7-9 mm.
  EXPECT_LT(out.max_pose_error_m, c.images ? 0.007 : 0.01);
  EXPECT_LT(out.cutter_time_error_max_s, 0.01);
  std::printf("max error of the expected time at the cutter: %.2f ms\n", out.cutter_time_error_max_s * 1e3);
}

INSTANTIATE_TEST_SUITE_P(Speeds, TrackerSpeedTest,
                         ::testing::Values(SpeedCase{1.5, false}, SpeedCase{2.0, false}, SpeedCase{1.5, true},
                                           SpeedCase{2.0, true}),
                         [](const auto& info) {
                           return std::string(info.param.images ? "Flow" : "Odometry") +
                                  (info.param.speed_m_s == 1.5 ? "1_5" : "2_0");
                         });

// Two spears 3 cm apart (side by side, one behind the other, diagonal), of different classes: each
// keeps its own track and gets its own target.
TEST(TrackerTest, TwoSpearsThreeCentimetresApartNeverSwapOrMerge) {
  const std::vector<Eigen::Vector2d> offsets = {{0, 0.03}, {0.03, 0}, {0.0212, 0.0212}};
  int trial = 0;
  for (const Eigen::Vector2d& d : offsets) {
    for (uint64_t seed = 1; seed <= 10; ++seed, ++trial) {
      const std::vector<SpearTruth> row = {{1, {0.8, 0.05}, 0.225}, {2, Eigen::Vector2d(0.8, 0.05) + d, 0.30}};
      ScenarioOptions s;
      s.seed = seed;
      s.speed_m_s = 2.0;
      s.base_sigma_m = 0.002;
      s.frames = 50;
      Scenario scenario(s, row);
      Tracker tracker(OptionsFor(s));
      const Outcome out = RunTracker(scenario, tracker);
      ASSERT_EQ(out.targets.size(), 2u) << "trial " << trial;
      std::set<int> ids;
      for (const auto& t : out.targets) {
        ids.insert(t.spear_id);
        EXPECT_EQ(t.target.decision, t.spear_id == 1 ? Decision::kHarvest : Decision::kDiscard) << "trial " << trial;
        EXPECT_LT(t.cut_error_rig_m, 0.004) << "trial " << trial;
      }
      EXPECT_EQ(ids, (std::set<int>{1, 2})) << "trial " << trial;
      for (const auto& [spear, tracks] : out.spear_tracks) EXPECT_EQ(tracks.size(), 1u) << "spear " << spear;
      for (const auto& [track, spears] : out.track_spears) EXPECT_EQ(spears.size(), 1u) << "track " << track;
    }
  }
}

TEST(TrackerTest, ASpearHiddenForThreeFramesKeepsItsTrack) {
  const std::vector<SpearTruth> row = {{1, {0.7, 0.0}, 0.23}};
  ScenarioOptions s;
  s.speed_m_s = 1.5;
  s.frames = 60;
  s.detection_probability = 1;
  s.clutter_per_frame = 0;
  s.height_sigma_m = 0.005;
  // In view from frame 8 (0.2 m at 27 mm per frame); confirmed after frame 10; hidden 11-13.
  s.hidden[1] = {11, 3};
  Scenario scenario(s, row);
  Tracker tracker(OptionsFor(s));
  const Outcome out = RunTracker(scenario, tracker);
  ASSERT_EQ(out.targets.size(), 1u);
  EXPECT_EQ(out.targets[0].target.decision, Decision::kHarvest);
  EXPECT_GT(out.targets[0].frame, 13) << "the decision should come after the gap for this test to mean anything";
  ASSERT_EQ(out.spear_tracks.at(1).size(), 1u);
}

TEST(TrackerTest, DroppedFramesAreBridged) {
  for (bool images : {false, true}) {
    ScenarioOptions s;
    s.seed = 21;
    s.speed_m_s = 2.0;
    s.ground_images = images;
    s.odometry = !images;
    const auto row = testing::RandomRow(s.seed, 20, 0.6, 0.04, 0.12, 0.3, 0.10, 0.35);
    s.frames = static_cast<int>((row.back().base_field.x() + 0.7) / s.speed_m_s * s.frame_rate_hz);
    s.dropped_frames = {20, 40, 41, 60};
    Scenario scenario(s, row);
    TrackerOptions o = OptionsFor(s);
    Tracker tracker(o);
    const Outcome out = RunTracker(scenario, tracker);
    const Evaluation e = Evaluate(scenario, o, out, images ? "dropped, LK" : "dropped, odometry");
    ExpectGood(e);
    EXPECT_LT(out.max_pose_error_m, 0.005);
  }
}

TEST(TrackerTest, FollowsAChangeOfSpeed) {
  for (bool images : {false, true}) {
    ScenarioOptions s;
    s.seed = 31;
    s.speed_m_s = 1.0;
    s.speed_after_m_s = 2.0;
    s.speed_change_at_s = 0.6;
    s.speed_ramp_s = 0.3;
    s.ground_images = images;
    s.odometry = !images;
    const auto row = testing::RandomRow(s.seed, 25, 0.6, 0.04, 0.12, 0.3, 0.10, 0.35);
    s.frames = static_cast<int>((0.6 * 1.0 + (row.back().base_field.x() + 0.7)) / 2.0 * s.frame_rate_hz) + 20;
    Scenario scenario(s, row);
    TrackerOptions o = OptionsFor(s);
    Tracker tracker(o);
    const Outcome out = RunTracker(scenario, tracker);
    const Evaluation e = Evaluate(scenario, o, out, images ? "speed change, LK" : "speed change, odometry");
    ExpectGood(e);
    EXPECT_LT(out.max_pose_error_m, 0.005);
  }
}

// A wheel that slips reads 15 % fast for 30 frames, with the ground images' flow beside it. The
// gate leaves the odometry out of those steps (and of the window's length after them) and of no
// other, and the rig's pose stays as close to the truth as without the slip; fused without the
// gate it drifts by millimetres.
TEST(TrackerTest, ASlippingWheelIsLeftOutOfTheSteps) {
  ScenarioOptions s;
  s.seed = 41;
  s.ground_images = true;
  s.odometry = true;
  s.frames = 90;
  Scenario scenario(s, testing::RandomRow(s.seed, 6, 0.6, 0.04, 0.12, 0.3, 0.10, 0.35));
  struct Run {
    double max_error_m = 0;
    int rejected_in_slip = 0, rejected_outside = 0;
  };
  auto run = [&](double gate_chi2, double slip) {
    TrackerOptions o = OptionsFor(s);
    o.ego_motion.set_odometry_gate_chi2(gate_chi2);
    Tracker tracker(o);
    const Pose3 T0 = scenario.TruePose(0);
    Run out;
    for (int k = 0; k < scenario.frames(); ++k) {
      testing::ScenarioFrame f = scenario.Frame(k);
      const bool slipping = k >= 40 && k < 70;
      if (slipping) f.input.odometry->velocity_rig_m_s *= slip;
      const StepResult r = tracker.Step(f.input);
      // The gate's window still holds slipping steps for 10 steps after the slip.
      const bool in_window = k >= 40 && k < 70 + static_cast<int>(o.ego_motion.odometry_gate_steps());
      if (r.ego_motion.odometry_rejected) ++(in_window ? out.rejected_in_slip : out.rejected_outside);
      const Pose3 truth = T0.inverse() * f.T_field_rig;
      out.max_error_m = std::max(out.max_error_m, (r.T_field_rig.translation() - truth.translation()).norm());
    }
    return out;
  };
  const Run steady = run(13.8, 1.0), gated = run(13.8, 1.15), fused = run(1e9, 1.15);
  EXPECT_EQ(steady.rejected_in_slip + steady.rejected_outside, 0);
  EXPECT_GE(gated.rejected_in_slip, 25) << "of 30 slipping frames and the 10 after";
  EXPECT_EQ(gated.rejected_outside, 0);
  EXPECT_LT(gated.max_error_m, steady.max_error_m + 0.001)
      << "gated " << gated.max_error_m << " m, without a slip " << steady.max_error_m << " m";
  EXPECT_EQ(fused.rejected_in_slip, 0);
  EXPECT_GT(fused.max_error_m, gated.max_error_m + 0.001) << "the guard: fused with the slipping wheel, the pose drifts";
}

TEST(TrackerTest, TargetsTooCloseForOneCutterAreReportedUnreachable) {
  // At 1.5 m/s a 0.3 s cycle needs 0.45 m between cuts: spear 2 comes 0.2 m after spear 1; spear 3
  // (left standing) needs no cut; spear 4 comes 0.6 m after spear 1.
  const std::vector<SpearTruth> row = {
      {1, {0.7, 0.0}, 0.23}, {2, {0.9, 0.1}, 0.30}, {3, {1.0, -0.1}, 0.15}, {4, {1.3, 0.0}, 0.22}};
  ScenarioOptions s;
  s.speed_m_s = 1.5;
  s.frames = 100;
  Scenario scenario(s, row);
  Tracker tracker(OptionsFor(s));
  const Outcome out = RunTracker(scenario, tracker);
  ASSERT_EQ(out.targets.size(), 4u);
  std::map<int, bool> reachable;
  for (const auto& t : out.targets) reachable[t.spear_id] = t.target.reachable;
  EXPECT_TRUE(reachable.at(1));
  EXPECT_FALSE(reachable.at(2));
  EXPECT_TRUE(reachable.at(3));
  EXPECT_TRUE(reachable.at(4));
}

TEST(TrackerTest, HeightNeverCertainIsDecidedAtTheEndOfTheViewAndFlagged) {
  const std::vector<SpearTruth> row = {{1, {0.7, 0.0}, 0.30}};
  ScenarioOptions s;
  s.speed_m_s = 2.0;
  s.frames = 60;
  s.height_sigma_m = 0.05;  // sigma 2 mm would need 600 frames
  s.clutter_per_frame = 0;
  Scenario scenario(s, row);
  TrackerOptions o = OptionsFor(s);
  o.tracking.set_decision_height_sigma_m(0.002);
  o.tracking.set_gate_chi2(16.3);
  Tracker tracker(o);
  const Outcome out = RunTracker(scenario, tracker);
  ASSERT_EQ(out.targets.size(), 1u);
  EXPECT_TRUE(out.targets[0].target.uncertain);
  EXPECT_LT(out.targets[0].target.cut_point_rig.x(), o.rig.view_x_min_m + o.tracking.exit_margin_m());
  EXPECT_GT(out.targets[0].target.stem_length_sigma_m, 0.005);
}

// A spear whose height fusion only ever bounded from below (every arm cut off by its tile) must
// not be decided on the mean of its bounds (the shortest arms pull it down), but on the largest.
TEST(TrackerTest, LowerBoundsOnTheHeightRaiseItsFloorOnly) {
  const std::vector<SpearTruth> row = {{1, {0.7, 0.0}, 0.28}};
  ScenarioOptions s;
  s.speed_m_s = 2.0;
  s.frames = 60;
  s.clutter_per_frame = 0;
  Scenario scenario(s, row);
  Tracker tracker(OptionsFor(s));
  std::vector<HarvestTarget> targets;
  double largest_bound = 0;
  for (int k = 0; k < scenario.frames(); ++k) {
    testing::ScenarioFrame f = scenario.Frame(k);
    for (Hypothesis& h : f.input.hypotheses) {
      h.stem_length_m = std::min(0.05 + 0.01 * (k % 25), 0.26);  // arms cut at varying lengths
      h.stem_length_variance_m2 = h.stem_length_m * h.stem_length_m;
      h.stem_length_is_lower_bound = true;
      largest_bound = std::max(largest_bound, h.stem_length_m);
    }
    const StepResult r = tracker.Step(f.input);
    targets.insert(targets.end(), r.targets.begin(), r.targets.end());
  }
  ASSERT_EQ(targets.size(), 1u);
  EXPECT_DOUBLE_EQ(largest_bound, 0.26);
  EXPECT_DOUBLE_EQ(targets[0].stem_length_m, 0.26);
  EXPECT_EQ(targets[0].decision, Decision::kDiscard);
  EXPECT_TRUE(targets[0].uncertain);
}

TEST(TrackerTest, ReplaysAreBitIdentical) {
  ScenarioOptions s;
  s.seed = 3;
  s.frames = 80;
  const auto row = testing::RandomRow(3, 10, 0.6, 0.04, 0.12, 0.3, 0.10, 0.35);
  Scenario scenario(s, row);
  std::vector<std::vector<double>> runs;
  for (int run = 0; run < 2; ++run) {
    Tracker tracker(OptionsFor(s));
    std::vector<double> values;
    for (int k = 0; k < scenario.frames(); ++k) {
      const StepResult r = tracker.Step(scenario.Frame(k).input);
      for (const Track& t : r.tracks) {
        values.insert(values.end(), {static_cast<double>(t.id), t.base_field.x(), t.base_field.y(), t.stem_length_m});
      }
    }
    runs.push_back(values);
  }
  EXPECT_GT(runs[0].size(), 100u);
  EXPECT_TRUE(runs[0] == runs[1]);
}

TEST(TrackerTest, RejectsBadInputsNamingTheProblem) {
  Tracker tracker(TrackerOptions{});
  StepInput in;
  in.stamp = 100;
  tracker.Step(in);
  try {
    tracker.Step(in);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("not after the previous"), std::string::npos) << e.what();
  }
  in.stamp = 200;
  in.hypotheses.resize(2);
  in.hypotheses[1].base_covariance_m2 << 1e-6, 0, 0, -1e-6;
  try {
    tracker.Step(in);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("hypothesis 1: base_covariance is not positive definite"), std::string::npos)
        << e.what();
  }
  in.hypotheses[1] = Hypothesis{};
  in.hypotheses[0].stem_length_m = std::nan("");
  EXPECT_THROW(tracker.Step(in), std::invalid_argument);
  // Nothing changed: the same stamp is still accepted.
  in.hypotheses[0].stem_length_m = 0.2;
  EXPECT_NO_THROW(tracker.Step(in));
}

TEST(TrackerTest, RejectsBadOptions) {
  TrackerOptions o;
  o.rig.harvest_max_m = 0.1;
  o.tracking.set_confirm_frames(0);
  o.tracking.set_birth_gate_chi2(10);  // under gate_chi2's 16.3
  o.ego_motion.set_window_px(16);
  try {
    Tracker tracker(o);
    FAIL();
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("rig: harvest_max_m must be greater than harvest_min_m"), std::string::npos) << what;
    EXPECT_NE(what.find("tracking: confirm_frames: must be >= 1, got 0"), std::string::npos) << what;
    EXPECT_NE(what.find("tracking: birth_gate_chi2: must be >= gate_chi2 (16.3), got 10"), std::string::npos) << what;
    EXPECT_NE(what.find("ego_motion: window_px: must be odd, got 16"), std::string::npos) << what;
  }
}

}  // namespace
}  // namespace asparagus::tracker
