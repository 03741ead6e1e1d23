#include "sim/sequence.h"

#include <algorithm>
#include <stdexcept>

namespace asparagus::sim {

std::string SimOptions::Problems() const {
  std::string out = rig.Problems() + scene.Problems() + motion.Problems(rig.num_cameras) + render.Problems();
  if (num_frames < 1) out += "num_frames must be >= 1\n";
  if (board_sequence && !render.board) out += "a board sequence needs render.board\n";
  return out;
}

SimOptions PresetOptions(const std::string& preset) {
  SimOptions o;
  o.preset = preset;
  o.scene = ScenePreset(preset);  // throws for unknown presets
  if (preset == "farm") {
    o.render.lighting.daylight_leak = 0.25;
    o.motion.bumps = true;
  } else if (preset == "calib") {
    o.motion.speed_mps = 0;
    o.board_sequence = true;
    o.render.board = Board{};
    o.num_frames = 30;
  }
  return o;
}

Simulation MakeSimulation(const SimOptions& options) {
  const std::string problems = options.Problems();
  if (!problems.empty()) throw std::invalid_argument("sim::MakeSimulation: " + problems);
  Simulation sim;
  sim.options = options;
  sim.rig = DefaultRig(options.rig);
  sim.frames = MakeFrames(sim.rig, options.motion, options.num_frames, options.seed);
  if (options.board_sequence) {
    const std::vector<Pose3> boards = BoardPoses(sim.rig, *options.render.board, static_cast<int>(sim.frames.size()), options.seed);
    for (size_t i = 0; i < sim.frames.size(); ++i) sim.frames[i].T_rig_board = boards[i];
  }
  SceneOptions scene = options.scene;
  scene.harvest_min_m = options.rig.harvest_min_m;
  scene.harvest_max_m = options.rig.harvest_max_m;
  double x0 = sim.frames.front().T_field_rig.translation().x(), x1 = x0;
  for (const FrameState& f : sim.frames) {
    x0 = std::min(x0, f.T_field_rig.translation().x());
    x1 = std::max(x1, f.T_field_rig.translation().x());
  }
  if (!options.board_sequence) {
    scene.x_min_m = std::min(scene.x_min_m, x0 - 1.5);
    scene.x_max_m = std::max(scene.x_max_m, x1 + 1.5);
  }
  sim.scene = GenerateScene(scene, options.seed);
  sim.options.scene = scene;
  return sim;
}

}  // namespace asparagus::sim
