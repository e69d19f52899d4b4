#pragma once
// The loop thread: runs HapticLoop::step at a fixed rate on absolute CLOCK_MONOTONIC deadlines
// (clock_nanosleep TIMER_ABSTIME), SCHED_FIFO and mlockall when permitted (reported, not fatal),
// with period, wake-up latency and overrun statistics in fixed histograms (no allocation).
//
// Create every DDS participant BEFORE `start`, from a normal thread: Fast DDS threads inherit
// the attributes of their creator, and only this thread must run at real-time priority.

#include <atomic>
#include <cstdint>
#include <thread>

#include "cdhd/master/config.hpp"
#include "cdhd/master/haptic_loop.hpp"
#include "cdhd/master/histogram.hpp"

namespace cdhd::master {

/// CLOCK_MONOTONIC now (ns). Real-time safe.
std::int64_t monotonic_ns() noexcept;

/// Restricts the calling thread (and the threads it creates afterwards, e.g. Fast DDS's) to
/// every online CPU except `cpu`, so that the loop thread pinned there has it to itself.
/// Returns false (and changes nothing) with fewer than two CPUs or when refused.
bool keep_off_cpu(int cpu) noexcept;

/// What the real-time set-up achieved (filled when the thread has started).
struct RealtimeReport {
  bool fifo = false;        // SCHED_FIFO granted
  int fifo_error = 0;       // errno of pthread_setschedparam when refused
  bool memory_locked = false;
  int mlock_error = 0;
  bool pinned = false;
  int pin_error = 0;
};

/// Timing of the loop thread. 1 µs bins up to 10 ms (+ overflow).
struct LoopTiming {
  DurationHistogram<10000, 1000> latency;    // wake-up minus the scheduled time
  DurationHistogram<10000, 1000> jitter;     // |measured period - nominal period|
  DurationHistogram<10000, 1000> compute;    // time inside step()
  std::uint64_t cycles = 0;
  std::uint64_t overruns = 0;       // a cycle ended after the next deadline
  std::uint64_t skipped_periods = 0;
};

class LoopThread {
 public:
  /// `max_cycles` = 0: run until `request_stop`.
  LoopThread(HapticLoop& loop, double rate_hz, const RealtimeConfig& rt, std::uint64_t max_cycles = 0);
  ~LoopThread();
  LoopThread(const LoopThread&) = delete;
  LoopThread& operator=(const LoopThread&) = delete;

  /// Starts the thread and waits until its real-time set-up is done.
  void start();
  /// Asks the loop to stop after the current cycle (async-signal-safe).
  void request_stop() noexcept { stop_.store(true, std::memory_order_relaxed); }
  /// Waits for the thread (after it deactivated the device).
  void join();
  [[nodiscard]] bool finished() const noexcept { return finished_.load(std::memory_order_acquire); }

  [[nodiscard]] const RealtimeReport& realtime() const noexcept { return report_; }
  /// Valid after `join` (the loop thread owns it while running).
  [[nodiscard]] const LoopTiming& timing() const noexcept { return timing_; }
  /// Cycles run so far (any thread).
  [[nodiscard]] std::uint64_t cycles() const noexcept { return cycles_.load(std::memory_order_relaxed); }

 private:
  void run() noexcept;
  void setup_realtime() noexcept;

  HapticLoop& loop_;
  std::int64_t period_ns_;
  std::int64_t spin_ns_;
  RealtimeConfig rt_;
  std::uint64_t max_cycles_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> ready_{false};
  std::atomic<bool> finished_{false};
  std::atomic<std::uint64_t> cycles_{0};
  RealtimeReport report_{};
  LoopTiming timing_{};
};

}  // namespace cdhd::master
