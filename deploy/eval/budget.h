// The error budget of runs (issue 31): every wrong or missed decision, every extra target
// (duplicate, target on no object) and every stem length error above a limit, attributed to one
// cause computed from the simulator's truth alone, the first that applies in the order of Cause
// (deploy/eval/README.md). Pure: eval_budget reads the files and feeds it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "deploy/eval/evaluation.h"

namespace asparagus::eval {

// In the order they are checked.
enum class Cause {
  kNotStanding,   // the object is a lying spear, weed, fern stalk or hose
  kBoundary,      // wrong class only: the length within the margin of a harvest window limit
  kNeighbour,     // a clump member, or another standing spear's base within the radius
  kStrongLean,    // lean > strong_lean_deg
  kLean,          // lean in [lean_deg, strong_lean_deg]
  kEdgeOfSight,   // every camera's arm ending beyond the tiles in every frame that showed the base, up to the decision
  kBump,          // the rig's tilt at the decision above bump_tilt_deg
  kOther,         // none of the above: map miss, association (not explained by the truth)
};
constexpr int kCauses = 8;
const char* CauseName(Cause cause);

// The budget's own thresholds; "near a limit" is the evaluation's (Options::boundary_margin_m).
struct BudgetOptions {
  double neighbour_radius_m = 0.04;
  double strong_lean_deg = 10;
  double lean_deg = 5;
  double bump_tilt_deg = 0.5;
  double length_error_m = 0.01;       // stem length errors above this are attributed
  double off_object_radius_m = 0.05;  // a target on no object is blamed on the nearest base within this
};

struct BudgetRow {
  int crossing = 0;       // objects that crossed the region whose wrong class would be blamed on this cause
  int decisions = 0;      // wrong or missed decisions of objects that crossed the region
  int extra_targets = 0;  // duplicates and targets on no object
  int lengths = 0;        // stem length errors above the limit
  double length_sq_m2 = 0;
  int count() const { return decisions + extra_targets + lengths; }
};

// One attributed error, for the list.
struct BudgetError {
  int run = 0;          // the run's order among AddRun's calls, from 0
  uint32_t object = 0;  // truth id; 0 for a target near no base
  std::string what;
  Cause cause = Cause::kOther;
};

struct Budget {
  BudgetRow rows[kCauses];
  std::vector<BudgetError> errors;  // in the order found
  int runs = 0;
  int matches = 0;  // matched targets, the stem length RMSE's denominator
  int small_lengths = 0;  // stem length errors within the limit (not attributed)
  double small_length_sq_m2 = 0;
};

// Adds one run: its evaluation, the truth of its dataset, its targets (targets.csv) and the
// options it was evaluated with (RunOptions of the dataset's rig). Throws std::invalid_argument
// when they do not belong together: an object the truth lacks, a frame without a rig pose, or
// targets that do not give the evaluation's duplicates and targets on no object.
void AddRun(const Evaluation& evaluation, const sim::truth::Truth& truth, const std::vector<Target>& targets,
            const Options& options, const BudgetOptions& budget_options, Budget* budget);

// The Markdown table: per cause the count, its share, the objects that crossed with that cause
// (its exposure: the cause of a wrong class, a bump by the median tilt of the pass), the count per
// kind of error and the stem length RMSE it contributes (contributions add in squares).
std::string BudgetTable(const Budget& budget, const BudgetOptions& options);
// Every error with its object and cause, a Markdown table.
std::string ErrorList(const Budget& budget);

}  // namespace asparagus::eval
