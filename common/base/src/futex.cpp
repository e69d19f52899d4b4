#include "cdhd/common/futex.hpp"

#include <linux/futex.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <ctime>

#include "cdhd/common/clock.hpp"

namespace cdhd::common {

namespace {
std::uint32_t* word_of(std::atomic<std::uint32_t>& a) noexcept {
  static_assert(sizeof(std::atomic<std::uint32_t>) == sizeof(std::uint32_t));
  return reinterpret_cast<std::uint32_t*>(&a);
}
}  // namespace

void futex_wake(std::atomic<std::uint32_t>& word) noexcept {
  syscall(SYS_futex, word_of(word), FUTEX_WAKE_PRIVATE, 1, nullptr, nullptr, 0);
}

void futex_wait(std::atomic<std::uint32_t>& word, std::uint32_t expected,
                std::chrono::nanoseconds timeout) noexcept {
  const timespec ts = to_timespec(timeout.count());
  syscall(SYS_futex, word_of(word), FUTEX_WAIT_PRIVATE, expected, &ts, nullptr, 0);
}

void futex_wait_until(std::atomic<std::uint32_t>& word, std::uint32_t expected,
                      std::int64_t deadline_ns) noexcept {
  // FUTEX_WAIT_BITSET takes an absolute CLOCK_MONOTONIC deadline; it returns at once if the
  // word already changed (EAGAIN), on a wake, a signal or the deadline.
  const timespec ts = to_timespec(deadline_ns);
  syscall(SYS_futex, word_of(word), FUTEX_WAIT_BITSET_PRIVATE, expected, &ts, nullptr,
          FUTEX_BITSET_MATCH_ANY);
}

}  // namespace cdhd::common
