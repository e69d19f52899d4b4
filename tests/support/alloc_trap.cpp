// Interposes the glibc malloc family in the test executable. libstdc++'s operator new and
// Eigen's aligned allocator both go through malloc, so every heap allocation is seen.

#include "alloc_trap.hpp"

#include <cerrno>
#include <cstddef>
#include <cstdlib>

extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t n, std::size_t size);
void* __libc_realloc(void* ptr, std::size_t size);
void* __libc_memalign(std::size_t alignment, std::size_t size);
}

namespace {
thread_local int armed_depth = 0;
thread_local std::size_t trapped = 0;

inline void note() {
  if (armed_depth > 0) ++trapped;
}
}  // namespace

extern "C" {
void* malloc(std::size_t size) {
  note();
  return __libc_malloc(size);
}
void* calloc(std::size_t n, std::size_t size) {
  note();
  return __libc_calloc(n, size);
}
void* realloc(void* ptr, std::size_t size) {
  note();
  return __libc_realloc(ptr, size);
}
void* memalign(std::size_t alignment, std::size_t size) {
  note();
  return __libc_memalign(alignment, size);
}
void* aligned_alloc(std::size_t alignment, std::size_t size) {
  note();
  return __libc_memalign(alignment, size);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t size) {
  note();
  void* p = __libc_memalign(alignment, size);
  if (p == nullptr) return ENOMEM;
  *out = p;
  return 0;
}
}

namespace cdhd::test {

AllocationTrap::AllocationTrap() : start_(trapped) { ++armed_depth; }
AllocationTrap::~AllocationTrap() { --armed_depth; }
std::size_t AllocationTrap::count() const { return trapped - start_; }
std::size_t trapped_allocations() { return trapped; }

}  // namespace cdhd::test
