#include "tracker_node/assignment.h"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace asparagus::tracker {

std::vector<int> SolveAssignment(const Eigen::MatrixXd& cost, double unassigned_cost) {
  if (!std::isfinite(unassigned_cost) || unassigned_cost < 0) {
    throw std::invalid_argument("SolveAssignment: unassigned_cost must be finite and >= 0, is " +
                                std::to_string(unassigned_cost));
  }
  const int rows = static_cast<int>(cost.rows());
  const int cols = static_cast<int>(cost.cols());
  std::vector<int> result(rows, -1);
  if (rows == 0) return result;

  // Columns cols + r are row r's private "unassigned" slot, so every row can always be placed and
  // the square-or-wider precondition of the method holds. Forbidden pairs get a price no optimum
  // pays (more than leaving every row unassigned).
  const int width = cols + rows;
  const double forbidden = (unassigned_cost + 1.0) * (rows + 1) * 4.0;
  auto price = [&](int r, int c) -> double {
    if (c < cols) {
      const double v = cost(r, c);
      return (std::isfinite(v) && v <= unassigned_cost) ? v : forbidden;
    }
    return c - cols == r ? unassigned_cost : forbidden;
  };

  // 1-based potentials and matching as in the classic formulation; column 0 is the virtual root.
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> u(rows + 1, 0.0), v(width + 1, 0.0), min_to(width + 1);
  std::vector<int> row_of(width + 1, 0), way(width + 1, 0);
  std::vector<char> used(width + 1);
  for (int r = 1; r <= rows; ++r) {
    row_of[0] = r;
    int c0 = 0;
    std::fill(min_to.begin(), min_to.end(), inf);
    std::fill(used.begin(), used.end(), 0);
    do {
      used[c0] = 1;
      const int r0 = row_of[c0];
      double delta = inf;
      int c1 = 0;
      for (int c = 1; c <= width; ++c) {
        if (used[c]) continue;
        const double reduced = price(r0 - 1, c - 1) - u[r0] - v[c];
        if (reduced < min_to[c]) {
          min_to[c] = reduced;
          way[c] = c0;
        }
        if (min_to[c] < delta) {
          delta = min_to[c];
          c1 = c;
        }
      }
      for (int c = 0; c <= width; ++c) {
        if (used[c]) {
          u[row_of[c]] += delta;
          v[c] -= delta;
        } else {
          min_to[c] -= delta;
        }
      }
      c0 = c1;
    } while (row_of[c0] != 0);
    do {
      const int c1 = way[c0];
      row_of[c0] = row_of[c1];
      c0 = c1;
    } while (c0 != 0);
  }
  for (int c = 1; c <= cols; ++c) {
    const int r = row_of[c];
    if (r != 0 && price(r - 1, c - 1) < forbidden) result[r - 1] = c - 1;
  }
  return result;
}

}  // namespace asparagus::tracker
