// LoopThread cycles woken by a LoopWake (loop_wake.hpp): a notify starts a cycle long before
// the next tick, the cycle sees what was stored before the notify, the loop never runs more
// than four times its rate however often it is notified, ticks go on without notifies, and
// neither the loop thread (waiting, woken, cycling) nor notify() allocates.
// Cycles run on the caller's thread (CyclicTask::run_cycle_here): the cycle runs at once on
// the calling thread and says so (cycle_runs_here), two cycles never run at once whoever
// starts them, a flood of calls is held to the rate limit (four per period on average,
// bursts of five), ticks come back when the calls stop, nothing runs outside
// activate..deactivate or without a LoopThread, and the call allocates nothing.
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <cdhd/common/clock.hpp>
#include <cdhd/common/loop_thread.hpp>
#include <cdhd/common/loop_wake.hpp>
#include <chrono>
#include <fstream>
#include <functional>
#include <optional>
#include <string>
#include <thread>
#include <vector>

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

// Records where and how each cycle ran; `busy_ns` of spinning inside each cycle widens the
// window in which a second cycle could overlap it.
class HereTask final : public common::CyclicTask {
 public:
  explicit HereTask(std::int64_t busy_ns = 0) : busy_ns_(busy_ns) {}
  void activate(std::int64_t) noexcept override {}
  void cycle(std::int64_t, const common::msg::LoopTiming&) noexcept override {
    const int now_inside = inside.fetch_add(1, std::memory_order_relaxed) + 1;
    int seen = max_inside.load(std::memory_order_relaxed);
    while (now_inside > seen && !max_inside.compare_exchange_weak(seen, now_inside)) {
    }
    if (cycle_runs_here()) {
      here_cycles.fetch_add(1, std::memory_order_relaxed);
      if (std::this_thread::get_id() == loop_thread_id) here_on_loop_thread.store(true);
      last_here_thread = std::this_thread::get_id();
    } else {
      loop_cycles.fetch_add(1, std::memory_order_relaxed);
      loop_thread_id = std::this_thread::get_id();
    }
    const std::int64_t end = common::monotonic_ns() + busy_ns_;
    while (common::monotonic_ns() < end) {
    }
    inside.fetch_sub(1, std::memory_order_relaxed);
  }
  void deactivate(std::int64_t) noexcept override {}
  // Only so that request_stop ends the loop's wait at once (never notified).
  common::LoopWake* wake() noexcept override { return &stop_wake; }

  common::LoopWake stop_wake;
  std::atomic<int> inside{0}, max_inside{0};
  std::atomic<std::uint64_t> here_cycles{0}, loop_cycles{0};
  std::atomic<bool> here_on_loop_thread{false};
  std::thread::id loop_thread_id{}, last_here_thread{};  // written inside cycles (the gate)

 private:
  std::int64_t busy_ns_;
};

// Period 20 s: the first tick is far away, so every cycle seen is one run here.
TEST(LoopRunHere, RunsAtOnceOnTheCallerAndOnlyWhileTheLoopRuns) {
  HereTask task;
  EXPECT_FALSE(task.run_cycle_here()) << "no LoopThread runs the task";
  {
    common::LoopThread loop(task, 0.05, plain());
    EXPECT_FALSE(task.run_cycle_here()) << "the loop has not started";
    loop.start();
    std::size_t allocations = 0;
    bool ran = false;
    {
      const cdhd::test::AllocationTrap trap;
      ran = task.run_cycle_here();
      allocations = trap.count();
    }
    EXPECT_TRUE(ran);
    EXPECT_EQ(allocations, 0u);
    EXPECT_EQ(task.here_cycles.load(), 1u);
    EXPECT_EQ(task.loop_cycles.load(), 0u);
    EXPECT_EQ(loop.cycles(), 1u);
    EXPECT_EQ(task.last_here_thread, std::this_thread::get_id()) << "ran on the caller";
    loop.request_stop();
    loop.join();
    EXPECT_FALSE(task.run_cycle_here()) << "the loop has stopped";
    EXPECT_EQ(loop.stats().here, 1u);
    EXPECT_EQ(loop.stats().cycles, 1u);
  }
  EXPECT_FALSE(task.run_cycle_here()) << "the LoopThread is gone";
}

