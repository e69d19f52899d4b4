#pragma once
// The fixed-rate loop thread every 1 kHz node runs its cycle on (the master, the mapper, the
// robot simulator, the virtual environment): absolute CLOCK_MONOTONIC deadlines
// (clock_nanosleep TIMER_ABSTIME, then a short spin), SCHED_FIFO, mlockall and CPU pinning
// when permitted (reported, not fatal), period / wake-up / compute statistics in fixed
// histograms (no allocation).
//
// Create every DDS participant BEFORE `start`, from a normal thread: Fast DDS threads inherit
// the attributes of their creator, and only this thread must run at real-time priority.
//
// Woken cycles: a task whose wake() returns a LoopWake (loop_wake.hpp) has a cycle started
// when that LoopWake is notified (new input stored for the loop) instead of waiting for the
// next tick: at once, within a rate limit (four such cycles per period on average, in
// bursts of five: a faster input cannot run the loop at more than four times its rate), and at the
// latest one period after the previous cycle (a silent input still gets its cycles: hold
// watchdogs, fades). The cycle still runs on this thread; only the sleep ends earlier.
//
// Cycles run here (run_cycle_here): the thread that stored the input (a DDS reader's
// callback) may run the cycle itself, at once, instead of waking this thread: the answer then
// crosses no thread hand-off (as an echo answering on the receiving thread). A gate (one
// atomic flag, never waited on) lets one cycle run at a time, on either thread; the loop
// thread's ticks then only run when such cycles pause for 1.5 periods (hold watchdogs,
// fades). A cycle run here is the same real-time-safe code; it runs at the calling thread's
// priority and is not counted in the tick statistics (latency, jitter) but in `here`.

#include <atomic>
#include <cstdint>
#include <thread>

#include "cdhd/common/histogram.hpp"
#include "cdhd/common/loop_wake.hpp"
#include "cdhd/common/messages.hpp"
#include "cdhd/common/realtime.hpp"

namespace cdhd::common {

class LoopThread;

/// The work of one node, called from the loop thread. Every member must be real-time safe.
class CyclicTask {
 public:
  virtual ~CyclicTask() = default;
  /// Once, before the first cycle, with the time of the cycle before it.
  virtual void activate(std::int64_t now_ns) noexcept = 0;
  /// One cycle at `now_ns` (CLOCK_MONOTONIC); `timing` is the thread's timing so far.
  virtual void cycle(std::int64_t now_ns, const msg::LoopTiming& timing) noexcept = 0;
  /// Once, after the last cycle.
  virtual void deactivate(std::int64_t now_ns) noexcept = 0;
  /// A LoopWake whose notify() starts a cycle early (see above), or nullptr (the default:
  /// cycles at the fixed rate). Asked once, when the thread starts.
  virtual LoopWake* wake() noexcept { return nullptr; }

 public:
  /// Any thread but the loop's, right after storing new input for the cycle (e.g. a DDS
  /// reader's on_sample): runs one cycle on the calling thread, now, through the LoopThread
  /// running this task (see "Cycles run here" above) and returns true. Returns false and runs
  /// nothing when no LoopThread runs the task (not yet, or no longer), when a cycle is
  /// running, beyond the rate limit of woken cycles (above), or outside
  /// activate..deactivate; the caller then notifies its
  /// LoopWake (if any) so that the loop thread runs it. Never waits.
  bool run_cycle_here() noexcept;

 protected:
  /// True while cycle() runs on another thread than the loop's (run_cycle_here): that thread
  /// may call into Fast DDS, so the answer can be written at once (Writer::post_or_write_here)
  /// instead of posted to a publisher thread.
  [[nodiscard]] bool cycle_runs_here() const noexcept { return runs_here_; }

