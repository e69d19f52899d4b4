#pragma once
// Futex wait / wake on a 32-bit atomic (Linux, process-private): the one place the project
// calls the futex syscall (the DDS publisher hand-off, LoopWake). Wake: one syscall, no
// lock, no heap.

#include <atomic>
#include <chrono>
#include <cstdint>

namespace cdhd::common {

/// Wakes one thread waiting on `word`.
void futex_wake(std::atomic<std::uint32_t>& word) noexcept;
/// Sleeps while `word` holds `expected`, at most `timeout` (may return early: re-check).
void futex_wait(std::atomic<std::uint32_t>& word, std::uint32_t expected,
                std::chrono::nanoseconds timeout) noexcept;
/// Sleeps while `word` holds `expected`, until CLOCK_MONOTONIC reaches `deadline_ns` (may
/// return early: re-check).
void futex_wait_until(std::atomic<std::uint32_t>& word, std::uint32_t expected,
                      std::int64_t deadline_ns) noexcept;

}  // namespace cdhd::common
