// Sanitizer builds only (CDHD_SANITIZE, linked into every target): the one vendor report
// AddressSanitizer cannot suppress by name.
//
// Fast DDS 2.9.1 (libfastrtps.so.2.9, Debian bookworm) frees its RTPSReader / RTPSWriter
// objects with a sized operator delete whose size is not the size it allocated: ASan reports
// a new-delete-type-mismatch on every endpoint deletion (hundreds per test binary). The
// runtime of GCC 12 has no suppression for that report (its suppressions file matches
// interceptors, libraries and ODR violations only; the only switch is the global
// new_delete_type_mismatch=0, which would also hide ours). So the sized delete is
// interposed here: a call from inside libfastrtps goes to the unsized delete (the block is
// still freed, poisoned and checked for double frees, only its size is not compared), every
// other call (our code) to the runtime's sized delete, size checked as before.
#include <dlfcn.h>
#include <link.h>

#include <cstddef>
#include <cstring>
#include <new>

namespace {

using SizedDelete = void (*)(void*, std::size_t) noexcept;

bool called_from_fastdds(const void* return_address) noexcept {
  dl_find_object found;
  if (_dl_find_object(const_cast<void*>(return_address), &found) != 0) return false;
  const link_map* map = found.dlfo_link_map;
  return map != nullptr && map->l_name != nullptr &&
         std::strstr(map->l_name, "/libfastrtps.so") != nullptr;
}

SizedDelete runtime_sized_delete() noexcept {
  static const SizedDelete next =
      reinterpret_cast<SizedDelete>(dlsym(RTLD_NEXT, "_ZdlPvm"));  // the sanitizer's
  return next;
}

}  // namespace

// Only the sized form is replaced: the unsized one stays the sanitizer's.
#pragma GCC diagnostic ignored "-Wsized-deallocation"
void operator delete(void* p, std::size_t size) noexcept {
  const SizedDelete sized = runtime_sized_delete();
  if (sized == nullptr || called_from_fastdds(__builtin_return_address(0))) {
    ::operator delete(p);
    return;
  }
  sized(p, size);
}
