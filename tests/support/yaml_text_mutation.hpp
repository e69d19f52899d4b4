#pragma once
// Text-level helpers of the config fuzz tests (tests/device/test_geometry_fuzz.cpp,
// tests/master/test_master_config_fuzz.cpp): the YAML text is mutated as lines and tokens so
// that the loader sees malformed input too, not only well-formed trees.

#include <cctype>
#include <cmath>
#include <cstddef>
#include <fstream>
#include <iterator>
#include <regex>
#include <string>
#include <utility>
#include <vector>

namespace cdhd::test {

inline std::string read_file(const std::string& path) {
  std::ifstream in(path);
  return {std::istreambuf_iterator<char>(in), {}};
}

/// Finite and in [lo, hi].
inline bool in(double v, double lo, double hi) {
  return std::isfinite(v) && v >= lo && v <= hi;
}

inline std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start < text.size()) {
    const std::size_t end = text.find('\n', start);
    out.push_back(text.substr(start, end == std::string::npos ? std::string::npos : end - start));
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return out;
}

inline std::string joined(const std::vector<std::string>& lines) {
  std::string s;
  for (const auto& l : lines) s += l + "\n";
  return s;
}

/// Positions and lengths of every number token outside comments.
inline std::vector<std::pair<std::size_t, std::size_t>> numbers_in(const std::string& text) {
  std::vector<std::pair<std::size_t, std::size_t>> out;
  static const std::regex number(R"(-?[0-9]+(\.[0-9]+)?(e-?[0-9]+)?)");
  std::size_t offset = 0;
  for (const auto& line : lines_of(text)) {
    const std::string code = line.substr(0, line.find('#'));
    for (auto it = std::sregex_iterator(code.begin(), code.end(), number);
         it != std::sregex_iterator(); ++it) {
      const auto pos = static_cast<std::size_t>(it->position());
      if (pos > 0 && (std::isalnum(static_cast<unsigned char>(code[pos - 1])) ||
                      code[pos - 1] == '_' || code[pos - 1] == '.'))
        continue;  // digits inside a name or a file name (default.yaml)
      out.emplace_back(offset + pos, static_cast<std::size_t>(it->length()));
    }
    offset += line.size() + 1;
  }
  return out;
}

/// "  key: value  # comment" (also "  - key: value"): the position and length of `value`.
inline std::vector<std::pair<std::size_t, std::size_t>> scalar_values_in(const std::string& text) {
  std::vector<std::pair<std::size_t, std::size_t>> out;
  static const std::regex kv(R"(^(\s*(- )?[A-Za-z_][A-Za-z0-9_]*: )([^#\[\s][^#]*?)\s*(#.*)?$)");
  std::size_t offset = 0;
  for (const auto& line : lines_of(text)) {
    std::smatch m;
    if (std::regex_match(line, m, kv))
      out.emplace_back(offset + static_cast<std::size_t>(m.position(3)),
                       static_cast<std::size_t>(m.length(3)));
    offset += line.size() + 1;
  }
  return out;
}

inline bool is_key_line(const std::string& line) {
  static const std::regex key(R"(^\s*[A-Za-z_][A-Za-z0-9_]*:.*)");
  return std::regex_match(line, key);
}

}  // namespace cdhd::test
