// A whole simulated sequence from a preset and a seed: rig, scene, motion and rendering options.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/config/rig.pb.h"
#include "sim/board.h"
#include "sim/motion.h"
#include "sim/render.h"
#include "sim/rig.h"
#include "sim/scene.h"

namespace asparagus::sim {

struct SimOptions {
  std::string preset = "farm";
  uint64_t seed = 1;
  RigOptions rig;
  SceneOptions scene;
  MotionOptions motion;
  RenderOptions render;
  int64_t num_frames = 110;  // 2 s at 55 Hz
  // Calibration-board sequence: the rig stands still, render.board is drawn at a new pose in
  // every frame (BoardPoses).
  bool board_sequence = false;

  std::string Problems() const;  // empty when usable
};

// The options of a named preset (sim::PresetNames): "lab" (sparse, clean, no daylight), "farm"
// (dense, cluttered, wet patches, mild daylight leak, bumps), "calib" (static rig, chessboard
// poses, bare soil). Callers then change what they need. Throws std::invalid_argument for an
// unknown preset.
SimOptions PresetOptions(const std::string& preset);

struct Simulation {
  SimOptions options;
  config::Rig rig;  // nominal (true until a knock) calibration
  Scene scene;      // covers the bed the rig passes over
  std::vector<FrameState> frames;
};

// Rig from options.rig, frames from options.motion, and a scene whose x range is widened to the
// bed under the whole run (1.5 m beyond each end). Throws std::invalid_argument naming problems.
Simulation MakeSimulation(const SimOptions& options);

}  // namespace asparagus::sim
