#pragma once
// A duration histogram (ns, histogram.hpp) as every summary carries it: percentiles in µs and
// the count. Configure and report time only (it builds JSON); never in the 1 kHz loop.

#include <cstdint>
#include <nlohmann/json.hpp>

namespace cdhd::common {

/// A duration in ns as µs.
inline double ns_to_us(std::int64_t ns) {
  return 1e-3 * static_cast<double>(ns);
}

/// {p50, p90, p99, p999, max} in µs and count.
template <typename Histogram>
nlohmann::json percentiles_us(const Histogram& h) {
  return {{"p50", ns_to_us(h.percentile(0.5))},
          {"p90", ns_to_us(h.percentile(0.9))},
          {"p99", ns_to_us(h.percentile(0.99))},
          {"p999", ns_to_us(h.percentile(0.999))},
          {"max", ns_to_us(h.max())},
          {"count", h.count()}};
}

}  // namespace cdhd::common
