#include "cdhd/common/version.hpp"

namespace cdhd::common {
const char* version() noexcept { return "0.1.0"; }
}  // namespace cdhd::common
