#include "harrier/services/latency.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace harrier::services {

void SampleStats::Add(double value) {
  max_ = total_ == 0 ? value : std::max(max_, value);
  if (values_.size() < capacity_) {
    values_.push_back(value);
  } else {
    values_[total_ % capacity_] = value;
  }
  ++total_;
}

double SampleStats::Percentile(double p) const {
  if (values_.empty()) return 0.0;
  std::vector<double> sorted = values_;
  std::sort(sorted.begin(), sorted.end());
  const double rank = std::ceil(p / 100.0 * static_cast<double>(sorted.size()));
  const std::size_t index =
      static_cast<std::size_t>(std::clamp(rank, 1.0, static_cast<double>(sorted.size()))) - 1;
  return sorted[index];
}

double SampleStats::Mean() const {
  return values_.empty() ? 0.0
                         : std::accumulate(values_.begin(), values_.end(), 0.0) /
                               static_cast<double>(values_.size());
}

}  // namespace harrier::services