// 1 kHz loop, cycles of 200 µs, two threads calling as fast as they can for 0.3 s: never
// two cycles at once, the calls held to <= 4 per period (+ a burst of 5) over the whole
// time the loop ran, and the loop's own cycles never said to run here.
TEST(LoopRunHere, CyclesNeverOverlapAndAFloodIsRateLimited) {
  HereTask task(200'000);
  const auto t0 = std::chrono::steady_clock::now();
  common::LoopThread loop(task, 1000.0, plain());
  loop.start();
  std::atomic<bool> go{true};
  std::atomic<std::uint64_t> accepted{0};
  std::vector<std::thread> callers;
  for (int i = 0; i < 2; ++i) {
    callers.emplace_back([&] {
      while (go.load()) {
        if (task.run_cycle_here()) accepted.fetch_add(1);
      }
    });
  }
  std::this_thread::sleep_for(300ms);
  go.store(false);
  for (auto& c : callers) c.join();
  loop.request_stop();
  loop.join();
  const double elapsed_periods =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() * 1000.0;
  EXPECT_EQ(task.max_inside.load(), 1) << "two cycles ran at once";
  EXPECT_GT(accepted.load(), 0u);
  EXPECT_EQ(loop.stats().here, accepted.load());
  EXPECT_EQ(task.here_cycles.load(), accepted.load());
  EXPECT_LE(static_cast<double>(accepted.load()), 4.0 * elapsed_periods + 5.0);
  EXPECT_FALSE(task.here_on_loop_thread.load());
  EXPECT_EQ(loop.stats().cycles, task.here_cycles.load() + task.loop_cycles.load());
}

// 100 Hz: while cycles run here the loop's ticks stay away; once the calls stop, the ticks
// come back on the loop thread (hold watchdogs and fades still get their cycles).
TEST(LoopRunHere, TicksComeBackWhenTheCallsStop) {
  HereTask task;
  common::LoopThread loop(task, 100.0, plain());
  loop.start();
  ASSERT_TRUE(eventually([&] { return task.run_cycle_here(); }, 10s));
  const std::uint64_t loop_before = task.loop_cycles.load();
  EXPECT_TRUE(eventually([&] { return task.loop_cycles.load() >= loop_before + 5; }, 10s));
  loop.request_stop();
  loop.join();
  EXPECT_GE(loop.stats().here, 1u);
  EXPECT_FALSE(task.here_on_loop_thread.load());
}

// Parks a cycle run here (until `release`) and records what the loop thread does meanwhile.
class ParkingTask final : public common::CyclicTask {
 public:
  void activate(std::int64_t) noexcept override {
    loop_tid.store(static_cast<long>(::gettid()), std::memory_order_relaxed);
  }
  void cycle(std::int64_t, const common::msg::LoopTiming&) noexcept override {
    if (deactivated.load()) cycle_after_deactivate.store(true);
    inside.store(true);
    if (cycle_runs_here()) {
      parked.store(true);
      while (!release.load()) std::this_thread::yield();
    }
    inside.store(false);
  }
  void deactivate(std::int64_t) noexcept override {
    if (inside.load()) deactivated_during_cycle.store(true);
    deactivated.store(true);
  }
  common::LoopWake* wake() noexcept override { return &stop_wake; }

  common::LoopWake stop_wake;
  std::atomic<long> loop_tid{0};
  std::atomic<bool> inside{false}, parked{false}, release{false}, deactivated{false};
  std::atomic<bool> deactivated_during_cycle{false}, cycle_after_deactivate{false};
};

// How often thread `tid` of this process has blocked (slept or waited) so far.
long voluntary_switches(long tid) {
  std::ifstream in("/proc/self/task/" + std::to_string(tid) + "/status");
  std::string key;
  long value = -1;
  while (in >> key) {
    if (key == "voluntary_ctxt_switches:") {
      in >> value;
      break;
    }
  }
  return value;
}

// A caller inside a cycle it runs here when the loop is asked to stop: the loop's final
// hand-off waits for that cycle to end (deactivate after it, never during it) and a call
// after the hand-off runs nothing. Ordered by flags the threads set, and by the loop thread's
// own progress (it has blocked 20 times since the stop: it waits, it is not merely slow), no
// sleeps. Kills dropping the shutdown's wait for cycles run here (the gate taken once more
// and the callers count: either alone still waits, and the gate alone keeps a late caller
// out, see RunsAtOnceOnTheCallerAndOnlyWhileTheLoopRuns).
TEST(LoopRunHere, ShutdownWaitsForACycleRunningHere) {
  ParkingTask task;
  common::LoopThread loop(task, 0.05, plain());  // period 20 s: no tick comes
  loop.start();
  std::atomic<bool> ran{false};
  std::thread caller([&] { ran.store(task.run_cycle_here()); });
  while (!task.parked.load()) std::this_thread::yield();
  const long tid = task.loop_tid.load();
  loop.request_stop();
  const long blocked = voluntary_switches(tid);
  ASSERT_GE(blocked, 0);
  while (!task.deactivated.load() && voluntary_switches(tid) < blocked + 20) {
    std::this_thread::yield();
  }
  EXPECT_FALSE(task.deactivated.load()) << "the loop deactivated the task during a cycle";
  EXPECT_FALSE(loop.finished());
  task.release.store(true);
  caller.join();
  loop.join();
  EXPECT_TRUE(ran.load());
  EXPECT_TRUE(task.deactivated.load());
  EXPECT_FALSE(task.deactivated_during_cycle.load());
  EXPECT_FALSE(task.run_cycle_here()) << "after the hand-off";
  EXPECT_FALSE(task.cycle_after_deactivate.load());
  EXPECT_EQ(loop.stats().here, 1u);
  EXPECT_EQ(loop.stats().cycles, 1u);
}

}  // namespace
