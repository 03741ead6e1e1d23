// Ego-motion on the simulated bed (issue 6): sim renders 3 cameras at 640x480 (the main job's
// smallest size), camera_node's pipeline maps and warps, fusion sums the tiles into the fused
// ground image (harness/sim_run.h), and FlowEgoMotion's motion between successive fused
// images is compared with the simulator's true rig motion. Bounds: the figures measured with
// tracker_ego_motion_eval (tracker_node/README.md), with a margin for these short runs.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "common/config.h"
#include "common/rig.h"
#include "fusion_node/fusion_node_config.pb.h"
#include "harness/sim_run.h"
#include "tracker_node/ego_motion.h"

namespace asparagus::tracker {
namespace {

const config::LearnedModel& Model() {
  static const auto model =
      LoadConfig<config::LearnedModel>(ASPARAGUS_SOURCE_DIR "/camera_node/models/learned_sim.pbtxt");
  return model;
}

harness::SimRun Render(const char* preset, double speed_mps, int frames) {
  harness::SimRunOptions o;
  o.preset = preset;
  o.seed = 3;
  o.width_px = 640;
  o.height_px = 480;
  o.num_frames = frames;
  o.speed_mps = speed_mps;
  o.model = &Model();
  const auto fusion_config =
      LoadConfig<config::FusionNodeConfig>(ASPARAGUS_SOURCE_DIR "/deploy/config/fusion_node.pbtxt");
  o.hypotheses = fusion::ToHypothesisOptions(fusion_config.hypotheses());
  o.hypotheses.fused_image = true;
  return harness::RunSimulation(o);
}

double Quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5))];
}

struct Errors {
  int pairs = 0, failed = 0, phase_seeded = 0;
  std::vector<double> error_m, mahalanobis;
};

// Flow over every `step`-th fused image of the run (step 2: each second frame dropped), seeded with
// the true motion of the previous pair (as the tracker's low-passed speed does) or, when not
// `seeded`, with zero.
Errors Measure(const harness::SimRun& run, const char* name, bool seeded = true, size_t step = 1) {
  const GroundGrid grid = ToGroundGrid(run.simulation.rig.ground_region());
  FlowEgoMotion flow{config::EgoMotionConfig{}};
  Errors e;
  const sim::FrameState* previous = nullptr;
  Eigen::Vector2d seed = Eigen::Vector2d::Zero();
  for (size_t k = 0; k < run.frames.size(); k += step) {
    const harness::SimFrame& frame = run.frames[k];
    const sim::FrameState& state = run.simulation.frames[static_cast<size_t>(frame.index)];
    const Eigen::Vector2d truth =
        previous ? Eigen::Vector2d((previous->T_field_rig.inverse() * state.T_field_rig).translation().head<2>())
                 : Eigen::Vector2d::Zero();
    const FlowResult r = flow.Update({frame.result.fused_image, grid}, seed);
    if (previous) {
      ++e.pairs;
      if (!r.ok) {
        ++e.failed;
        std::printf("[%s] frame %lld: %s\n", name, static_cast<long long>(frame.index), r.failure.c_str());
      } else {
        e.phase_seeded += r.used_phase_correlation;
        const Eigen::Vector2d d = r.motion.translation_m - truth;
        e.error_m.push_back(d.norm());
        e.mahalanobis.push_back(std::sqrt(d.dot(r.motion.covariance_m2.inverse() * d)));
      }
      if (seeded) seed = truth;
    }
    previous = &state;
  }
  std::printf("[%s] %d pairs, %d failed, %d seeded by phase correlation; error median %.3f mm, p95 %.3f mm, max %.3f mm; error/sigma median %.2f, "
              "p95 %.2f\n",
              name, e.pairs, e.failed, e.phase_seeded, Quantile(e.error_m, 0.5) * 1e3, Quantile(e.error_m, 0.95) * 1e3,
              Quantile(e.error_m, 1.0) * 1e3, Quantile(e.mahalanobis, 0.5), Quantile(e.mahalanobis, 0.95));
  return e;
}

// Measured over 40 frames per case at 640x480 (tracker_node/README.md): median 0.35-0.50 mm, p95
// 0.67-1.14 mm, max 1.5 mm; error/sigma median 1.2-1.3 (a 2-D Gaussian's is 1.18: the covariance
// is honest). These runs (seed 3, 9 pairs): lab 0.36 / max 0.64 mm, farm 0.44 / 0.58 mm, no seed
// 0.36 / 0.67 mm, dropped frame 0.58 / 1.04 mm.
void ExpectAccurate(const Errors& e, double median_m, double max_m) {
  EXPECT_EQ(e.failed, 0);
  EXPECT_LT(Quantile(e.error_m, 0.5), median_m);
  EXPECT_LT(Quantile(e.error_m, 1.0), max_m);
  // Neither overconfident (the tracker would reject true hypotheses) nor uselessly wide.
  EXPECT_GT(Quantile(e.mahalanobis, 0.5), 0.6);
  EXPECT_LT(Quantile(e.mahalanobis, 0.5), 1.8);
  EXPECT_LT(Quantile(e.mahalanobis, 1.0), 4.0);
}

// One render per preset for all tests (ctest runs each test in its own process, so each renders
// what it uses: ~5 s of CPU).
const harness::SimRun& Lab() {
  static const harness::SimRun run = Render("lab", 1.5, 10);
  return run;
}
const harness::SimRun& Farm() {
  static const harness::SimRun run = Render("farm", 2.0, 10);
  return run;
}

TEST(EgoMotionSim, LabAtOnePointFiveMetresPerSecond) {
  ExpectAccurate(Measure(Lab(), "lab 1.5 m/s"), 0.0006, 0.0012);
}

TEST(EgoMotionSim, FarmAtTwoMetresPerSecondAmongManySpears) {
  ExpectAccurate(Measure(Farm(), "farm 2.0 m/s"), 0.0007, 0.0015);
}

// No speed known (the first frames of a run without odometry): seeded with zero while the rig
// moves 27 mm per frame; LK's pyramid or the phase correlation finds it.
TEST(EgoMotionSim, FindsTheMotionWithoutASeed) {
  ExpectAccurate(Measure(Lab(), "lab 1.5 m/s, no seed", false), 0.0006, 0.0012);
}

// Every second frame dropped at 2 m/s: 73 mm between the images.
TEST(EgoMotionSim, FollowsADroppedFrame) {
  ExpectAccurate(Measure(Farm(), "farm 2.0 m/s, every 2nd frame", true, 2), 0.0009, 0.0018);
}

// Ground covered by spear evidence everywhere (what a wall of fern would give): no usable patch,
// a clear failure, and the tracker falls back to odometry or prediction.
TEST(EgoMotionSim, FailsClearlyWhenSpearsCoverTheGround) {
  const GroundGrid grid = ToGroundGrid(Lab().simulation.rig.ground_region());
  FlowEgoMotion flow{config::EgoMotionConfig{}};
  for (size_t k = 0; k < 3; ++k) {
    cv::Mat covered = Lab().frames[k].result.fused_image.clone();
    covered.setTo(240);
    const FlowResult r = flow.Update({covered, grid}, Eigen::Vector2d(0.027, 0));
    EXPECT_FALSE(r.ok);
    EXPECT_FALSE(r.failure.empty());
  }
}

}  // namespace
}  // namespace asparagus::tracker
