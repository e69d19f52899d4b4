#pragma once
// Command-line checks every executable shares (CLI11, header-only): a number option must be
// finite and in its range; CLI::Range alone lets NaN through (every comparison is false).

#include <CLI/CLI.hpp>
#include <cmath>
#include <sstream>
#include <string>

namespace cdhd::common {

/// A finite number in [lo, hi]; the error names the range (CLI11 adds the option).
inline CLI::Validator finite_in(double lo, double hi) {
  std::ostringstream name;
  name << "FINITE in [" << lo << ", " << hi << "]";
  return CLI::Validator(
      [lo, hi](std::string& text) -> std::string {
        double v = 0.0;
        std::size_t used = 0;
        try {
          v = std::stod(text, &used);
        } catch (const std::exception&) {
          return "'" + text + "' is not a number";
        }
        if (used != text.size()) return "'" + text + "' is not a number";
        if (!std::isfinite(v)) return "'" + text + "' is not finite";
        if (v < lo || v > hi) {
          std::ostringstream s;
          s << v << " is outside [" << lo << ", " << hi << "]";
          return s.str();
        }
        return {};
      },
      name.str());
}

}  // namespace cdhd::common
