#pragma once
// Termination signals of every executable: SIGINT / SIGTERM are blocked in every thread and
// taken synchronously by main (no handler runs on the loop thread).

#include <chrono>
#include <csignal>

namespace cdhd::common {

/// Blocks SIGINT and SIGTERM for the calling thread and every thread it creates afterwards.
/// Call first in main, before any thread (DDS participant, loop thread) exists.
sigset_t block_termination_signals() noexcept;

/// Waits up to `timeout` for SIGINT / SIGTERM; returns the signal or 0.
int wait_termination_signal(const sigset_t& set, std::chrono::milliseconds timeout) noexcept;

}  // namespace cdhd::common
