#pragma once
// Sample statistics for latency reports: exact percentiles over the kept samples.
#include <cstddef>
#include <string>
#include <vector>

namespace harrier::services {

class SampleStats {
 public:
  /// Keeps at most `capacity` samples (a ring: the newest win) so long runs stay bounded.
  explicit SampleStats(std::size_t capacity = 1 << 20) : capacity_(capacity) {}
  void Add(double value);
  /// Every sample added, and how many are kept (the percentiles' and the mean's).
  std::size_t count() const { return total_; }
  std::size_t kept() const { return values_.size(); }
  /// Nearest-rank percentile over the kept samples, p in [0, 100]; 0 when empty.
  double Percentile(double p) const;
  /// The largest sample ever added, kept or not; 0 when empty.
  double Max() const { return total_ == 0 ? 0.0 : max_; }
  double Mean() const;

 private:
  std::size_t capacity_;
  std::size_t total_ = 0;
  double max_ = 0.0;
  std::vector<double> values_;
};

}  // namespace harrier::services
