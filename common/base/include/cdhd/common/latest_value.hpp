#pragma once
// Lock-free single-writer / single-reader exchange of the latest value (triple buffer).
// The writer never waits for the reader and the reader always gets the newest complete
// value: used between DDS threads and the 1 kHz loop. Real-time safe on both sides.

#include <array>
#include <atomic>
#include <cstdint>
#include <type_traits>

namespace cdhd::common {

template <typename T>
class LatestValue {
  static_assert(std::is_trivially_copyable_v<T>, "LatestValue needs a trivially copyable T");

 public:
  LatestValue() = default;

  /// Writer side (one thread). Real-time safe, wait-free. Returns true when it replaced a
  /// value the reader had not read (that one is lost).
  bool write(const T& value) noexcept {
    slots_[back_] = value;
    const std::uint8_t prev =
        middle_.exchange(static_cast<std::uint8_t>(back_ | kFresh), std::memory_order_acq_rel);
    back_ = prev & kIndex;
    return (prev & kFresh) != 0;
  }

  /// Reader side (one thread). Returns true and fills `out` if a value newer than the last
  /// read was written. Real-time safe, wait-free.
  bool read(T& out) noexcept {
    if ((middle_.load(std::memory_order_relaxed) & kFresh) == 0) return false;
    const std::uint8_t prev = middle_.exchange(front_, std::memory_order_acq_rel);
    front_ = prev & kIndex;
    out = slots_[front_];
    return true;
  }

  /// Whether an unread value is waiting (reader side).
  [[nodiscard]] bool fresh() const noexcept {
    return (middle_.load(std::memory_order_acquire) & kFresh) != 0;
  }

 private:
  static constexpr std::uint8_t kFresh = 0x4;
  static constexpr std::uint8_t kIndex = 0x3;
  std::array<T, 3> slots_{};
  std::uint8_t back_ = 0;   // writer-owned
  std::uint8_t front_ = 2;  // reader-owned
  std::atomic<std::uint8_t> middle_{1};
};

}  // namespace cdhd::common
