#pragma once
// Command-line checks every executable shares (CLI11, header-only): a number option must be
// finite and in its range; CLI::Range alone lets NaN through (every comparison is false).

#include <CLI/CLI.hpp>
#include <cmath>
#include <sstream>
#include <string>

namespace cdhd::common {

/// CLI11 check for a number option: finite and within [lo, hi] (CLI11's own Range lets NaN
/// through). CLI11 prefixes the message with the option's name.
inline CLI::Validator finite_in(double lo, double hi) {
  std::ostringstream desc;
  desc << "FINITE in [" << lo << ", " << hi << "]";
  return CLI::Validator(
      [lo, hi](std::string& input) -> std::string {
        double v = 0.0;
        if (!CLI::detail::lexical_cast(input, v) || !std::isfinite(v)) {
          return "'" + input + "' is not a finite number";
        }
        if (v < lo || v > hi) {
          std::ostringstream msg;
          msg << "'" << input << "' is out of range [" << lo << ", " << hi << "]";
          return msg.str();
        }
        return {};
      },
      desc.str());
}

}  // namespace cdhd::common
