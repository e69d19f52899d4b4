#pragma once
// Number-list parsing for the `cdhd` subcommands.
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace cdhd::tool {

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
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != token.size()) throw std::invalid_argument(option + ": '" + token + "' is not a number");
    if (!std::isfinite(v)) throw std::invalid_argument(option + ": '" + token + "' is not finite");
    out.push_back(v);
  }
  if (out.size() != n)
    throw std::invalid_argument(option + ": expected " + std::to_string(n) + " numbers, got " +
                                std::to_string(out.size()));
  return out;
}

}  // namespace cdhd::tool
