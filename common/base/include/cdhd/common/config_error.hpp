#pragma once
// Configuration errors and the checks every config value goes through. A ConfigError names
// the field ("loop.rate_hz", "sources[1].gain") and the reason; configure time only.

#include <cmath>
#include <stdexcept>
#include <string>

namespace cdhd::common {

class ConfigError : public std::runtime_error {
 public:
  ConfigError(const std::string& field, const std::string& reason)
      : std::runtime_error(field + ": " + reason), field_(field), reason_(reason) {}
  [[nodiscard]] const std::string& field() const { return field_; }
  [[nodiscard]] const std::string& reason() const { return reason_; }

 private:
  std::string field_;
  std::string reason_;
};

/// "a finite number in [lo, hi]" style checks; each throws ConfigError naming `field`.
void require_finite(double v, const std::string& field);
void require_positive(double v, const std::string& field);      // finite and > 0
void require_non_negative(double v, const std::string& field);  // finite and >= 0
void require_in_range(double v, double lo, double hi,
                      const std::string& field);  // finite, [lo, hi]

}  // namespace cdhd::common
