#pragma once
// The two clocks of the stack. Real-time safe (vDSO, no system call on Linux x86-64).
//
// - monotonic_ns(): CLOCK_MONOTONIC, for everything measured inside one process (loop
//   deadlines, ages, round trips from receive times).
// - wire_clock_ns(): CLOCK_REALTIME, the source timestamp carried on the wire
//   (SampleHeader::stamp_ns), comparable between hosts only when their clocks are synchronised.

#include <cstdint>
#include <ctime>

namespace cdhd::common {

inline constexpr std::int64_t kNsPerS = 1000000000;

/// CLOCK_MONOTONIC now, ns.
[[nodiscard]] inline std::int64_t monotonic_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * kNsPerS + ts.tv_nsec;
}

/// CLOCK_REALTIME now, ns since the epoch (the wire's source timestamp).
[[nodiscard]] inline std::uint64_t wire_clock_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * static_cast<std::uint64_t>(kNsPerS) +
         static_cast<std::uint64_t>(ts.tv_nsec);
}

/// ns -> timespec (for clock_nanosleep and sigtimedwait).
[[nodiscard]] inline timespec to_timespec(std::int64_t ns) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(ns / kNsPerS);
  ts.tv_nsec = static_cast<long>(ns % kNsPerS);
  return ts;
}

}  // namespace cdhd::common
