#pragma once
// Number-list parsing for the `cdhd` subcommands.
#include <CLI/CLI.hpp>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "cdhd/common/cli_checks.hpp"
#include "cdhd/common/errors.hpp"

namespace cdhd::tool {

/// Largest magnitude of a length on the command line (mm): beyond it a pose, a cable length or
/// a centre is absurd for this device (100 m), not a request to compute with it.
inline constexpr double kMaxLengthMm = 1e5;

/// Parses "a,b,c" or "a b c" into exactly n finite numbers; errors name the option.
inline std::vector<double> parse_numbers(const std::string& text, std::size_t n,
                                         const std::string& option) {
  std::string s = text;
  for (char& c : s)
    if (c == ',') c = ' ';
  std::istringstream in(s);
  std::vector<double> out;
  std::string token;
  while (in >> token) {
    std::size_t used = 0;
    double v = 0;
    try {
      v = std::stod(token, &used);
    } catch (const std::out_of_range&) {
      throw common::ConfigError(option, "'" + token + "' is not finite");
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != token.size()) throw common::ConfigError(option, "'" + token + "' is not a number");
    if (!std::isfinite(v)) throw common::ConfigError(option, "'" + token + "' is not finite");
    out.push_back(v);
  }
  if (out.size() != n)
    throw common::ConfigError(
        option, "expected " + std::to_string(n) + " numbers, got " + std::to_string(out.size()));
  return out;
}

/// As parse_numbers, every value also within [lo, hi] (errors name the option).
inline std::vector<double> parse_numbers(const std::string& text, std::size_t n,
                                         const std::string& option, double lo, double hi) {
  auto out = parse_numbers(text, n, option);
  for (double v : out) {
    if (v < lo || v > hi) {
      std::ostringstream msg;
      msg << v << " is out of range [" << lo << ", " << hi << "]";
      throw common::ConfigError(option, msg.str());
    }
  }
  return out;
}

/// CLI11 check for a number option: finite and within [lo, hi] (the base's, shared by every
/// executable).
using common::finite_in;

}  // namespace cdhd::tool
