// LoopThread cycles woken by a LoopWake (loop_wake.hpp): a notify starts a cycle long before
// the next tick, the cycle sees what was stored before the notify, the loop never runs more
// than four times its rate however often it is notified, ticks go on without notifies, and
// neither the loop thread (waiting, woken, cycling) nor notify() allocates.
#include <gtest/gtest.h>

#include <atomic>
#include <cdhd/common/clock.hpp>
#include <cdhd/common/loop_thread.hpp>
#include <cdhd/common/loop_wake.hpp>
#include <chrono>
#include <optional>
#include <thread>

#include "alloc_trap.hpp"

namespace {

using namespace std::chrono_literals;
namespace common = cdhd::common;

common::RealtimeOptions plain() {
  common::RealtimeOptions rt;
  rt.priority = 0;
  rt.lock_memory = false;
  rt.spin_us = 0;
  return rt;
}

bool eventually(const std::function<bool()>& done, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (done()) return true;
    std::this_thread::sleep_for(1ms);
  }
  return done();
}

// Copies `input` (stored before each notify) to `seen` every cycle; counts cycles; traps
// the loop thread's allocations from activate to deactivate.
class WakeTask final : public common::CyclicTask {
 public:
  explicit WakeTask(bool woken) : woken_(woken) {}
  void activate(std::int64_t) noexcept override { trap_.emplace(); }
  void cycle(std::int64_t, const cdhd::common::msg::LoopTiming&) noexcept override {
    seen.store(input.load(std::memory_order_relaxed), std::memory_order_relaxed);
    cycles.fetch_add(1, std::memory_order_relaxed);
  }
  void deactivate(std::int64_t) noexcept override {
    allocations.store(static_cast<long>(trap_->count()));
    trap_.reset();
  }
  common::LoopWake* wake() noexcept override { return woken_ ? &wake_source : nullptr; }

  common::LoopWake wake_source;
  std::atomic<int> input{0}, seen{0};
  std::atomic<std::uint64_t> cycles{0};
  std::atomic<long> allocations{-1};

 private:
  bool woken_;
  std::optional<cdhd::test::AllocationTrap> trap_;
};

// Period 20 s: without the wake-up the first cycle after activation could not come within
// the test's time at all. The notified cycle sees the input stored before the notify; stop
// ends a woken loop's wait at once (not at the tick, 20 s away).
TEST(LoopWake, NotifyStartsACycleThatSeesTheStoredInput) {
  WakeTask task(true);
  common::LoopThread loop(task, 0.05, plain());
  loop.start();
  task.input.store(7, std::memory_order_relaxed);
  task.wake_source.notify();
  EXPECT_TRUE(eventually([&] { return task.seen.load() == 7; }, 10s));
  loop.request_stop();
  EXPECT_TRUE(eventually([&] { return loop.finished(); }, 10s));
  loop.join();
  EXPECT_EQ(loop.stats().woken, 1u);
  EXPECT_EQ(loop.stats().cycles, 1u);
  EXPECT_EQ(task.allocations.load(), 0) << "the loop thread allocated while waiting or woken";
}

// Notified as fast as possible for 0.5 s at 20 Hz: at most 4 x 20 Hz x 0.5 s cycles (+ a
// burst of 5, the first and a margin of 2), never fewer than the woken ones; every notify
// allocation-free.
TEST(LoopWake, NotifiesCannotRunTheLoopAboveFourTimesItsRate) {
  WakeTask task(true);
  common::LoopThread loop(task, 20.0, plain());
  loop.start();
  std::size_t notifier_allocations = 0;
  std::uint64_t notifies = 0;
  {
    const cdhd::test::AllocationTrap trap;
    const auto end = std::chrono::steady_clock::now() + 500ms;
    while (std::chrono::steady_clock::now() < end) {
      task.input.fetch_add(1, std::memory_order_relaxed);
      task.wake_source.notify();
      ++notifies;
    }
    notifier_allocations = trap.count();
  }
  loop.request_stop();
  loop.join();
  EXPECT_EQ(notifier_allocations, 0u);
  EXPECT_GT(notifies, 100u);
  EXPECT_LE(loop.stats().cycles, 4u * 20u / 2u + 5u + 3u);  // 0.5 s at <= 80 Hz, + burst
  EXPECT_GE(loop.stats().cycles, loop.stats().woken);
  EXPECT_GE(loop.stats().woken, 1u);
  EXPECT_EQ(task.allocations.load(), 0);
}

// No notify: the loop ticks at its rate (a silent input still gets its cycles); a task
// without a LoopWake is never woken.
TEST(LoopWake, TicksGoOnWithoutNotifiesAndPlainTasksAreNeverWoken) {
  for (const bool woken : {true, false}) {
    WakeTask task(woken);
    common::LoopThread loop(task, 100.0, plain());
    loop.start();
    EXPECT_TRUE(eventually([&] { return task.cycles.load() >= 5; }, 10s)) << "woken " << woken;
    if (!woken) task.wake_source.notify();  // not the loop's LoopWake: no effect
    loop.request_stop();
    loop.join();
    EXPECT_EQ(loop.stats().woken, 0u) << "woken " << woken;
    EXPECT_EQ(task.allocations.load(), 0);
  }
}

}  // namespace
