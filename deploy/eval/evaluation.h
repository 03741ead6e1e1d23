// Evaluation of harvest targets against the simulator's ground truth (issue 9): per class
// precision, recall and confusion matrix, base / cut-point / height errors, decision delay, false
// targets. Pure: the monitor and the tests feed it what they received.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "common/geometry.h"
#include "sim/sim.pb.h"

namespace asparagus::eval {

// One received HarvestTarget, with the dataset frame of the instant that decided it.
struct Target {
  uint64_t track_id = 0;
  int decision = 0;  // HarvestTarget_Constants: 1 harvest, 2 discard, 3 leave
  Eigen::Vector3d cut_point_rig = Eigen::Vector3d::Zero();
  double height_m = 0;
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
};

// Rows: the truth (harvest, discard, leave, never = lying spear / weed / fern); columns: the
// decision (harvest, discard, leave, no target).
enum Class { kHarvest = 0, kDiscard = 1, kLeave = 2, kNever = 3 };

struct Result {
  std::array<std::array<int, 4>, 4> confusion{};  // over expected objects: [truth][decision]
  int expected_standing = 0;     // standing spears that crossed the whole region
  int expected_never = 0;        // lying spears and weeds that crossed it
  int targets = 0;
  int duplicate_targets = 0;     // a second target on an object
  int unmatched_targets = 0;     // near no object
  int targets_on_never = 0;      // on a lying spear, weed or fern stalk
  // Standing spears farther than boundary_margin_m from 0.20 / 0.25 m, and those decided right.
  int far_from_boundary = 0;
  int far_from_boundary_right = 0;
  double base_rmse_mm = 0, cut_point_rmse_mm = 0, height_rmse_mm = 0;
  int errors_counted = 0;
  // Frames from the spear entering the region to its decision.
  std::vector<int> decision_delay_frames;
  // Every target that matched a standing spear first, for a look at single errors.
  struct Match {
    uint64_t track_id = 0;
    uint32_t object_id = 0;
    bool crossed = false;  // the spear crossed the whole region (counted in the confusion matrix)
    int decision = 0;
    bool uncertain = false;
    double length_m = 0, height_m = 0, base_error_m = 0;
  };
  std::vector<Match> matches;
  // Of the run's triggers, the instants whose hypotheses reached the evaluation. Set by the caller,
  // which alone sees the wire: far fewer than the triggers means the machine did not keep up.
  int64_t instants = 0, triggers = 0;
  // The run's pacing ("realtime" or "lockstep") and, in lockstep, the triggers fired before every
  // process had finished the one before (a run with stalls is not a lockstep run).
  std::string pacing = "realtime";
  int64_t lockstep_stalls = 0;
  double HarvestRecall() const;     // harvestable spears with a harvest target
  double HarvestPrecision() const;  // harvest targets on harvestable spears
  double Recall(Class c) const;
  double Precision(Class c) const;
  std::string Table() const;
  std::string Json() const;
};

// `first_frame`..`last_frame`: the dataset frames the system processed. Throws
// std::invalid_argument when the truth lacks a frame a target names.
Result Evaluate(const sim::truth::Truth& truth, const std::vector<Target>& targets, const Options& options,
                int64_t first_frame, int64_t last_frame);

}  // namespace asparagus::eval
