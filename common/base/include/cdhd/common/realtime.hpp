#pragma once
// Real-time set-up of a thread: memory locking, CPU pinning, SCHED_FIFO. Every node's loop
// thread and the DDS publisher threads use these (one place that sets SCHED_FIFO).

#include <cstdint>
#include <string>

namespace cdhd::common {

/// Real-time settings of a loop thread (config key `realtime.*`).
struct RealtimeOptions {
  int priority = 80;        // SCHED_FIFO priority (1..99), 0: keep SCHED_OTHER
  bool lock_memory = true;  // mlockall(MCL_CURRENT | MCL_FUTURE)
  int spin_us = 100;        // sleep to this long before each period, then spin (0: sleep only)
  int cpu = -1;             // pin the loop thread to this CPU (-1: no pinning)
  bool isolate_cpu = true;  // keep every other thread of the process off that CPU
};

/// What the real-time set-up achieved (errno values where refused).
struct RealtimeReport {
  bool fifo = false;
  int fifo_error = 0;
  bool memory_locked = false;
  int mlock_error = 0;
  bool pinned = false;
  int pin_error = 0;
};

/// SCHED_FIFO `priority` for the calling thread; returns 0 or the error number.
int set_fifo_priority(int priority) noexcept;
/// Pins the calling thread to `cpu`; returns 0 or the error number.
int pin_to_cpu(int cpu) noexcept;
/// Restricts the calling thread (and the threads it creates afterwards, e.g. Fast DDS's) to
/// every online CPU except `cpu`, so that a loop thread pinned there has it to itself.
/// Returns false (and changes nothing) with fewer than two CPUs or when refused.
bool keep_off_cpu(int cpu) noexcept;
/// Applies `options` to the calling thread (mlockall, pinning, SCHED_FIFO, stack prefault).
RealtimeReport apply_realtime(const RealtimeOptions& options) noexcept;
/// One line saying what `report` achieved against `options`, for the log ("" when all granted).
std::string describe_refusals(const RealtimeOptions& options, const RealtimeReport& report);

}  // namespace cdhd::common
