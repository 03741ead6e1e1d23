// Percentiles of a recent window of samples (processing times, latencies), for diagnostics.
#pragma once

#include <cstddef>
#include <vector>

namespace asparagus {

class RecentPercentiles {
 public:
  // Keeps the newest `capacity` samples.
  explicit RecentPercentiles(size_t capacity = 1024) : capacity_(capacity) { samples_.reserve(capacity); }
  void Add(double value);
  // The q-quantile (0..1, nearest rank) of the kept samples; 0 when there are none.
  double Quantile(double q) const;
  double Max() const;
  size_t size() const { return samples_.size(); }
  // Samples ever added, including those no longer kept.
  size_t total() const { return total_; }

 private:
  size_t capacity_;
  size_t next_ = 0;
  size_t total_ = 0;
  std::vector<double> samples_;
};

}  // namespace asparagus
