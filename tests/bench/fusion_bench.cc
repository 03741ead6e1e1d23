// One fusion step (issue 5 target: median <= 2 ms on one core): 3 tiles of 1000 x 800 (the
// default rig's 1.0 m x 0.8 m at 1 mm; margin/1: 1200 x 1000, the region and the deploy rig's
// 0.1 m tile margin) with 20 upright spears in view, rendered from exact ray geometry
// (fusion_node/test/ray_scene.h).
#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>

#include <random>

#include "common/config.h"
#include "fusion_node/hypotheses.h"
#include "fusion_node/test/ray_scene.h"
#include "fusion_node/tile_sync.h"

namespace asparagus::fusion {
namespace {

// The deploy rig's tiles reach 0.1 m beyond the region on every side (rig.pbtxt tile_margin_m):
// 1200 x 1000.
GroundGrid Tiles(bool margin) { return testing::DefaultRegion().Grown(margin ? 100 : 0); }

Instant Scene(bool margin) {
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> x(-0.35, 0.35), y(-0.2, 0.25), h(0.08, 0.3), r(0.004, 0.009);
  std::vector<testing::Stem> stems;
  while (stems.size() < 20) {
    const Eigen::Vector2d b(x(rng), y(rng));
    bool far = true;
    for (const auto& s : stems) far = far && (s.base.head<2>() - b).norm() >= 0.08;
    if (far) stems.push_back(testing::UprightSpear(b, h(rng), r(rng)));
  }
  return testing::RenderInstant(testing::ArcCameras(), stems, Tiles(margin), 0);
}

void BM_FusionStep(benchmark::State& state) {
  cv::setNumThreads(1);
  Instant instant = Scene(state.range(2) != 0);
  // deployed/1: the hypotheses block of deploy/config/fusion_node.pbtxt (window lines, tip walk,
  // near-end and pair gates on); 0: the library's defaults.
  HypothesisOptions options =
      state.range(3) != 0
          ? ToHypothesisOptions(
                LoadConfig<config::FusionNodeConfig>(ASPARAGUS_SOURCE_DIR "/deploy/config/fusion_node.pbtxt").hypotheses())
          : HypothesisOptions();
  options.fused_image = state.range(0) != 0;
  // A camera's tile comes with its footprint, span by span: here every pixel, as the ray scene
  // sees the whole region, so the cost is that of reading it.
  if (state.range(1) != 0) {
    for (GroundTile& t : instant.tiles) {
      for (int v = 0; v < t.grid.height_px; ++v) {
        t.footprint.spans.push_back({static_cast<uint16_t>(v), 0, static_cast<uint16_t>(t.grid.width_px)});
      }
    }
  }
  // cold/1: the step reads tiles it has not read for 11 steps (12 copies, 43 MB with the margin),
  // as a node's tiles arrive fresh each instant; 0: the same tiles, warm in the caches.
  std::vector<Instant> copies(state.range(4) != 0 ? 12 : 1, instant);
  for (Instant& copy : copies) {
    for (GroundTile& t : copy.tiles) t.probability = t.probability.clone();
  }
  HypothesisFinder finder(options, testing::DefaultRegion());
  size_t found = 0, step = 0;
  for (auto _ : state) {
    FusionResult r = finder.Find(copies[step++ % copies.size()]);
    found = r.hypotheses.size();
    benchmark::DoNotOptimize(r);
  }
  state.counters["hypotheses"] = static_cast<double>(found);
}
BENCHMARK(BM_FusionStep)
    ->Args({0, 0, 0, 0, 0})
    ->Args({0, 1, 0, 0, 0})
    ->Args({1, 0, 0, 0, 0})
    ->Args({1, 1, 0, 0, 0})
    ->Args({1, 1, 1, 0, 0})
    ->Args({1, 1, 1, 1, 0})
    ->Args({1, 1, 1, 1, 1})
    ->ArgNames({"fused_image", "footprint", "margin", "deployed", "cold"})
    ->Unit(benchmark::kMillisecond);

// Synchronisation of the three tiles of one instant (copies of the tile headers, not pixels).
void BM_SyncInstant(benchmark::State& state) {
  const Instant instant = Scene(false);
  SyncOptions o;
  o.camera_ids = {"cam0", "cam1", "cam2"};
  o.region = testing::DefaultRegion();
  TileSynchroniser sync(o);
  TimeNs stamp = 0;
  for (auto _ : state) {
    stamp += 18'000'000;
    for (GroundTile t : instant.tiles) {
      t.trigger_stamp_ns = stamp;
      benchmark::DoNotOptimize(sync.Add(std::move(t), stamp));
    }
  }
}
BENCHMARK(BM_SyncInstant);

}  // namespace
}  // namespace asparagus::fusion

BENCHMARK_MAIN();
