// Global nearest-neighbour association: a minimum-cost assignment of rows (tracks) to columns
// (hypotheses) where a row may also stay unassigned at a fixed price.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace asparagus::tracker {

// Solves min sum cost(r, assignment[r]) over one-to-one assignments, where leaving row r
// unassigned costs `unassigned_cost` and a pair whose cost is above `unassigned_cost` (or not
// finite) is never chosen. Hungarian method with shortest augmenting paths (Jonker-Volgenant
// style potentials), O(R^2 (R + C)) for R rows and C columns. No library on this machine offers
// one publicly (OpenCV's is internal to its EMD).
// Returns, for each row, its column or -1. Throws std::invalid_argument for a non-finite or
// negative unassigned_cost.
std::vector<int> SolveAssignment(const Eigen::MatrixXd& cost, double unassigned_cost);

}  // namespace asparagus::tracker
