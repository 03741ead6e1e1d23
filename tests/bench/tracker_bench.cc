// Issue 6 speed targets: one tracker step with 50 live tracks and 30 hypotheses (median <= 0.5 ms)
// and LK ego-motion on a 1000x800 fused ground image (median <= 2 ms).
// Run: build/tracker_node/tracker_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only
#include <benchmark/benchmark.h>

#include <opencv2/imgproc.hpp>

#include <filesystem>
#include <unistd.h>

#include "tracker_node/ego_motion.h"
#include "tracker_node/node/checkpoint_file.h"
#include "tracker_node/tracker_checkpoint.pb.h"
#include "tracker_node/test/scenario.h"
#include "tracker_node/tracker.h"

namespace asparagus::tracker {
namespace {

// A tracker holding 50 live tracks (a dense bed: spears 1.8 cm apart along the row), fed one of
// 30 hypotheses' frames per iteration; the rig moves back and forth by a frame so the set of
// tracks stays the same.
void BM_TrackerStep(benchmark::State& state) {
  testing::ScenarioOptions s;
  s.speed_m_s = 1.5;
  s.frames = 200;
  s.clutter_per_frame = 0;
  s.detection_probability = 1;
  std::vector<testing::SpearTruth> spears;
  // 50 spears inside the view at frame 0: x in [-0.45, 0.45], two lines of 25.
  for (int i = 0; i < 50; ++i) {
    spears.push_back({i + 1, Eigen::Vector2d(-0.45 + 0.036 * (i / 2), i % 2 ? 0.15 : -0.15), 0.15 + 0.004 * i});
  }
  testing::Scenario scenario(s, spears);
  TrackerOptions o;
  // Keep every track undecided and alive: the 20 unseen ones miss every step, so no run may
  // exceed max_missed_* (BENCHMARK(...)->Iterations below).
  o.tracking.set_max_missed_confirmed(1000);
  o.tracking.set_max_missed_tentative(1000);
  o.tracking.set_decision_height_sigma_m(1e-9);
  o.tracking.set_exit_margin_m(0);
  o.rig.view_x_min_m = -10;
  o.tracking.set_max_position_sigma_m(1);
  Tracker tracker(o);
  StepInput in = scenario.Frame(0).input;
  in.odometry.reset();
  for (int k = 0; k < 5; ++k) {
    tracker.Step(in);
    in.stamp += 18'181'818;
  }
  // 30 of the 50 seen per step; nothing moves (zero odometry), so the step's work stays the same.
  in.hypotheses.resize(30);
  Odometry still;
  still.velocity_rig_m_s.setZero();
  in.odometry = still;
  size_t live = 0;
  for (auto _ : state) {
    const StepResult r = tracker.Step(in);
    live = r.tracks.size();
    benchmark::DoNotOptimize(r);
    in.stamp += 18'181'818;
  }
  state.counters["tracks"] = static_cast<double>(live);
  state.counters["hypotheses"] = static_cast<double>(in.hypotheses.size());
}
BENCHMARK(BM_TrackerStep)->Unit(benchmark::kMillisecond)->Iterations(900);

void BM_EgoMotion(benchmark::State& state) {
  const int w = 1000, h = 800;
  const cv::Mat soil = testing::SoilTexture(5, w + 400, h + 100);
  GroundGrid grid;
  grid.width_px = w;
  grid.height_px = h;
  // Alternate two frames 36 mm apart (2 m/s at 55 Hz), with spear arms drawn on both.
  std::vector<GroundImage> frames;
  for (int i = 0; i < 2; ++i) {
    cv::Mat image = soil(cv::Rect(36 * i, 0, w, h)).clone();
    for (int s = 0; s < 10; ++s) {
      const cv::Point p(100 + 80 * s, 200 + 40 * (s % 5));
      cv::line(image, p, p + cv::Point(0, 250), cv::Scalar(240), 7);
    }
    frames.push_back({image, grid});
  }
  FlowEgoMotion flow(config::EgoMotionConfig{});
  flow.Update(frames[0], Eigen::Vector2d::Zero());
  int i = 1, inliers = 0;
  for (auto _ : state) {
    const Eigen::Vector2d predicted(i % 2 ? 0.036 : -0.036, 0);
    const FlowResult r = flow.Update(frames[i % 2], predicted);
    if (!r.ok) state.SkipWithError(r.failure.c_str());
    inliers = r.inliers;
    ++i;
  }
  state.counters["inliers"] = inliers;
}
BENCHMARK(BM_EgoMotion)->Unit(benchmark::kMillisecond);

// tracker_node's checkpoint after a step (issue 34): the state of a tracker that has stepped on 1 mm
// ground images (1000x800, the rig's region), saved and serialized, then also written to a file
// in `folder` (temp file and rename) as the node does after every instant.
Tracker SteppedOnImages() {
  testing::ScenarioOptions s;
  s.ground_images = true;
  s.frames = 12;
  testing::Scenario scenario(s, testing::RandomRow(3, 30, 0.0, 0.02, 0.04, 0.3, 0.12, 0.34));
  TrackerOptions o;
  Tracker tracker(o);
  for (int k = 0; k < s.frames; ++k) tracker.Step(scenario.Frame(k).input);
  return tracker;
}

void BM_CheckpointSave(benchmark::State& state) {
  const Tracker tracker = SteppedOnImages();
  std::string bytes;
  for (auto _ : state) {
    const proto::TrackerState saved = tracker.Save();
    saved.SerializeToString(&bytes);
    benchmark::DoNotOptimize(bytes.data());
  }
  state.counters["bytes"] = static_cast<double>(bytes.size());
  state.counters["tracks"] = tracker.Save().tracks_size();
}
BENCHMARK(BM_CheckpointSave)->Unit(benchmark::kMillisecond);

void BM_CheckpointWrite(benchmark::State& state, const char* folder) {
  const Tracker tracker = SteppedOnImages();
  const std::string path = std::string(folder) + "/tracker_bench_" + std::to_string(::getpid()) + ".checkpoint";
  std::string buffer;
  for (auto _ : state) {
    proto::NodeCheckpoint checkpoint;
    checkpoint.set_format(kCheckpointFormat);
    *checkpoint.mutable_tracker() = tracker.Save();
    const std::string problem = WriteCheckpoint(path, checkpoint, &buffer);
    if (!problem.empty()) state.SkipWithError(problem.c_str());
  }
  std::filesystem::remove(path);
}
BENCHMARK_CAPTURE(BM_CheckpointWrite, tmp, "/tmp")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_CheckpointWrite, dev_shm, "/dev/shm")->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace asparagus::tracker

BENCHMARK_MAIN();
