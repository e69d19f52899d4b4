#pragma once
// Command-line checks every executable shares (CLI11, header-only): a number option must be
// finite and meet its requirement; CLI::Range alone lets NaN through (every comparison with
// NaN is false). CLI11 prefixes each failure with the option's name.
//
// Wrong-unit checks: node CLIs take SI lengths (m), the model tool millimetres; a value that is
// obviously in the other unit (a 40 mm anchor typed as 40 m, a 0.35 m cable length typed as
// 0.35 mm) gets a warning naming the option, the value read and what it looks like. The
// checks return the warning text ("" when the value is plausible); the caller logs it.

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <span>
#include <sstream>
#include <string>
#include <string_view>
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

namespace detail {
inline std::string join_values(std::span<const double> values) {
  std::ostringstream os;
  for (std::size_t i = 0; i < values.size(); ++i) os << (i == 0 ? "" : ",") << values[i];
  return os.str();
}
inline double max_abs(std::span<const double> values) {
  double m = 0.0;
  for (const double v : values) m = std::max(m, std::abs(v));
  return m;
}
}  // namespace detail

/// A length option in metres (SI: node CLIs) whose largest |component| exceeds
/// `plausible_max_m` (e.g. 2 m for a point near a desktop device) looks like millimetres:
/// returns the warning, or "" when plausible.
inline std::string metres_look_like_millimetres(std::string_view option,
                                                std::span<const double> values_m,
                                                double plausible_max_m) {
  const double m = detail::max_abs(values_m);
  if (!(m > plausible_max_m)) return {};
  std::ostringstream os;
  os << option << " " << detail::join_values(values_m) << " is in metres (SI): |" << m
     << "| m is more than " << plausible_max_m << " m; did you give millimetres? ("
     << detail::join_values(values_m) << " mm = ";
  for (std::size_t i = 0; i < values_m.size(); ++i) os << (i == 0 ? "" : ",") << values_m[i] / 1000;
  os << " m)";
  return os.str();
}
inline std::string metres_look_like_millimetres(std::string_view option, double value_m,
                                                double plausible_max_m) {
  return metres_look_like_millimetres(option, std::span<const double>(&value_m, 1),
                                      plausible_max_m);
}

/// A length option in millimetres (the model tool) whose values are not all zero but all
/// smaller in magnitude than `plausible_min_mm` (e.g. 5 mm for a cable length, 1 mm for a
/// position) looks like metres: returns the warning, or "" when plausible.
inline std::string millimetres_look_like_metres(std::string_view option,
                                                std::span<const double> values_mm,
                                                double plausible_min_mm) {
  const double m = detail::max_abs(values_mm);
  if (!(m > 0.0 && m < plausible_min_mm)) return {};
  std::ostringstream os;
  os << option << " " << detail::join_values(values_mm) << " is in millimetres: every value is "
     << "below " << plausible_min_mm << " mm; did you give metres? ("
     << detail::join_values(values_mm) << " m = ";
  for (std::size_t i = 0; i < values_mm.size(); ++i)
    os << (i == 0 ? "" : ",") << values_mm[i] * 1000;
  os << " mm)";
  return os.str();
}

}  // namespace cdhd::common
