// Sees every heap allocation: libstdc++'s operator new and Eigen's aligned allocator both go
// through malloc. Normal builds interpose the glibc malloc family in the test executable;
// sanitizer builds (whose runtime owns malloc) use the sanitizer's allocation hook instead.

#include "alloc_trap.hpp"

#include <cerrno>
#include <cstddef>
#include <cstdlib>

#if defined(__SANITIZE_ADDRESS__)
extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*)(const volatile void*,
                                                                  std::size_t),
                                                         void (*)(const volatile void*));
#else
extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t n, std::size_t size);
void* __libc_realloc(void* ptr, std::size_t size);
void* __libc_memalign(std::size_t alignment, std::size_t size);
}
#endif

namespace {
thread_local int armed_depth = 0;
thread_local std::size_t trapped = 0;

inline void note() {
  if (armed_depth > 0) ++trapped;
}
}  // namespace

#if defined(__SANITIZE_ADDRESS__)
namespace {
void on_malloc(const volatile void*, std::size_t) {
  note();
}
void on_free(const volatile void*) {}
[[maybe_unused]] const int hooks_installed =
    __sanitizer_install_malloc_and_free_hooks(on_malloc, on_free);
}  // namespace
#else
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
#endif

namespace cdhd::test {

AllocationTrap::AllocationTrap() : start_(trapped) {
  ++armed_depth;
}
AllocationTrap::~AllocationTrap() {
  --armed_depth;
}
std::size_t AllocationTrap::count() const {
  return trapped - start_;
}
std::size_t trapped_allocations() {
  return trapped;
}

}  // namespace cdhd::test
