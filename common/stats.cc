#include "common/stats.h"

#include <algorithm>
#include <cmath>

namespace asparagus {

void RecentPercentiles::Add(double value) {
  ++total_;
  if (samples_.size() < capacity_) {
    samples_.push_back(value);
    return;
  }
  samples_[next_] = value;
  next_ = (next_ + 1) % capacity_;
}

double RecentPercentiles::Quantile(double q) const {
  if (samples_.empty()) return 0;
  std::vector<double> sorted = samples_;
  const size_t rank = static_cast<size_t>(std::ceil(std::clamp(q, 0.0, 1.0) * sorted.size()));
  const size_t index = rank == 0 ? 0 : rank - 1;
  std::nth_element(sorted.begin(), sorted.begin() + index, sorted.end());
  return sorted[index];
}

double RecentPercentiles::Max() const {
  return samples_.empty() ? 0 : *std::max_element(samples_.begin(), samples_.end());
}

}  // namespace asparagus
