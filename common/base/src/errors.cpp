#include "cdhd/common/errors.hpp"

#include <cmath>
#include <sstream>

namespace cdhd::common {

namespace {
std::string number(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}
}  // namespace

void require_finite(const std::string& field, double v) {
  if (!std::isfinite(v)) throw ConfigError(field, "must be a finite number, not " + number(v));
}
void require_positive(const std::string& field, double v) {
  if (!(v > 0.0) || !std::isfinite(v))
    throw ConfigError(field, "must be a finite number > 0, not " + number(v));
}
void require_non_negative(const std::string& field, double v) {
  if (!(v >= 0.0) || !std::isfinite(v))
    throw ConfigError(field, "must be a finite number >= 0, not " + number(v));
}
void require_range(const std::string& field, double v, double lo, double hi) {
  if (!(v >= lo && v <= hi) || !std::isfinite(v)) {
    throw ConfigError(field, "must be a finite number in [" + number(lo) + ", " + number(hi) +
                                 "], not " + number(v));
  }
}

}  // namespace cdhd::common
