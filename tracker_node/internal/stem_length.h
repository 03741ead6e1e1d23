// The track-level stem length (issue 31): a robust estimate over every length a track's
// hypotheses measured, so that a few bad frames (two spears' arms merged in a clump, a farther
// spear's arm on the same ray) cannot decide. Internal to the tracker library.
#pragma once

#include <vector>

namespace asparagus::tracker::internal {

// One hypothesis's stem length and the variance fusion gave it (m, m^2).
struct LengthSample {
  double length_m = 0;
  double variance_m2 = 0;
};

struct LengthOptions {
  // Added in quadrature to every sample's variance: fusion's per-frame error that its own
  // variance does not hold (a lean it cannot see, an arm's far end off by a pixel or two), m.
  double floor_sigma_m = 0.003;
  // Samples farther than this many robust scales from the weighted median are outliers.
  double outlier_scales = 3;
};

struct LengthEstimate {
  bool valid = false;  // at least one sample
  double length_m = 0;
  // Standard error of length_m: the larger of the inliers' inverse-variance one and their
  // scatter's, so that samples that disagree more than they claim widen it, m.
  double sigma_m = 0;
  int inliers = 0;
  int samples = 0;
};

// The weighted median of the samples (weights 1 / (variance + floor^2)), then the weighted mean of
// those within `outlier_scales` robust scales of it (scale: 1.4826 x the weighted median absolute
// deviation, at least floor_sigma_m).
LengthEstimate RobustLength(const std::vector<LengthSample>& samples, const LengthOptions& options);

}  // namespace asparagus::tracker::internal
