// The fixed-rate loop thread: absolute-time sleeps, SCHED_FIFO, mlockall, timing statistics.
#include "cdhd/common/loop_thread.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <ctime>

#include "cdhd/common/clock.hpp"

namespace cdhd::common {

LoopThread::LoopThread(CyclicTask& task, double rate_hz, const RealtimeOptions& rt,
                       std::uint64_t max_cycles)
    : task_(task),
      period_ns_(static_cast<std::int64_t>(std::llround(1e9 / rate_hz))),
      spin_ns_(std::clamp<std::int64_t>(std::int64_t{rt.spin_us} * 1000, 0, period_ns_ / 2)),
      rt_(rt),
      max_cycles_(max_cycles) {}

LoopThread::~LoopThread() {
  request_stop();
  join();
}

void LoopThread::start() {
  thread_ = std::thread([this] { run(); });
  while (!ready_.load(std::memory_order_acquire)) std::this_thread::yield();
}

void LoopThread::join() {
  if (thread_.joinable()) thread_.join();
}

void LoopThread::run() noexcept {
  report_ = apply_realtime(rt_);
  LoopWake* const wake_source = task_.wake();
  wake_source_.store(wake_source, std::memory_order_release);
  ready_.store(true, std::memory_order_release);

  std::uint32_t consumed = wake_source != nullptr ? wake_source->count() : 0;
  std::int64_t next = monotonic_ns() + period_ns_;
  std::int64_t earliest = 0;  // a woken cycle not before (half a period after a woken one)
  task_.activate(next - period_ns_);
  std::int64_t previous_wake = 0;
  msg::LoopTiming snap;
  snap.rate_hz = 1e9 / static_cast<double>(period_ns_);
  while (!stop_.load(std::memory_order_relaxed)) {
    bool woken = false;
    if (wake_source != nullptr) {
      // Until a notify (not before `earliest`) or the tick (spin_us before it).
      while (!stop_.load(std::memory_order_seq_cst)) {
        const std::uint32_t seen = wake_source->count();
        const std::int64_t now = monotonic_ns();
        if (now >= next - spin_ns_) break;
        if (seen != consumed && now >= earliest) {
          woken = true;
          break;
        }
        // Notified too early: sleep to `earliest` (a further notify ends it, to re-check);
        // else to the tick.
        wake_source->wait_until(seen, seen != consumed ? earliest : next - spin_ns_);
      }
      if (stop_.load(std::memory_order_relaxed)) break;
    } else {
      // Sleep to the period start (or spin_us before it, then spin: a VM's timer wake-up is
      // late by tens of µs, a spin is not).
      const timespec ts = to_timespec(next - spin_ns_);
      while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
      }
    }
    std::int64_t wake = monotonic_ns();
    if (woken) {
      ++stats_.woken;
      next = wake;  // this cycle takes the tick's place: the next tick one period from now
    } else {
      while (wake < next) wake = monotonic_ns();
      stats_.latency.add(wake - next);
    }
    if (previous_wake != 0) stats_.jitter.add(std::abs((wake - previous_wake) - period_ns_));
    previous_wake = wake;
    // Input notified from here on starts the next cycle (the data stored before this count
    // is read by this cycle).
    if (wake_source != nullptr) consumed = wake_source->count();
    earliest = woken ? wake + period_ns_ / 2 : wake;

    snap.cycles = stats_.cycles;
    snap.overruns = stats_.overruns;
    snap.skipped_periods = stats_.skipped_periods;
    snap.cycle_time_max_us = 1e-3 * static_cast<double>(stats_.compute.max());
    if ((stats_.cycles & 127u) == 0) {  // a histogram scan: a few µs every 128 cycles
      snap.period_jitter_p50_us = 1e-3 * static_cast<double>(stats_.jitter.percentile(0.50));
      snap.period_jitter_p99_us = 1e-3 * static_cast<double>(stats_.jitter.percentile(0.99));
      snap.period_jitter_max_us = 1e-3 * static_cast<double>(stats_.jitter.max());
    }
    task_.cycle(wake, snap);

    const std::int64_t done = monotonic_ns();
    stats_.compute.add(done - wake);
    ++stats_.cycles;
    cycles_.store(stats_.cycles, std::memory_order_relaxed);
    next += period_ns_;
    if (done > next) {
      ++stats_.overruns;
      // Skip the periods already lost instead of running a burst of late cycles.
      const std::int64_t behind = (done - next) / period_ns_ + 1;
      stats_.skipped_periods += static_cast<std::uint64_t>(behind);
      next += behind * period_ns_;
    }
    if (max_cycles_ != 0 && stats_.cycles >= max_cycles_) break;
  }
  wake_source_.store(nullptr, std::memory_order_release);
  task_.deactivate(monotonic_ns());
  finished_.store(true, std::memory_order_release);
}

}  // namespace cdhd::common
