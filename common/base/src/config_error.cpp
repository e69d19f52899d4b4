#include "cdhd/common/config_error.hpp"

#include <sstream>

namespace cdhd::common {

namespace {
std::string number(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}
}  // namespace

void require_finite(double v, const std::string& field) {
  if (!std::isfinite(v)) throw ConfigError(field, "must be a finite number, not " + number(v));
}
void require_positive(double v, const std::string& field) {
  if (!(v > 0.0) || !std::isfinite(v))
    throw ConfigError(field, "must be a finite number > 0, not " + number(v));
}
void require_non_negative(double v, const std::string& field) {
  if (!(v >= 0.0) || !std::isfinite(v))
    throw ConfigError(field, "must be a finite number >= 0, not " + number(v));
}
void require_in_range(double v, double lo, double hi, const std::string& field) {
  if (!(v >= lo && v <= hi)) {
    throw ConfigError(field,
                      "must be in [" + number(lo) + ", " + number(hi) + "], not " + number(v));
  }
}

}  // namespace cdhd::common
