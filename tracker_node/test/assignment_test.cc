#include "tracker_node/assignment.h"

#include <gtest/gtest.h>

#include <functional>
#include <limits>
#include <random>

namespace asparagus::tracker {
namespace {

double TotalCost(const Eigen::MatrixXd& cost, const std::vector<int>& a, double unassigned) {
  double total = 0;
  for (int r = 0; r < cost.rows(); ++r) total += a[r] < 0 ? unassigned : cost(r, a[r]);
  return total;
}

// Every assignment of rows to distinct columns or to nothing.
double BruteForce(const Eigen::MatrixXd& cost, double unassigned) {
  std::vector<char> taken(cost.cols(), 0);
  std::function<double(int)> best = [&](int r) -> double {
    if (r == cost.rows()) return 0.0;
    double b = unassigned + best(r + 1);
    for (int c = 0; c < cost.cols(); ++c) {
      if (taken[c] || !(cost(r, c) <= unassigned)) continue;
      taken[c] = 1;
      b = std::min(b, cost(r, c) + best(r + 1));
      taken[c] = 0;
    }
    return b;
  };
  return best(0);
}

TEST(AssignmentTest, BeatsGreedyNearestNeighbour) {
  // Greedy takes (0,0) = 1 and then must pay 10; the optimum crosses over for 3.5.
  Eigen::MatrixXd cost(2, 2);
  cost << 1, 2, 1.5, 10;
  const std::vector<int> a = SolveAssignment(cost, 20);
  EXPECT_EQ(a, (std::vector<int>{1, 0}));
}

TEST(AssignmentTest, GatedPairsAreNeverChosen) {
  const double inf = std::numeric_limits<double>::infinity();
  Eigen::MatrixXd cost(3, 2);
  cost << inf, 5, 4, inf, 30, 31;  // row 2 is beyond the gate everywhere
  const std::vector<int> a = SolveAssignment(cost, 16);
  EXPECT_EQ(a, (std::vector<int>{1, 0, -1}));
}

TEST(AssignmentTest, LeavingARowUnassignedCanBeCheaper) {
  Eigen::MatrixXd cost(2, 1);
  cost << 9, 8;  // both want column 0; the second pays 8 < the unassigned price 10
  EXPECT_EQ(SolveAssignment(cost, 10), (std::vector<int>{-1, 0}));
}

TEST(AssignmentTest, EmptyInputs) {
  EXPECT_TRUE(SolveAssignment(Eigen::MatrixXd(0, 5), 1).empty());
  EXPECT_EQ(SolveAssignment(Eigen::MatrixXd(3, 0), 1), (std::vector<int>{-1, -1, -1}));
}

TEST(AssignmentTest, MatchesBruteForceOnRandomMatrices) {
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u(0, 20);
  std::uniform_int_distribution<int> size(1, 5);
  for (int trial = 0; trial < 300; ++trial) {
    Eigen::MatrixXd cost(size(rng), size(rng));
    for (int r = 0; r < cost.rows(); ++r) {
      for (int c = 0; c < cost.cols(); ++c) {
        const double v = u(rng);
        cost(r, c) = v > 17 ? std::numeric_limits<double>::infinity() : v;
      }
    }
    const double unassigned = 12;
    const std::vector<int> a = SolveAssignment(cost, unassigned);
    std::vector<int> seen(cost.cols(), 0);
    for (int c : a) {
      if (c >= 0) {
        EXPECT_EQ(++seen[c], 1) << "column used twice, trial " << trial;
      }
    }
    EXPECT_NEAR(TotalCost(cost, a, unassigned), BruteForce(cost, unassigned), 1e-9) << "trial " << trial;
  }
}

TEST(AssignmentTest, RejectsABadUnassignedCost) {
  EXPECT_THROW(SolveAssignment(Eigen::MatrixXd::Zero(1, 1), -1), std::invalid_argument);
  EXPECT_THROW(SolveAssignment(Eigen::MatrixXd::Zero(1, 1), std::numeric_limits<double>::infinity()),
               std::invalid_argument);
}

}  // namespace
}  // namespace asparagus::tracker
