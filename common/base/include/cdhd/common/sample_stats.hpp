#pragma once
// Percentiles of a set of samples (benchmarks and reports; not for the loop: it sorts).

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

namespace cdhd::common {

/// Nearest-rank percentile of sorted samples, q in [0, 1]; 0 for no samples.
inline double sorted_percentile(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) return 0.0;
  const double rank = std::ceil(std::clamp(q, 0.0, 1.0) * static_cast<double>(sorted.size()));
  const auto i = static_cast<std::size_t>(std::max(rank, 1.0)) - 1;
  return sorted[std::min(i, sorted.size() - 1)];
}

/// Nearest-rank percentile of unsorted samples.
inline double sample_percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return sorted_percentile(v, q);
}

struct SampleSummary {
  std::size_t count = 0;
  double min = 0, mean = 0, p50 = 0, p90 = 0, p99 = 0, p999 = 0, max = 0;
};

/// count, min, mean, p50, p90, p99, p99.9, max of `v`.
inline SampleSummary summarise_samples(std::vector<double> v) {
  SampleSummary s;
  s.count = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  const auto at = [&](double q) { return sorted_percentile(v, q); };
  double sum = 0;
  for (double x : v) sum += x;
  s.min = v.front();
  s.mean = sum / static_cast<double>(v.size());
  s.p50 = at(0.50);
  s.p90 = at(0.90);
  s.p99 = at(0.99);
  s.p999 = at(0.999);
  s.max = v.back();
  return s;
}

}  // namespace cdhd::common
