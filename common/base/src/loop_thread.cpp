// The fixed-rate loop thread: absolute-time sleeps, SCHED_FIFO, mlockall, timing statistics.
#include "cdhd/common/loop_thread.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <ctime>

#include "cdhd/common/clock.hpp"

namespace cdhd::common {

namespace {
void sleep_until_ns(std::int64_t t_ns) noexcept {
  const timespec ts = to_timespec(t_ns);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}
}  // namespace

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

bool CyclicTask::run_cycle_here() noexcept {
  here_callers_.fetch_add(1, std::memory_order_seq_cst);
  LoopThread* const loop = loop_.load(std::memory_order_seq_cst);
  const bool ran = loop != nullptr && loop->run_cycle_here();
  here_callers_.fetch_sub(1, std::memory_order_seq_cst);
  return ran;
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

  std::uint32_t consumed = wake_source != nullptr ? wake_source->count() : 0;
  const std::int64_t start = monotonic_ns();
  due_ns_.store(start + period_ns_, std::memory_order_relaxed);
  earliest_ns_.store(start, std::memory_order_relaxed);
  tat_ns_ = start;
  snap_.rate_hz = 1e9 / static_cast<double>(period_ns_);
  task_.activate(start);
  while (!enter_gate()) sleep_until_ns(monotonic_ns() + 100'000);  // a caller checking
  accepting_ = true;  // run_cycle_here may run cycles from now on
  leave_gate();
  task_.loop_.store(this, std::memory_order_seq_cst);
  ready_.store(true, std::memory_order_release);

  std::int64_t previous_wake = 0;
  while (!stop_.load(std::memory_order_relaxed) &&
         (max_cycles_ == 0 || cycles_.load(std::memory_order_relaxed) < max_cycles_)) {
    bool woken = false;
    // The tick to wait for; a cycle run here meanwhile moves it later (due_ns_).
    const std::int64_t due = due_ns_.load(std::memory_order_relaxed);
    if (wake_source != nullptr) {
      // Until a notify (not before `earliest`) or the tick (spin_us before it).
      while (!stop_.load(std::memory_order_seq_cst)) {
        const std::uint32_t seen = wake_source->count();
        const std::int64_t now = monotonic_ns();
        if (now >= due - spin_ns_) break;
        const std::int64_t earliest = earliest_ns_.load(std::memory_order_relaxed);
        if (seen != consumed && now >= earliest) {
          woken = true;
          break;
        }
        // Notified too early: sleep to `earliest` (a further notify ends it, to re-check);
        // else to the tick.
        wake_source->wait_until(seen, seen != consumed ? earliest : due - spin_ns_);
      }
      if (stop_.load(std::memory_order_relaxed)) break;
    } else {
      // Sleep to the period start (or spin_us before it, then spin: a VM's timer wake-up is
      // late by tens of µs, a spin is not).
      sleep_until_ns(due - spin_ns_);
    }
    // A cycle run here while this thread slept: its tick is later now (wait again).
    if (!woken && due_ns_.load(std::memory_order_relaxed) != due) continue;
    std::int64_t wake = monotonic_ns();
    if (!woken) {
      while (wake < due) wake = monotonic_ns();
    }
    if (!enter_gate()) {
      // A cycle runs on another thread: it takes this one's place and moves the tick when it
      // ends. Sleep a quarter period, never spin (that thread may be one of lower priority
      // on this CPU).
      sleep_until_ns(wake + period_ns_ / 4);
      continue;
    }
    // Re-checked inside the gate: a cycle run here since may have made this one early.
    if (woken ? wake < earliest_ns_.load(std::memory_order_relaxed)
              : due_ns_.load(std::memory_order_relaxed) != due) {
      leave_gate();
      continue;
    }
    if (woken) {
      ++stats_.woken;
    } else {
      stats_.latency.add(wake - due);
    }
    if (previous_wake != 0) stats_.jitter.add(std::abs((wake - previous_wake) - period_ns_));
    previous_wake = wake;
    // Input notified from here on starts the next cycle (the data stored before this count
    // is read by this cycle).
    if (wake_source != nullptr) consumed = wake_source->count();
    run_cycle(wake, woken ? CycleKind::kWoken : CycleKind::kTick, woken ? wake : due);
    leave_gate();
  }
  wake_source_.store(nullptr, std::memory_order_release);
  while (!enter_gate()) sleep_until_ns(monotonic_ns() + 100'000);  // a cycle here ends first
  accepting_ = false;
  leave_gate();
  // No run_cycle_here reaches this object from here on (the task may be destroyed before
  // it: neither the destructor nor join touch the task).
  task_.loop_.store(nullptr, std::memory_order_seq_cst);
  while (task_.here_callers_.load(std::memory_order_seq_cst) != 0) {
    sleep_until_ns(monotonic_ns() + 100'000);
  }
  task_.deactivate(monotonic_ns());
  finished_.store(true, std::memory_order_release);
}

bool LoopThread::run_cycle_here() noexcept {
  if (!enter_gate()) return false;
  const std::int64_t now = monotonic_ns();
  if (!accepting_ || now < earliest_ns_.load(std::memory_order_relaxed)) {
    leave_gate();
    return false;
  }
  ++stats_.here;
  run_cycle(now, CycleKind::kHere, now);
  leave_gate();
  return true;
}

void LoopThread::run_cycle(std::int64_t now_ns, CycleKind kind,
                           std::int64_t scheduled_ns) noexcept {
  // Woken cycles and cycles run here are rate-limited to four per period on average, in
  // bursts of up to five (a GCRA): a node's inputs at the loop rate (a pose, the robot state
  // answering it) each start one at once even when they come in twos and with jitter, and a
  // flood of input runs the cycle at no more than 4 x rate_hz. Ticks are not limited. The tick
  // is due one period after a cycle (a tick's period counts from its scheduled time: no
  // drift), 1.5 periods after one run here (so that the next input, due in a period, is not
  // met by a tick).
  if (kind != CycleKind::kTick) {
    tat_ns_ = std::max(tat_ns_, now_ns) + period_ns_ / 4;
    earliest_ns_.store(tat_ns_ - period_ns_, std::memory_order_relaxed);
  }
  std::int64_t due =
      scheduled_ns + (kind == CycleKind::kHere ? period_ns_ + period_ns_ / 2 : period_ns_);
  snap_.cycles = stats_.cycles;
  snap_.overruns = stats_.overruns;
  snap_.skipped_periods = stats_.skipped_periods;
  snap_.cycle_time_max_us = 1e-3 * static_cast<double>(stats_.compute.max());
  if ((stats_.cycles & 127u) == 0) {  // a histogram scan: a few µs every 128 cycles
    snap_.period_jitter_p50_us = 1e-3 * static_cast<double>(stats_.jitter.percentile(0.50));
    snap_.period_jitter_p99_us = 1e-3 * static_cast<double>(stats_.jitter.percentile(0.99));
    snap_.period_jitter_max_us = 1e-3 * static_cast<double>(stats_.jitter.max());
  }
  task_.runs_here_ = kind == CycleKind::kHere;
  task_.cycle(now_ns, snap_);
  task_.runs_here_ = false;

  const std::int64_t done = monotonic_ns();
  stats_.compute.add(done - now_ns);
  ++stats_.cycles;
  cycles_.store(stats_.cycles, std::memory_order_relaxed);
  if (done > due) {
    ++stats_.overruns;
    // Skip the periods already lost instead of running a burst of late cycles.
    const std::int64_t behind = (done - due) / period_ns_ + 1;
    stats_.skipped_periods += static_cast<std::uint64_t>(behind);
    due += behind * period_ns_;
  }
  due_ns_.store(due, std::memory_order_relaxed);
}

}  // namespace cdhd::common
