// Wake-up of a LoopThread's cycle on data arrival (loop_wake.hpp).
#include "cdhd/common/loop_wake.hpp"

#include "cdhd/common/futex.hpp"

namespace cdhd::common {

void LoopWake::notify() noexcept {
  // seq_cst on both sides (here and in wait_until): either the sleeper's re-check sees the
  // new count, or this sees it waiting and wakes it.
  count_.fetch_add(1, std::memory_order_seq_cst);
  if (waiting_.load(std::memory_order_seq_cst) != 0) futex_wake(count_);
}

void LoopWake::wait_until(std::uint32_t seen, std::int64_t deadline_ns) noexcept {
  waiting_.store(1, std::memory_order_seq_cst);
  if (count_.load(std::memory_order_seq_cst) == seen) futex_wait_until(count_, seen, deadline_ns);
  waiting_.store(0, std::memory_order_relaxed);
}

}  // namespace cdhd::common
