#pragma once
// "Did you mean": the nearest of the valid names to a mistyped one. One function for the
// command line (app.hpp: options and subcommands) and the config files (yaml_binding.cpp: keys
// and choices); each passes its own number of edits that still counts as a typo.

#include <algorithm>
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace cdhd::common {

/// Levenshtein distance between `a` and `b` (insert, delete, substitute: 1 each).
inline std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

/// The name in `names` nearest to `word` by edit distance if it is at most `max_edits` edits
/// away, else "". Ties go to the first in `names`.
inline std::string nearest_within(std::string_view word, const std::vector<std::string>& names,
                                  std::size_t max_edits) {
  const std::string* best = nullptr;
  std::size_t best_d = 0;
  for (const std::string& n : names) {
    const std::size_t d = edit_distance(word, n);
    if (best == nullptr || d < best_d) {
      best = &n;
      best_d = d;
    }
  }
  return best != nullptr && best_d <= max_edits ? *best : std::string{};
}

}  // namespace cdhd::common
