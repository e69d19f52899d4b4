#pragma once
// Wake-up of a LoopThread's cycle on data arrival (Linux futex).
//
// A task whose output answers an input (the virtual environment answers each pose, the
// mapper each pose) returns a LoopWake from CyclicTask::wake(); the thread that receives the
// input (a DDS reader's on_sample callback) stores the sample for the loop first (a
// LatestValue) and then calls notify(). The LoopThread then starts a cycle at once instead of
// at its next tick, bounded by its period (loop_thread.hpp): the newest-value stage no
// longer waits up to a period. The cycle itself still runs on the loop thread, reads the
// LatestValue and never waits on DDS.

#include <atomic>
#include <cstdint>

namespace cdhd::common {

class LoopWake {
 public:
  LoopWake() = default;
  LoopWake(const LoopWake&) = delete;
  LoopWake& operator=(const LoopWake&) = delete;

  /// Any thread, after the data is stored: one increment and, if the loop sleeps on it, one
  /// futex wake syscall. Wait-free, no heap, no lock.
  void notify() noexcept;

  /// Number of notify() calls so far (acquire: the data stored before them is visible).
  [[nodiscard]] std::uint32_t count() const noexcept {
    return count_.load(std::memory_order_acquire);
  }

  /// Loop thread: sleeps until count() differs from `seen` or CLOCK_MONOTONIC reaches
  /// `deadline_ns` (may return early: callers re-check). No heap, no lock.
  void wait_until(std::uint32_t seen, std::int64_t deadline_ns) noexcept;

 private:
  std::atomic<std::uint32_t> count_{0};
  std::atomic<std::uint32_t> waiting_{0};  // the loop sleeps in wait_until
};

}  // namespace cdhd::common
