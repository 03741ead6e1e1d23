#include "tracker_node/internal/stem_length.h"

#include <algorithm>
#include <cmath>
#include <utility>

namespace asparagus::tracker::internal {
namespace {

// The value at which the cumulative weight of the sorted (value, weight) pairs reaches half.
double WeightedMedian(std::vector<std::pair<double, double>> v) {
  std::sort(v.begin(), v.end());
  double total = 0;
  for (const auto& p : v) total += p.second;
  const double half = 0.5 * total, tolerance = 1e-12 * total;
  double sum = 0;
  for (size_t i = 0; i < v.size(); ++i) {
    sum += v[i].second;
    // Half (to rounding): between this value and the next, as the unweighted median of an even count.
    if (std::abs(sum - half) <= tolerance && i + 1 < v.size()) return 0.5 * (v[i].first + v[i + 1].first);
    if (sum > half) return v[i].first;
  }
  return v.back().first;
}

}  // namespace

LengthEstimate RobustLength(const std::vector<LengthSample>& samples, const LengthOptions& options) {
  LengthEstimate e;
  e.samples = static_cast<int>(samples.size());
  if (samples.empty()) return e;
  const double floor2 = options.floor_sigma_m * options.floor_sigma_m;
  std::vector<std::pair<double, double>> weighted;
  weighted.reserve(samples.size());
  for (const LengthSample& s : samples) weighted.emplace_back(s.length_m, 1.0 / (s.variance_m2 + floor2));
  const double median = WeightedMedian(weighted);
  std::vector<std::pair<double, double>> deviations = weighted;
  for (auto& d : deviations) d.first = std::abs(d.first - median);
  const double scale = std::max(1.4826 * WeightedMedian(deviations), options.floor_sigma_m);

  double sw = 0, swl = 0;
  for (const auto& [l, w] : weighted) {
    if (std::abs(l - median) > options.outlier_scales * scale) continue;
    sw += w;
    swl += w * l;
    ++e.inliers;
  }
  e.length_m = swl / sw;
  double scatter = 0;
  for (const auto& [l, w] : weighted) {
    if (std::abs(l - median) <= options.outlier_scales * scale) scatter += w * (l - e.length_m) * (l - e.length_m);
  }
  // Birge ratio: the inliers' chi-square per degree of freedom, when above 1, widens the error.
  const double ratio = e.inliers > 1 ? scatter / (e.inliers - 1) : 1.0;
  e.sigma_m = std::sqrt(std::max(1.0, ratio) / sw);
  e.valid = true;
  return e;
}

}  // namespace asparagus::tracker::internal
