#include "cdhd/common/stall_witness.hpp"

#include <time.h>
#include <unistd.h>

#include <algorithm>

#include "cdhd/common/clock.hpp"
#include "cdhd/common/realtime.hpp"

namespace cdhd::common {

StallWitness::StallWitness(const Options& options) : options_(options) {
  const long online = sysconf(_SC_NPROCESSORS_ONLN);
  const int cpus = online > 0 ? static_cast<int>(online) : 1;
  slots_ = std::vector<Slot>(static_cast<std::size_t>(cpus));
  for (Slot& s : slots_) s.gaps.resize(options_.capacity);
  threads_.reserve(slots_.size());
  for (int cpu = 0; cpu < cpus; ++cpu)
    threads_.emplace_back([this, cpu] { run(cpu, slots_[static_cast<std::size_t>(cpu)]); });
}

StallWitness::~StallWitness() {
  stop();
}

void StallWitness::stop() {
  running_.store(false);
  for (std::thread& t : threads_)
    if (t.joinable()) t.join();
}

void StallWitness::run(int cpu, Slot& slot) {
  const bool pinned = slots_.size() > 1 && pin_to_cpu(cpu) == 0;
  if (!pinned) pinned_.store(false);
  if (options_.priority <= 0 || set_fifo_priority(options_.priority) != 0) fifo_.store(false);
  const int my_cpu = pinned ? cpu : -1;
  std::int64_t last = monotonic_ns();
  const timespec one_ms{0, 1'000'000};
  while (running_.load(std::memory_order_relaxed)) {
    nanosleep(&one_ms, nullptr);
    const std::int64_t now = monotonic_ns();
    if (now - last > options_.threshold_ns) {
      const std::size_t n = slot.count.load(std::memory_order_relaxed);
      if (n < slot.gaps.size()) {
        slot.gaps[n] = Gap{last, now, my_cpu};
        slot.count.store(n + 1, std::memory_order_release);
      } else {
        slot.dropped.fetch_add(1, std::memory_order_relaxed);
      }
    }
    last = now;
  }
}

std::vector<StallWitness::Gap> StallWitness::gaps() const {
  std::vector<Gap> all;
  for (const Slot& s : slots_) {
    const std::size_t n = s.count.load(std::memory_order_acquire);
    all.insert(all.end(), s.gaps.begin(), s.gaps.begin() + static_cast<std::ptrdiff_t>(n));
  }
  std::sort(all.begin(), all.end(),
            [](const Gap& a, const Gap& b) { return a.from_ns < b.from_ns; });
  return all;
}

std::uint64_t StallWitness::dropped() const {
  std::uint64_t d = 0;
  for (const Slot& s : slots_) d += s.dropped.load();
  return d;
}

}  // namespace cdhd::common
