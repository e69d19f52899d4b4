#pragma once

namespace cdhd::common {
/// The stack's version string.
const char* version() noexcept;
}  // namespace cdhd::common
