// Real-time set-up of a thread.
#include "cdhd/common/realtime.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>

namespace cdhd::common {

namespace {
/// Touches a stack region so the loop never page-faults on it later.
void prefault_stack() noexcept {
  constexpr std::size_t kBytes = 256 * 1024;
  unsigned char buffer[kBytes];
  std::memset(buffer, 0, kBytes);
  asm volatile("" : : "r"(buffer) : "memory");  // keep the writes
}
}  // namespace

int set_fifo_priority(int priority) noexcept {
  sched_param param{};
  param.sched_priority = priority;
  return pthread_setschedparam(pthread_self(), SCHED_FIFO, &param);
}

int pin_to_cpu(int cpu) noexcept {
  if (cpu < 0 || cpu >= CPU_SETSIZE) return EINVAL;
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  return pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
}

bool keep_off_cpu(int cpu) noexcept {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof(set), &set) != 0 || cpu < 0 || cpu >= CPU_SETSIZE) return false;
  CPU_CLR(cpu, &set);
  if (CPU_COUNT(&set) == 0) return false;
  return pthread_setaffinity_np(pthread_self(), sizeof(set), &set) == 0;
}

bool cpu_allowed(int cpu) noexcept {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (cpu < 0 || cpu >= CPU_SETSIZE || sched_getaffinity(0, sizeof(set), &set) != 0) return false;
  return CPU_ISSET(cpu, &set);
}

std::string allowed_cpus() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof(set), &set) != 0) return "unknown";
  std::string out;
  for (int c = 0; c < CPU_SETSIZE; ++c) {
    if (!CPU_ISSET(c, &set)) continue;
    int last = c;
    while (last + 1 < CPU_SETSIZE && CPU_ISSET(last + 1, &set)) ++last;
    if (!out.empty()) out.push_back(',');
    out.append(std::to_string(c));
    if (last > c) {
      out.push_back('-');
      out.append(std::to_string(last));
    }
    c = last;
  }
  return out;
}

RealtimeReport apply_realtime(const RealtimeOptions& o) noexcept {
  RealtimeReport r;
  if (o.lock_memory) {
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
      r.memory_locked = true;
    } else {
      r.mlock_error = errno;
    }
  }
  if (o.cpu >= 0) {
    r.pin_error = pin_to_cpu(o.cpu);
    r.pinned = r.pin_error == 0;
  }
  if (o.priority > 0) {
    r.fifo_error = set_fifo_priority(o.priority);
    r.fifo = r.fifo_error == 0;
  }
  prefault_stack();
  return r;
}

std::string describe_refusals(const RealtimeOptions& o, const RealtimeReport& r) {
  std::string out;
  const auto add = [&](const std::string& s) { out += (out.empty() ? "" : "; ") + s; };
  if (o.priority > 0 && !r.fifo) {
    add("SCHED_FIFO priority " + std::to_string(o.priority) + " not permitted (" +
        std::strerror(r.fifo_error) + "): normal priority, expect jitter");
  }
  if (o.lock_memory && !r.memory_locked) {
    add(std::string("mlockall refused (") + std::strerror(r.mlock_error) + ")");
  }
  if (o.cpu >= 0 && !r.pinned) {
    add("pinning to CPU " + std::to_string(o.cpu) + " refused (" + std::strerror(r.pin_error) +
        ")");
  }
  return out;
}

ScopedFifo::ScopedFifo(int priority) noexcept {
  report_.priority = priority;
  if (priority <= 0) return;
  sched_param old{};
  if (const int rc = pthread_getschedparam(pthread_self(), &old_policy_, &old); rc != 0) {
    report_.error = rc;
    return;
  }
  old_priority_ = old.sched_priority;
  report_.error = set_fifo_priority(priority);
  report_.granted = report_.error == 0;
  active_ = report_.granted;
}

FifoReport ScopedFifo::release() noexcept {
  if (active_) {
    active_ = false;
    sched_param old{};
    old.sched_priority = old_priority_;
    (void)pthread_setschedparam(pthread_self(), old_policy_, &old);  // lowering: permitted
  }
  return report_;
}

std::string describe_dds_scheduling(const FifoReport& r) {
  if (r.priority <= 0) return "DDS threads: normal scheduling (dds_priority 0)";
  if (r.granted) return "DDS threads SCHED_FIFO " + std::to_string(r.priority);
  return "DDS threads: SCHED_FIFO " + std::to_string(r.priority) + " not permitted (" +
         std::strerror(r.error) + "): normal scheduling";
}

ThreadScheduling thread_scheduling(int tid) noexcept {
  ThreadScheduling t;
  t.tid = tid;
  t.policy = sched_getscheduler(tid);
  sched_param p{};
  if (t.policy >= 0 && sched_getparam(tid, &p) == 0) t.priority = p.sched_priority;
  return t;
}

std::vector<ThreadScheduling> process_threads() {
  std::vector<ThreadScheduling> out;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator("/proc/self/task", ec)) {
    const int tid = std::atoi(e.path().filename().c_str());
    if (tid <= 0) continue;
    const ThreadScheduling t = thread_scheduling(tid);
    if (t.policy >= 0) out.push_back(t);
  }
  return out;
}

int current_tid() noexcept {
  return static_cast<int>(::syscall(SYS_gettid));
}

}  // namespace cdhd::common
