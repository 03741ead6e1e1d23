// The shared simulation harness: every camera's frames rendered (sim/), turned into ground tiles by
// the real camera library (camera::CameraPipeline), grouped by fusion::TileSynchroniser, fused by
// fusion::HypothesisFinder, and the hypotheses matched to the simulator's ground truth. Below the
// nodes' tests and tools (fusion, tracker, recording), above the node libraries. Nothing here reads
// files or the clock.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "camera_node/camera_node_config.pb.h"
#include "camera_node/learned_model.pb.h"
#include "fusion_node/hypotheses.h"
#include "sim/scene.h"
#include "sim/sequence.h"

namespace asparagus::harness {

using fusion::FusionResult;
using fusion::Hypothesis;
using fusion::HypothesisOptions;

struct SimRunOptions {
  std::string preset = "lab";
  uint64_t seed = 1;
  // Camera image size (the simulator fits the focal length to it) and sequence length.
  int width_px = 1024;
  int height_px = 768;
  // Cameras of the simulator's default rig (sim::RigOptions::num_cameras).
  int num_cameras = 3;
  int num_frames = 12;
  // Renders every `frame_stride`-th trigger instant only (more bed, fewer renders).
  int frame_stride = 1;
  double speed_mps = 1.5;
  // camera_node's map: the default (LEARNED) needs `model`.
  config::MapMethod method = config::LEARNED;
  const config::LearnedModel* model = nullptr;
  // Replaces camera_node's map by the renderer's label image: 255 on every spear (upright,
  // leaning, lying), 0 elsewhere, binned like the map. What fusion reaches with a perfect map.
  bool label_maps = false;
  HypothesisOptions hypotheses;
  // Cameras (rig order) whose tiles are withheld: the synchroniser fuses degraded.
  std::vector<int> withheld_cameras;
  // Replaces the preset's scene objects (ids are renumbered 1..n), e.g. a built clump.
  std::optional<std::vector<sim::Object>> objects;
  // Camera poses (by camera id) camera_node warps with instead of the rig's true ones, e.g. an
  // online calibration; the truth the figures are scored against stays the simulator's.
  std::map<std::string, Pose3> warp_T_rig_cam;
  int render_threads = 2;
  // The tiles of an earlier run with the same options (SimRun::tiles): rendering and mapping are
  // skipped, the rest runs as usual. Must hold one entry per rendered instant.
  const std::vector<std::vector<GroundTile>>* tiles = nullptr;
};

// One scene object at one instant, rig frame (bumps tilt the rig: z of the base may differ from 0).
struct ObjectView {
  const sim::Object* object = nullptr;
  Eigen::Vector3d base_rig = Eigen::Vector3d::Zero();
  Eigen::Vector3d tip_rig = Eigen::Vector3d::Zero();
  // Per camera (rig order): the base projects inside the image and the camera's tile reached
  // fusion; and the whole object (tip too) projects inside the ground region from that camera.
  std::vector<bool> base_seen;
  int cameras_seeing = 0;
  bool arms_inside_region = false;
};

struct SimFrame {
  int64_t index = 0;
  FusionResult result;
  // Objects whose base is inside the ground region.
  std::vector<ObjectView> objects;
};

struct SimRun {
  sim::Simulation simulation;
  // Rendered instants and their tiles (rig order; empty probability: dropped by the camera).
  std::vector<const sim::FrameState*> rendered;
  std::vector<std::vector<GroundTile>> tiles;
  std::vector<CameraModel> models;
  // Fused frames (FuseRun).
  std::vector<SimFrame> frames;
  int tile_threshold = 0;  // the tiles' working threshold, which segmentation used
  uint64_t degraded_instants = 0;
};

// Renders, maps, warps, synchronises and fuses. Throws std::invalid_argument for unusable options.
SimRun RunSimulation(const SimRunOptions& options);
// Fuses the run's tiles again (replacing run.frames): other hypothesis options, other cameras
// withheld.
void FuseRun(SimRun& run, const HypothesisOptions& hypotheses, const std::vector<int>& withheld_cameras);

// What the "Done when" measures, over every frame of a run.
struct Figures {
  // Upright spears seen by >= 2 cameras: object-frames, and those with a hypothesis whose base is
  // within 2 mm (and within 5 mm) of the true base.
  int upright_cases = 0;
  int upright_within_2mm = 0;
  int upright_within_5mm = 0;
  // Of those, the ones with another standing spear's base closer than kCloseSpearM (closer than
  // the clumps): one camera's arms of the two merge, side by side or end to end.
  int upright_close_cases = 0;
  int upright_close_within_2mm = 0;
  // Base error of the nearest hypothesis within 5 mm, RMSE.
  double upright_base_rmse_m = 0;
  // Height error (hypothesis height - true apex height) of the upright spears found within 5 mm
  // whose arms all lie inside the region, RMSE, and how many.
  double height_rmse_m = 0;
  int height_cases = 0;
  // Leaning spears seen by >= 2 cameras: found within 2 / 5 mm, and the error of the stem length.
  int leaning_cases = 0;
  int leaning_within_2mm = 0;
  int leaning_within_5mm = 0;
  double stem_length_rmse_m = 0;
  int stem_length_cases = 0;
  // Of the upright and leaning ones, the spears of a clump (the simulator's clump_id: 2-4 spears
  // within 2.5 cm of a centre, leaning 2-15 deg outward): found within 2 / 5 mm.
  int clump_cases = 0;
  int clump_within_2mm = 0;
  int clump_within_5mm = 0;
  // Lying spears, weeds and fern stalks in the region: object-frames, and those with a
  // hypothesis on them (within 2 cm of their body) that no standing spear explains (none within
  // 1 cm of the hypothesis).
  int clutter_cases = 0;
  int clutter_with_hypothesis = 0;
  // Hypotheses farther than 1 cm from every standing spear's base, and all hypotheses.
  int false_hypotheses = 0;
  int hypotheses = 0;

