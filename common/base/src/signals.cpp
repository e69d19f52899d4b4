#include "cdhd/common/signals.hpp"

#include <pthread.h>

#include "cdhd/common/clock.hpp"

namespace cdhd::common {

sigset_t block_termination_signals() noexcept {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);  // inherited by every thread created later
  return set;
}

int wait_termination_signal(const sigset_t& set, std::chrono::milliseconds timeout) noexcept {
  const timespec ts =
      to_timespec(std::chrono::duration_cast<std::chrono::nanoseconds>(timeout).count());
  const int sig = sigtimedwait(&set, nullptr, &ts);
  return sig > 0 ? sig : 0;
}

}  // namespace cdhd::common
