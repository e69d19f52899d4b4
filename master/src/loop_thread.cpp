// The 1-4 kHz loop thread: absolute-time sleeps, SCHED_FIFO, mlockall, timing statistics.
#include "cdhd/master/loop_thread.hpp"

#include <algorithm>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <ctime>

namespace cdhd::master {

namespace {
constexpr std::int64_t kNsPerS = 1000000000;

timespec to_timespec(std::int64_t ns) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(ns / kNsPerS);
  ts.tv_nsec = static_cast<long>(ns % kNsPerS);
  return ts;
}

/// Touches a stack region so the loop never page-faults on it later.
void prefault_stack() noexcept {
  constexpr std::size_t kBytes = 256 * 1024;
  unsigned char buffer[kBytes];
  std::memset(buffer, 0, kBytes);
  asm volatile("" : : "r"(buffer) : "memory");  // keep the writes
}
}  // namespace

std::int64_t monotonic_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * kNsPerS + ts.tv_nsec;
}

LoopThread::LoopThread(HapticLoop& loop, double rate_hz, const RealtimeConfig& rt,
                       std::uint64_t max_cycles)
    : loop_(loop),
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

bool keep_off_cpu(int cpu) noexcept {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof(set), &set) != 0 || cpu < 0 || cpu >= CPU_SETSIZE) return false;
  CPU_CLR(cpu, &set);
  if (CPU_COUNT(&set) == 0) return false;
  return pthread_setaffinity_np(pthread_self(), sizeof(set), &set) == 0;
}

void LoopThread::setup_realtime() noexcept {
  if (rt_.lock_memory) {
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
      report_.memory_locked = true;
    } else {
      report_.mlock_error = errno;
    }
  }
  if (rt_.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(rt_.cpu, &set);
    const int err = pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
    report_.pinned = err == 0;
    report_.pin_error = err;
  }
  if (rt_.priority > 0) {
    sched_param param{};
    param.sched_priority = rt_.priority;
    const int err = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param);
    report_.fifo = err == 0;
    report_.fifo_error = err;
  }
  prefault_stack();
}

void LoopThread::run() noexcept {
  setup_realtime();
  ready_.store(true, std::memory_order_release);

  std::int64_t next = monotonic_ns() + period_ns_;
  loop_.activate(next - period_ns_);
  std::int64_t previous_wake = 0;
  TimingSnapshot snap;
  while (!stop_.load(std::memory_order_relaxed)) {
    // Sleep to the period start (or spin_us before it, then spin: a VM's timer wake-up is
    // late by tens of µs, a spin is not).
    const timespec ts = to_timespec(next - spin_ns_);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    }
    std::int64_t wake = monotonic_ns();
    while (wake < next) wake = monotonic_ns();
    const std::int64_t latency = wake - next;
    timing_.latency.add(latency);
    if (previous_wake != 0) timing_.jitter.add(std::abs((wake - previous_wake) - period_ns_));
    previous_wake = wake;

    snap.cycles = timing_.cycles;
    snap.overruns = timing_.overruns;
    snap.last_latency_ns = latency;
    snap.max_latency_ns = timing_.latency.max();
    snap.max_compute_ns = timing_.compute.max();
    snap.rate_hz = 1e9 / static_cast<double>(period_ns_);
    if ((timing_.cycles & 127u) == 0) {  // a histogram scan: a few µs every 128 cycles
      snap.jitter_p50_ns = timing_.jitter.percentile(0.50);
      snap.jitter_p99_ns = timing_.jitter.percentile(0.99);
      snap.jitter_max_ns = timing_.jitter.max();
    }
    loop_.set_timing(snap);
    (void)loop_.step(wake);

    const std::int64_t done = monotonic_ns();
    snap.last_compute_ns = done - wake;
    timing_.compute.add(done - wake);
    ++timing_.cycles;
    cycles_.store(timing_.cycles, std::memory_order_relaxed);
    next += period_ns_;
    if (done > next) {
      ++timing_.overruns;
      // Skip the periods already lost instead of running a burst of late cycles.
      const std::int64_t behind = (done - next) / period_ns_ + 1;
      timing_.skipped_periods += static_cast<std::uint64_t>(behind);
      next += behind * period_ns_;
    }
    if (max_cycles_ != 0 && timing_.cycles >= max_cycles_) break;
  }
  loop_.deactivate(monotonic_ns());
  finished_.store(true, std::memory_order_release);
}

}  // namespace cdhd::master