 private:
  friend class LoopThread;
  std::atomic<LoopThread*> loop_{nullptr};  // set while a LoopThread runs this task
  std::atomic<int> here_callers_{0};        // run_cycle_here calls in progress
  bool runs_here_ = false;
};

/// Timing of the loop thread. 1 µs bins up to 10 ms (+ overflow).
struct LoopThreadStats {
  DurationHistogram<10000, 1000> latency;  // wake-up minus the scheduled time
  DurationHistogram<10000, 1000> jitter;   // |measured period - nominal period|
  DurationHistogram<10000, 1000> compute;  // time inside cycle()
  std::uint64_t cycles = 0;
  std::uint64_t overruns = 0;  // a cycle ended after the next deadline
  std::uint64_t skipped_periods = 0;
  std::uint64_t woken = 0;  // cycles started by a LoopWake notify (not at a tick)
  std::uint64_t here = 0;   // cycles run by run_cycle_here on another thread
};

class LoopThread {
 public:
  /// `max_cycles` = 0: run until `request_stop`.
  LoopThread(CyclicTask& task, double rate_hz, const RealtimeOptions& rt,
             std::uint64_t max_cycles = 0);
  ~LoopThread();
  LoopThread(const LoopThread&) = delete;
  LoopThread& operator=(const LoopThread&) = delete;

  /// Starts the thread and waits until its real-time set-up is done.
  void start();
  /// Asks the loop to stop after the current cycle (async-signal-safe; a woken loop's wait
  /// ends at once).
  void request_stop() noexcept {
    stop_.store(true, std::memory_order_seq_cst);
    if (LoopWake* w = wake_source_.load(std::memory_order_acquire)) w->notify();
  }
  /// Waits for the thread (after the task deactivated).
  void join();
  [[nodiscard]] bool finished() const noexcept { return finished_.load(std::memory_order_acquire); }

  [[nodiscard]] const RealtimeReport& realtime() const noexcept { return report_; }
  /// Valid after `join` (the loop thread owns it while running).
  [[nodiscard]] const LoopThreadStats& stats() const noexcept { return stats_; }
  /// Cycles run so far (any thread).
  [[nodiscard]] std::uint64_t cycles() const noexcept {
    return cycles_.load(std::memory_order_relaxed);
  }

 private:
  friend class CyclicTask;
  void run() noexcept;
  // CyclicTask::run_cycle_here: one compare-exchange, never waits.
  bool run_cycle_here() noexcept;
  enum class CycleKind { kTick, kWoken, kHere };
  // Inside the gate: the cycle, its statistics and the next cycle's times.
  void run_cycle(std::int64_t now_ns, CycleKind kind, std::int64_t scheduled_ns) noexcept;
  [[nodiscard]] bool enter_gate() noexcept {
    bool expected = false;
    return gate_.compare_exchange_strong(expected, true, std::memory_order_acquire,
                                         std::memory_order_relaxed);
  }
  void leave_gate() noexcept { gate_.store(false, std::memory_order_release); }

  CyclicTask& task_;
  std::int64_t period_ns_;
  std::int64_t spin_ns_;
  RealtimeOptions rt_;
  std::uint64_t max_cycles_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<LoopWake*> wake_source_{nullptr};  // the task's, while the loop runs
  std::atomic<bool> ready_{false};
  std::atomic<bool> finished_{false};
  std::atomic<std::uint64_t> cycles_{0};
  RealtimeReport report_{};
  std::atomic<bool> gate_{false};  // a cycle is running (on either thread)
  // Written inside the gate, read anywhere: the next tick, and the earliest woken cycle or
  // cycle run here.
  std::atomic<std::int64_t> due_ns_{0};
  std::atomic<std::int64_t> earliest_ns_{0};
  // Inside the gate only: between activate and deactivate, the statistics, the snapshot
  // given to the cycle.
  bool accepting_ = false;
  std::int64_t tat_ns_ = 0;  // the rate limit's theoretical arrival time (run_cycle)
  msg::LoopTiming snap_{};
  LoopThreadStats stats_{};
};

}  // namespace cdhd::common