  double UprightRate() const { return upright_cases ? double(upright_within_2mm) / upright_cases : 0; }
  double ClutterRate() const { return clutter_cases ? double(clutter_with_hypothesis) / clutter_cases : 0; }
  std::string Summary() const;
};

// The clump spacing: spears closer than this are counted apart in Figures.
inline constexpr double kCloseSpearM = 0.04;

// Which standing spears count: at least this tall (the simulator's stems are pale in their lowest
// 4.5 cm, so the map cannot see the shortest ones; they are left to grow anyway), with the base
// at least this far inside the ground region's edge (arms leaving the region are short lines).
struct EvaluateOptions {
  double min_height_m = 0;
  double edge_margin_m = 0;
};
// The figures as the tests and tools quote them ("core").
inline constexpr EvaluateOptions kCore{0.08, 0.03};

Figures Evaluate(const SimRun& run, const EvaluateOptions& options = {});
// Whether a standing spear's view counts in Evaluate's upright / leaning figures.
bool Counted(const SimRun& run, const ObjectView& view, const EvaluateOptions& options);
// An upright or a leaning spear (the others are clutter: lying spears, weeds, fern stalks).
bool Standing(sim::ObjectKind kind);
// Whether Evaluate counts `h` as a hypothesis on the clutter object of `view`: within 2 cm of its
// body, and no standing spear's base within 1 cm of `h` to explain it.
bool OnClutter(const SimFrame& frame, const ObjectView& view, const Hypothesis& h);
// The figures of several runs as one: counts summed, each RMSE over all its cases.
Figures Pool(const std::vector<Figures>& runs);

// Clump test: the number of hypotheses within `radius_m` of the centre of a clump's bases, per
// frame in which every spear of the clump is seen by >= 2 cameras.
std::vector<int> HypothesesAtClump(const SimRun& run, uint32_t clump_id, double radius_m);

}  // namespace asparagus::harness
