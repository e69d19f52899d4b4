// Wake-up of a LoopThread's cycle on data arrival (loop_wake.hpp).
#include "cdhd/common/loop_wake.hpp"

#include <linux/futex.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <ctime>

namespace cdhd::common {

namespace {
std::uint32_t* word(std::atomic<std::uint32_t>& a) noexcept {
  static_assert(sizeof(std::atomic<std::uint32_t>) == sizeof(std::uint32_t));
  return reinterpret_cast<std::uint32_t*>(&a);
}
}  // namespace

void LoopWake::notify() noexcept {
  // seq_cst on both sides (here and in wait_until): either the sleeper's re-check sees the
  // new count, or this sees it waiting and wakes it.
  count_.fetch_add(1, std::memory_order_seq_cst);
  if (waiting_.load(std::memory_order_seq_cst) != 0) {
    syscall(SYS_futex, word(count_), FUTEX_WAKE_PRIVATE, 1, nullptr, nullptr, 0);
  }
}

void LoopWake::wait_until(std::uint32_t seen, std::int64_t deadline_ns) noexcept {
  waiting_.store(1, std::memory_order_seq_cst);
  if (count_.load(std::memory_order_seq_cst) == seen) {
    timespec ts{};
    ts.tv_sec = static_cast<time_t>(deadline_ns / 1000000000LL);
    ts.tv_nsec = static_cast<long>(deadline_ns % 1000000000LL);
    // FUTEX_WAIT_BITSET: absolute CLOCK_MONOTONIC deadline; returns at once if the count
    // already changed (EAGAIN), on a wake, a signal or the deadline.
    syscall(SYS_futex, word(count_), FUTEX_WAIT_BITSET_PRIVATE, seen, &ts, nullptr,
            FUTEX_BITSET_MATCH_ANY);
  }
  waiting_.store(0, std::memory_order_relaxed);
}

}  // namespace cdhd::common
