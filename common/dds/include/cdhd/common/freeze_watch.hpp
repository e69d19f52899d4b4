#pragma once
// A process's own freeze, seen from inside: a thread that waits ~100 ms at a time (a node's
// main thread) calls mark() before and check() after each wait; a gap in CLOCK_MONOTONIC since the
// previous call longer than the threshold means the whole process did not run (SIGSTOP, a debugger
// breakpoint, a starved VM): CLOCK_MONOTONIC keeps running while the process is stopped.
//
// Why it matters (docs/dds.md, "A freeze beyond the lease"): peers drop a participant they
// have not heard for its lease, while the frozen process keeps them; on SIGCONT Fast DDS
// 2.9.1 re-learns its endpoints at the peers only through one initial ACKNACK that a
// heartbeat can pre-empt, and then never. A node that sees a freeze near or beyond its
// participant's lease re-creates its participant (a new GUID, matched at once):
// remote/include/cdhd/remote/node_app.hpp does. Header-only, no DDS.
#include <chrono>
#include <cstdint>

#include "cdhd/common/clock.hpp"

namespace cdhd::common {

class FreezeWatch {
 public:
  /// The part of the lease a freeze must reach to count: 0.8. The watching thread measures
  /// the freeze plus up to one wake period, and the peers drop a participant that was silent
  /// for the lease (less the time its last message took to arrive): a re-join after a freeze
  /// of 80 % of the lease that the peers survived costs one re-match (~100 ms), while a missed
  /// drop costs the node for good. The fault plans' 5 s freezes stay below 8 s (10 s lease).
  static constexpr double kLeaseFraction = 0.8;

  /// The threshold for a participant lease (Participant::lease()); an infinite lease
  /// (nanoseconds::max()) or none (<= 0): max(), never a freeze.
  [[nodiscard]] static constexpr std::chrono::nanoseconds threshold_for_lease(
      std::chrono::nanoseconds lease) noexcept {
    if (lease <= std::chrono::nanoseconds::zero() || lease == std::chrono::nanoseconds::max()) {
      return std::chrono::nanoseconds::max();
    }
    return std::chrono::nanoseconds(
        static_cast<std::int64_t>(kLeaseFraction * static_cast<double>(lease.count())));
  }

  /// Disarmed (no threshold) until arm().
  FreezeWatch() = default;
  explicit FreezeWatch(std::chrono::nanoseconds threshold) noexcept { arm(threshold); }

  /// Sets the threshold and restarts the watch (the next check() only starts it again).
  void arm(std::chrono::nanoseconds threshold) noexcept {
    threshold_ = threshold;
    last_ns_ = 0;
  }
  /// Forgets the previous check (after work that legitimately blocked the watching thread).
  void restart() noexcept { last_ns_ = 0; }

  [[nodiscard]] std::chrono::nanoseconds threshold() const noexcept { return threshold_; }
  [[nodiscard]] bool armed() const noexcept {
    return threshold_ != std::chrono::nanoseconds::max();
  }

  /// Marks the start of a wait: the next check() measures from here. A thread that also does
  /// other work (which may block it in a lock or a DDS call) marks before each wait and checks
  /// after it, so that only the wait, where it spends nearly all its time, is measured.
  void mark(std::int64_t now_ns = monotonic_ns()) noexcept { last_ns_ = now_ns; }

  /// The gap since the previous check() or mark() when it exceeds the threshold (a freeze),
  /// else 0. The first check after arm() / restart() only starts the watch.
  std::chrono::nanoseconds check(std::int64_t now_ns = monotonic_ns()) noexcept {
    const std::int64_t last = last_ns_;
    last_ns_ = now_ns;
    if (last == 0 || !armed()) return std::chrono::nanoseconds::zero();
    const std::chrono::nanoseconds gap(now_ns - last);
    return gap > threshold_ ? gap : std::chrono::nanoseconds::zero();
  }

 private:
  std::chrono::nanoseconds threshold_ = std::chrono::nanoseconds::max();
  std::int64_t last_ns_ = 0;
};

}  // namespace cdhd::common
