#pragma once
// Display-rate decimation for the monitor (cdhd-monitor, docs/monitor.md): the 1 kHz streams
// are shown at 30-60 Hz, and a window of ~33 samples is reduced to its minimum, maximum and
// last value, never to the last sample alone, so a one-millisecond spike (a tension at its
// limit, a force peak) still shows on the page. Pure classes: no DDS, no clock, no threads.

#include <cstddef>
#include <cstdint>
#include <deque>
#include <limits>
#include <span>
#include <utility>
#include <vector>

namespace cdhd::remote {

/// Minimum, maximum and last value of one scalar over a window, and how many samples it saw.
/// Non-finite values are not folded in; they are counted in `rejected`.
struct Extremes {
  double min = std::numeric_limits<double>::quiet_NaN();
  double max = std::numeric_limits<double>::quiet_NaN();
  double last = std::numeric_limits<double>::quiet_NaN();
  std::uint64_t count = 0;     // finite samples in the window
  std::uint64_t rejected = 0;  // non-finite samples in the window

  void add(double value) noexcept;
  /// The window of `a` followed by `b` (b's last wins when b has samples).
  [[nodiscard]] static Extremes merge(const Extremes& a, const Extremes& b) noexcept;
  [[nodiscard]] bool empty() const noexcept { return count == 0; }
};

/// A fixed number of scalar channels decimated together: add() samples at the input rate,
/// take() once per display frame returns each channel's window and starts the next one.
class Decimator {
 public:
  /// Configure time (allocates). Throws std::invalid_argument for 0 channels.
  explicit Decimator(std::size_t channels);

  /// One sample of one channel; a channel index out of range is counted and ignored.
  void add(std::size_t channel, double value) noexcept;
  /// One sample of the first values.size() channels (extra values are counted and ignored).
  void add(std::span<const double> values) noexcept;

  /// The current window of every channel, then an empty window. `out` is resized once.
  void take(std::vector<Extremes>& out);
  [[nodiscard]] std::vector<Extremes> take();
  /// The current window without closing it.
  [[nodiscard]] const std::vector<Extremes>& peek() const noexcept { return window_; }

  [[nodiscard]] std::size_t channels() const noexcept { return window_.size(); }
  /// Samples addressed to a channel that does not exist (since construction).
  [[nodiscard]] std::uint64_t out_of_range() const noexcept { return out_of_range_; }
  /// Windows closed by take() (since construction).
  [[nodiscard]] std::uint64_t windows() const noexcept { return windows_; }

 private:
  std::vector<Extremes> window_;
  std::uint64_t out_of_range_ = 0;
  std::uint64_t windows_ = 0;
};

/// Percentiles of a scalar over a sliding time window (e.g. a source's round trip over the
/// last second, p50 and p99). Samples older than the window are dropped on add() and on
/// percentile(); non-finite samples are ignored. Nearest-rank percentiles: the q-quantile of
/// n samples is the ceil(q n)-th smallest (q = 0: the smallest).
class WindowPercentiles {
 public:
  /// Throws std::invalid_argument unless window_ns > 0 and max_samples > 0. Beyond
  /// `max_samples` in the window the oldest sample is dropped.
  explicit WindowPercentiles(std::int64_t window_ns, std::size_t max_samples = 4096);

  void add(std::int64_t t_ns, double value);
  /// Drops the samples older than now_ns - window (t <= now_ns - window_ns).
  void expire(std::int64_t now_ns);
  /// Percentile q in [0, 1] of the samples in the window ending at now_ns; NaN when none.
  [[nodiscard]] double percentile(std::int64_t now_ns, double q);
  /// Several percentiles with one sort; NaN for each when the window is empty.
  [[nodiscard]] std::vector<double> percentiles(std::int64_t now_ns, std::span<const double> qs);
  [[nodiscard]] std::size_t size() const noexcept { return samples_.size(); }

 private:
  std::int64_t window_ns_;
  std::size_t max_samples_;
  std::deque<std::pair<std::int64_t, double>> samples_;
  std::vector<double> sorted_;
};

}  // namespace cdhd::remote
