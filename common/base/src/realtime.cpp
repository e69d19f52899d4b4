// Real-time set-up of a thread.
#include "cdhd/common/realtime.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>

#include <cerrno>
#include <cstring>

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

}  // namespace cdhd::common
