#pragma once
// Bounded lock-free single-producer / single-consumer queue (ring buffer). Capacity is fixed
// at construction (the only allocation); push and pop are wait-free and real-time safe.
// Used for streams where every sample matters to the loop (operating-state commands),
// where LatestValue would keep only the newest.

#include <atomic>
#include <cstddef>
#include <memory>
#include <stdexcept>
#include <type_traits>

namespace cdhd::common {

template <typename T>
class SpscQueue {
  static_assert(std::is_trivially_copyable_v<T>, "SpscQueue needs a trivially copyable T");

 public:
  /// Configure time: allocates `capacity` slots. Throws std::invalid_argument (a logic_error:
  /// the capacity is the caller's constant or an option it has checked) for 0.
  explicit SpscQueue(std::size_t capacity)
      : capacity_(capacity + 1), slots_(std::make_unique<T[]>(capacity + 1)) {
    if (capacity == 0) throw std::invalid_argument("SpscQueue: capacity must be > 0");
  }

  /// Producer side. Returns false (and drops `value`) when full. Real-time safe.
  [[nodiscard]] bool push(const T& value) noexcept {
    const std::size_t head = head_.load(std::memory_order_relaxed);
    const std::size_t next = head + 1 == capacity_ ? 0 : head + 1;
    if (next == tail_.load(std::memory_order_acquire)) return false;
    slots_[head] = value;
    head_.store(next, std::memory_order_release);
    return true;
  }

  /// Consumer side. Returns false when empty. Real-time safe.
  [[nodiscard]] bool pop(T& out) noexcept {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_.load(std::memory_order_acquire)) return false;
    out = slots_[tail];
    tail_.store(tail + 1 == capacity_ ? 0 : tail + 1, std::memory_order_release);
    return true;
  }

  [[nodiscard]] std::size_t capacity() const noexcept { return capacity_ - 1; }

 private:
  std::size_t capacity_;
  std::unique_ptr<T[]> slots_;
  alignas(64) std::atomic<std::size_t> head_{0};  // producer-owned
  alignas(64) std::atomic<std::size_t> tail_{0};  // consumer-owned
};

}  // namespace cdhd::common
