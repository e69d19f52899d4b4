#pragma once
// Allocation trap for tests: counts every heap allocation (malloc family, and so every
// operator new) made by the calling thread while a trap is armed.

#include <cstddef>

namespace cdhd::test {

/// Arms the trap for the calling thread for the object's lifetime.
class AllocationTrap {
 public:
  AllocationTrap();
  ~AllocationTrap();
  AllocationTrap(const AllocationTrap&) = delete;
  AllocationTrap& operator=(const AllocationTrap&) = delete;

  /// Allocations seen on this thread since the trap was armed.
  [[nodiscard]] std::size_t count() const;

 private:
  std::size_t start_;
};

/// Total allocations made by the calling thread while any trap was armed.
std::size_t trapped_allocations();

}  // namespace cdhd::test
