#pragma once
// Fixed-bin histogram of durations (ns) for loop timing and round-trip statistics: no
// allocation, real-time safe `add`; percentiles are read outside the loop.

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>

namespace cdhd::common {

/// `Bins` bins of `BinNs` each, from 0; values beyond the last bin land in an overflow bin
/// (the exact maximum is kept separately).
template <std::size_t Bins, std::int64_t BinNs>
class DurationHistogram {
  static_assert(Bins > 0 && BinNs > 0);

 public:
  /// Real-time safe.
  void add(std::int64_t ns) noexcept {
    if (ns < 0) ns = 0;
    const auto bin = static_cast<std::size_t>(ns / BinNs);
    ++bins_[std::min(bin, Bins)];
    ++count_;
    sum_ += static_cast<double>(ns);
    max_ = std::max(max_, ns);
    min_ = std::min(min_, ns);
  }
  void reset() noexcept { *this = DurationHistogram{}; }

  [[nodiscard]] std::uint64_t count() const noexcept { return count_; }
  [[nodiscard]] std::int64_t max() const noexcept { return count_ ? max_ : 0; }
  [[nodiscard]] std::int64_t min() const noexcept { return count_ ? min_ : 0; }
  [[nodiscard]] double mean() const noexcept {
    return count_ ? sum_ / static_cast<double>(count_) : 0.0;
  }
  /// Values above the histogram range.
  [[nodiscard]] std::uint64_t overflow() const noexcept { return bins_[Bins]; }
  static constexpr std::int64_t range_ns() noexcept {
    return static_cast<std::int64_t>(Bins) * BinNs;
  }

  /// Upper edge of the bin holding quantile q in [0, 1] (the maximum for the overflow bin);
  /// 0 when empty. Resolution: one bin.
  [[nodiscard]] std::int64_t percentile(double q) const noexcept {
    if (count_ == 0) return 0;
    q = std::clamp(q, 0.0, 1.0);
    const auto rank = static_cast<std::uint64_t>(q * static_cast<double>(count_ - 1)) + 1;
    std::uint64_t seen = 0;
    for (std::size_t i = 0; i < Bins; ++i) {
      seen += bins_[i];
      if (seen >= rank) return std::min(static_cast<std::int64_t>(i + 1) * BinNs, max_);
    }
    return max_;
  }

 private:
  std::array<std::uint64_t, Bins + 1> bins_{};
  std::uint64_t count_ = 0;
  double sum_ = 0.0;
  std::int64_t max_ = 0;
  std::int64_t min_ = std::numeric_limits<std::int64_t>::max();
};

}  // namespace cdhd::common
