#pragma once
// Real-time set-up of a thread: memory locking, CPU pinning, SCHED_FIFO. Every node's loop
// thread, its DDS side (ScopedFifo: Fast DDS's threads and the DDS layer's publisher threads
// inherit it) and the DDS publisher threads use these (one place that sets SCHED_FIFO).

#include <cstdint>
#include <string>
#include <vector>

namespace cdhd::common {

/// Real-time settings of a loop thread (config key `realtime.*`).
struct RealtimeOptions {
  int priority = 80;        // SCHED_FIFO priority (1..99), 0: keep SCHED_OTHER
  bool lock_memory = true;  // mlockall(MCL_CURRENT | MCL_FUTURE)
  int spin_us = 100;        // sleep to this long before each period, then spin (0: sleep only)
  int cpu = -1;             // pin the loop thread to this CPU (-1: no pinning)
  bool isolate_cpu = true;  // keep every other thread of the process off that CPU
  /// SCHED_FIFO priority of the node's whole DDS side (0..98, 0: the creating thread's
  /// scheduling, normally SCHED_OTHER): the participant, its writers and readers are created
  /// under a ScopedFifo at this priority, so Fast DDS's threads (receive, event, ...) and the
  /// writers' publisher threads run SCHED_FIFO here. Below `priority` when that is > 0
  /// (validate_realtime_options, config_file.hpp): the loop thread preempts them.
  int dds_priority = 0;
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
/// Whether the calling thread may run on `cpu` (its affinity: the machine's CPUs, or fewer
/// under taskset / systemd CPUAffinity=).
bool cpu_allowed(int cpu) noexcept;
/// Those CPUs as a list ("0-1", "2,3"), for a config error naming what is available.
std::string allowed_cpus();
/// Applies `options` to the calling thread (mlockall, pinning, SCHED_FIFO, stack prefault).
RealtimeReport apply_realtime(const RealtimeOptions& options) noexcept;
/// One line saying what `report` achieved against `options`, for the log ("" when all granted).
std::string describe_refusals(const RealtimeOptions& options, const RealtimeReport& report);

/// What a ScopedFifo got: priority asked (0: nothing asked), granted, the errno if refused.
struct FifoReport {
  int priority = 0;
  bool granted = false;
  int error = 0;
};

/// The calling thread SCHED_FIFO `priority` from construction until release() (or the
/// destructor), then its previous policy and priority again (SCHED_OTHER, or the SCHED_FIFO
/// a launcher started the process with). Every thread created meanwhile inherits SCHED_FIFO
/// `priority` (pthread's default PTHREAD_INHERIT_SCHED, which std::thread and Fast DDS use).
/// Fast DDS 2.9 has no thread settings: this is how a node gives its whole DDS side one
/// real-time priority (RealtimeOptions::dds_priority): create the Participant and every
/// Writer / Reader inside the scope (their threads: receive, event, data-sharing listener,
/// the layer's publisher threads), and the loop thread after it. Threads Fast DDS creates
/// later get the scheduling of the thread creating them (its log thread, on the first log
/// entry). A refusal (no CAP_SYS_NICE, RLIMIT_RTPRIO) changes nothing and is reported, not
/// fatal. priority 0 does nothing. Configure time only; not copyable.
class ScopedFifo {
 public:
  explicit ScopedFifo(int priority) noexcept;
  ~ScopedFifo() { release(); }
  ScopedFifo(const ScopedFifo&) = delete;
  ScopedFifo& operator=(const ScopedFifo&) = delete;

  /// Restores the thread's previous scheduling (once; later calls do nothing) and returns
  /// what the scope got.
  FifoReport release() noexcept;
  [[nodiscard]] const FifoReport& report() const noexcept { return report_; }

 private:
  FifoReport report_;
  bool active_ = false;
  int old_policy_ = 0;
  int old_priority_ = 0;
};

/// The log line of a node's DDS scheduling: "DDS threads SCHED_FIFO 40",
/// "DDS threads: SCHED_FIFO 40 not permitted (Operation not permitted): normal scheduling",
/// or "DDS threads: normal scheduling (dds_priority 0)".
std::string describe_dds_scheduling(const FifoReport& report);

/// Scheduling policy and priority of thread `tid` of this process (Linux tid, from
/// /proc/self/task); policy -1 if the thread is gone. For tests and diagnostics.
struct ThreadScheduling {
  int tid = 0;
  int policy = -1;
  int priority = 0;
};
ThreadScheduling thread_scheduling(int tid) noexcept;
/// Every thread of this process (/proc/self/task) with its scheduling.
std::vector<ThreadScheduling> process_threads();
/// Linux tid of the calling thread.
int current_tid() noexcept;

}  // namespace cdhd::common
