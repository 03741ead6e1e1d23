// Evaluation of harvest targets against the simulator's ground truth (issue 9): per class
// precision, recall and confusion matrix, base / cut-point / stem-length errors, decision delay,
// false targets, and every object that crossed the view. Pure: the monitor and the tests feed it
// what they received. The result is the Evaluation message (evaluation.proto), written as JSON.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "common/config/rig.pb.h"
#include "common/geometry.h"
#include "deploy/eval/evaluation.pb.h"
#include "sim/sim.pb.h"

namespace asparagus::eval {

// One received HarvestTarget, with the dataset frame of the instant that decided it.
struct Target {
  uint64_t track_id = 0;
  int decision = 0;  // HarvestTarget_Constants: 1 harvest, 2 discard, 3 leave
  Eigen::Vector3d cut_point_rig = Eigen::Vector3d::Zero();
  double stem_length_m = 0;
  int64_t frame_index = 0;
  bool uncertain = false;
  bool reachable = true;
};

struct Options {
  GroundGrid region;             // the rig's ground region
  double cut_height_m = 0.02;
  double harvest_min_m = 0.20;
  double harvest_max_m = 0.25;
  double match_radius_m = 0.015;  // a target farther than this from every base matches none
  double boundary_margin_m = 0.005;  // "more than 5 mm from a boundary"
  double view_margin_m = 0.03;    // a spear counts as expected when it crossed the region this far inside
  // The cameras' positions (rig frame) and how far the tiles reach beyond the region, for the error
  // budget's "arm cut by the edge of sight"; no cameras: each arm is taken to end at its tip's
  // own position (a camera far above).
  std::vector<Eigen::Vector3d> camera_positions_rig;
  double tile_margin_m = 0;
};

// The options of a run on `rig` (its ground region and tile margin, cameras, cutter and harvest window).
Options RunOptions(const config::Rig& rig);

// Whether the object's true length is more than the margin from both limits of the harvest window.
bool FarFromBoundary(const sim::truth::Object& o, const Options& options);

// The object whose base is horizontally nearest `point_field` and nearer than `radius_m`, as an
// index into truth.object(); -1 when none. `distance_m` (optional) receives the distance.
int NearestBase(const sim::truth::Truth& truth, const Eigen::Vector3d& point_field, double radius_m,
                double* distance_m = nullptr);

// `first_frame`..`last_frame`: the dataset frames the system processed. Throws
// std::invalid_argument when the truth lacks a frame a target names.
Evaluation Evaluate(const sim::truth::Truth& truth, const std::vector<Target>& targets, const Options& options,
                    int64_t first_frame, int64_t last_frame);

// The confusion matrix and the figures, as the run's summary prints them.
std::string Table(const Evaluation& e);
// evaluation.json: protobuf's JSON of the message, every field printed, fixed field order.
std::string ToJson(const Evaluation& e);
// Reads an evaluation.json; throws std::runtime_error naming the file and the problem.
Evaluation ReadEvaluation(const std::string& path);
// Empty for a run whose figures cover its whole bed; otherwise why not (a lockstep run in which
// fewer instants reached the tracker than were triggered was cut short).
std::string Incomplete(const Evaluation& e);

// The targets of a run (targets.csv beside evaluation.json), so that a run can be scored again.
void WriteTargets(const std::string& path, const std::vector<Target>& targets);
std::vector<Target> ReadTargets(const std::string& path);

}  // namespace asparagus::eval
