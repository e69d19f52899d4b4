#pragma once
// A witness of machine stalls: one thread per CPU, pinned and SCHED_FIFO, that sleeps 1 ms
// at a time and records every wake-up later than a threshold. A loop stall of a node that a
// witness on the same machine saw at the same time is the machine's (a virtual CPU
// descheduled by its host, a throttled CPU), not the node's: cdhd-launch uses it to tell
// the two apart in its report.

#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

namespace cdhd::common {

class StallWitness {
 public:
  struct Gap {
    std::int64_t from_ns;  // monotonic_ns() of the last wake-up before the gap
    std::int64_t to_ns;    // monotonic_ns() of the late wake-up
    int cpu;               // the CPU the witness thread was pinned to (-1: not pinned)
  };
  struct Options {
    std::int64_t threshold_ns = 20'000'000;  // a wake-up this late is a gap
    int priority = 1;                        // SCHED_FIFO priority (0: SCHED_OTHER)
    std::size_t capacity = 4096;             // gaps kept per CPU (the rest are counted)
  };

  /// Starts one witness thread per online CPU. What the real-time set-up achieved is in
  /// fifo() and pinned().
  explicit StallWitness(const Options& options);
  StallWitness() : StallWitness(Options{}) {}
  ~StallWitness();
  StallWitness(const StallWitness&) = delete;
  StallWitness& operator=(const StallWitness&) = delete;

  /// Stops the threads (idempotent). gaps() is complete after it.
  void stop();
  /// The gaps seen so far, every CPU's, ordered by from_ns.
  std::vector<Gap> gaps() const;
  /// Gaps beyond the capacity (seen, not kept).
  std::uint64_t dropped() const;
  bool fifo() const { return fifo_.load(); }
  bool pinned() const { return pinned_.load(); }
  int threads() const { return static_cast<int>(threads_.size()); }

 private:
  struct Slot {
    std::vector<Gap> gaps;  // preallocated to capacity
    std::atomic<std::size_t> count{0};
    std::atomic<std::uint64_t> dropped{0};
  };
  void run(int cpu, Slot& slot);

  Options options_;
  std::atomic<bool> running_{true};
  std::atomic<bool> fifo_{true}, pinned_{true};
  std::vector<Slot> slots_;
  std::vector<std::thread> threads_;
};

}  // namespace cdhd::common
