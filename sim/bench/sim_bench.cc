// Rendering speed of the simulator: one trigger instant of the default 3-camera rig on the farm
// preset, single-threaded (so the rate is per core). items_per_second = camera frames per second.
#include <benchmark/benchmark.h>

#include <memory>

#include "sim/sequence.h"

namespace asparagus::sim {
namespace {

void BM_RenderRig(benchmark::State& state) {
  SimOptions o = PresetOptions(state.range(2) ? "farm" : "lab");
  o.rig.width_px = static_cast<int>(state.range(0));
  o.rig.height_px = static_cast<int>(state.range(1));
  o.num_frames = 200;
  o.render.threads = 1;
  const Simulation sim = MakeSimulation(o);
  const Renderer renderer(sim.scene, sim.rig, o.render);
  size_t frame = 0;
  for (auto _ : state) {
    for (int c = 0; c < sim.rig.camera_size(); ++c) {
      CameraImage image = renderer.Render(sim.frames[frame], c);
      benchmark::DoNotOptimize(image.raw.data);
    }
    frame = (frame + 7) % sim.frames.size();
  }
  state.SetItemsProcessed(state.iterations() * sim.rig.camera_size());
  state.counters["rig_frames_per_s_per_core"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

BENCHMARK(BM_RenderRig)->Args({2048, 1536, 1})->Args({2048, 1536, 0})->Args({640, 480, 1})
    ->Unit(benchmark::kMillisecond)->MinTime(5)->UseRealTime();

}  // namespace
}  // namespace asparagus::sim

BENCHMARK_MAIN();
