// The track-level stem length (tracker_node/internal/stem_length.h) on hand-made samples.
#include "tracker_node/internal/stem_length.h"

#include <gtest/gtest.h>

#include <cmath>

namespace asparagus::tracker::internal {
namespace {

std::vector<LengthSample> Samples(const std::vector<double>& lengths, double variance) {
  std::vector<LengthSample> s;
  for (double l : lengths) s.push_back({l, variance});
  return s;
}

// A 22 cm spear in a clump: six frames measure it, two measure its neighbour's arm merged into
// its own (29 cm). The mean of all eight (23.75 cm) would be 17.5 mm off; the estimate is the six.
TEST(StemLengthTest, MergedFramesAreOutliersOfTheTrack) {
  const std::vector<LengthSample> s =
      Samples({0.219, 0.290, 0.221, 0.220, 0.222, 0.290, 0.218, 0.220}, 4e-6);
  const LengthEstimate e = RobustLength(s, {0.003, 3});
  ASSERT_TRUE(e.valid);
  EXPECT_EQ(e.samples, 8);
  EXPECT_EQ(e.inliers, 6);
  EXPECT_NEAR(e.length_m, 0.220, 1e-12);
  // Inverse variance of six samples of 4e-6 + 0.003^2 each (their scatter is smaller).
  EXPECT_NEAR(e.sigma_m, std::sqrt(13e-6 / 6), 1e-12);
}

// Samples that disagree more than their variances claim: the error is their scatter's.
TEST(StemLengthTest, ScatterBeyondTheClaimsWidensTheSigma) {
  const LengthEstimate e = RobustLength(Samples({0.20, 0.21, 0.20, 0.21}, 1e-6), {0.003, 3});
  ASSERT_TRUE(e.valid);
  EXPECT_EQ(e.inliers, 4);
  EXPECT_NEAR(e.length_m, 0.205, 1e-12);
  // Sample standard deviation 5.77 mm over sqrt(4).
  EXPECT_NEAR(e.sigma_m, std::sqrt(4 * 0.005 * 0.005 / 3 / 4), 1e-12);
}

// A sample held as loosely as a bound (sigma of its own length) barely weighs in the median.
TEST(StemLengthTest, LooseSamplesDoNotMoveTheMedian) {
  std::vector<LengthSample> s = Samples({0.24, 0.24, 0.24}, 4e-6);
  s.push_back({0.10, 0.01});
  s.push_back({0.11, 0.0121});
  s.push_back({0.12, 0.0144});
  const LengthEstimate e = RobustLength(s, {0.003, 3});
  EXPECT_EQ(e.inliers, 3);
  EXPECT_NEAR(e.length_m, 0.24, 1e-12);
}

TEST(StemLengthTest, NoSampleNoEstimate) {
  const LengthEstimate e = RobustLength({}, {0.003, 3});
  EXPECT_FALSE(e.valid);
  EXPECT_EQ(e.samples, 0);
}

}  // namespace
}  // namespace asparagus::tracker::internal
