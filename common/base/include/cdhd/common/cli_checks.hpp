#pragma once
// Command-line checks every executable shares (CLI11, header-only): a number option must be
// finite and meet its requirement; CLI::Range alone lets NaN through (every comparison with
// NaN is false). CLI11 prefixes each failure with the option's name.

#include <CLI/CLI.hpp>
#include <cmath>
#include <sstream>
#include <string>
#include <utility>

namespace cdhd::common {

/// A finite number for which `ok(v)` holds; `requirement` says which ("a finite number > 0").
template <typename Ok>
CLI::Validator finite_number(std::string requirement, Ok ok) {
  return CLI::Validator(
      [requirement, ok](std::string& input) -> std::string {
        double v = 0.0;
        if (!CLI::detail::lexical_cast(input, v)) return "not a number: '" + input + "'";
        if (!std::isfinite(v) || !ok(v)) return "must be " + requirement + ", got '" + input + "'";
        return {};
      },
      requirement);
}

/// A finite number in [lo, hi].
inline CLI::Validator finite_in(double lo, double hi) {
  std::ostringstream requirement;
  requirement << "a finite number in [" << lo << ", " << hi << "]";
  return finite_number(requirement.str(), [lo, hi](double v) { return v >= lo && v <= hi; });
}

}  // namespace cdhd::common
