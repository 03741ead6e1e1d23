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
  if (preset == "farm" || preset.rfind("field", 0) == 0) {
    o.render.lighting.daylight_leak = 0.25;
    o.motion.bumps = true;
  }
  LightingOptions& light = o.render.lighting;
  SensorOptions& sensor = o.render.sensor;
  if (preset == "field_warm") {  // warm lamps, under-exposed
    light.colour_temperature_k = 3000;
    sensor.exposure = 0.45;
  } else if (preset == "field_cold") {  // cold lamps, a strong daylight leak, over-exposed
    light.colour_temperature_k = 7500;
    light.daylight_leak = 1.0;
    sensor.exposure = 1.7;
  } else if (preset == "field_sun") {  // sunlit bands (and clods), under neutral lamps
    light.sun = 2.5;
  } else if (preset == "field_srgb") {  // a photo camera: demosaiced sRGB, another white point
    light.colour_temperature_k = 4000;
    sensor.encoding = SensorOptions::Encoding::kSrgb;
    o.rig.pixel_format = config::RGB8;
  } else if (preset == "field_jpeg") {  // sRGB JPEG at quality 70, daylight white point
    light.colour_temperature_k = 6500;
    sensor.encoding = SensorOptions::Encoding::kSrgb;
    sensor.jpeg_quality = 70;
    o.rig.pixel_format = config::RGB8;
  }
  if (preset == "calib") {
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
  if (options.render.sensor.encoding == SensorOptions::Encoding::kSrgb) {
    for (config::Camera& c : *sim.rig.mutable_camera()) c.set_encoding(config::SRGB);
  }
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
