#pragma once
// JSON output of the `cdhd` subcommands: nlohmann-json with keys in insertion order, and the
// rule that no result is "ok" with a non-finite number in it.
#include <Eigen/Core>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

namespace cdhd::tool {

using Json = nlohmann::ordered_json;

/// Exit codes of the `cdhd` subcommands, in the one table of every executable (common/app.hpp):
/// a config error is 2 (common::App::run, guarded()), a result that is not ok is a runtime
/// answer (1), as a non-finite number in a result is.
inline constexpr int kExitOk = 0;
inline constexpr int kExitError = 1;      // an I/O or runtime error
inline constexpr int kExitConfig = 2;     // a config error (the field named)
inline constexpr int kExitNotOk = 1;      // a result that is not ok (status, centre outside)
inline constexpr int kExitNonFinite = 1;  // a non-finite number in a result

/// A vector (Eigen or std) as a JSON array, each entry times `scale`.
template <typename V>
Json json_vec(const V& v, double scale = 1.0) {
  Json a = Json::array();
  for (std::size_t i = 0; i < static_cast<std::size_t>(v.size()); ++i) {
    a.push_back(v[static_cast<Eigen::Index>(i)] * scale);
  }
  return a;
}

namespace detail {
inline void find_non_finite(const Json& j, const std::string& path,
                            std::vector<std::pair<std::string, int>>& found) {
  if (j.is_number_float()) {
    if (!std::isfinite(j.get<double>())) {
      for (auto& [p, n] : found) {
        if (p == path) {
          ++n;
          return;
        }
      }
      found.emplace_back(path, 1);
    }
  } else if (j.is_object()) {
    for (const auto& [k, v] : j.items())
      find_non_finite(v, path.empty() ? k : path + "." + k, found);
  } else if (j.is_array()) {
    // Numbers in an array are counted under the array's key; nested objects keep their index.
    for (std::size_t i = 0; i < j.size(); ++i) {
      const Json& v = j[i];
      find_non_finite(v, v.is_structured() ? path + "[" + std::to_string(i) + "]" : path, found);
    }
  }
}
}  // namespace detail

/// Where `j` holds non-finite numbers, e.g. "tensions_N (18 values), force_scale"; empty when
/// every number is finite.
inline std::string non_finite_summary(const Json& j) {
  std::vector<std::pair<std::string, int>> found;
  detail::find_non_finite(j, "", found);
  std::string s;
  for (const auto& [path, n] : found) {
    if (!s.empty()) s += ", ";
    s += path + (n > 1 ? " (" + std::to_string(n) + " values)" : "");
  }
  return s;
}

/// If `j` holds a non-finite number: sets "status" to "error" and "error" to a message naming
/// what is non-finite, and returns that message (else an empty string).
inline std::string mark_non_finite(Json& j) {
  const std::string where = non_finite_summary(j);
  if (where.empty()) return where;
  const std::string message = "non-finite result: " + where;
  j["status"] = "error";
  j["error"] = message;
  return message;
}

/// Pretty-printed, two-space indent (non-finite numbers print as null: mark them first).
inline std::string to_text(const Json& j) {
  return j.dump(2);
}

}  // namespace cdhd::tool
