#pragma once
// A binary's final JSON summary (--summary-file): one writer for every node, so that each
// summary names the project version and a failed write is reported the same way.
// Header-only: the includer links nlohmann_json.

#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "cdhd/common/version.hpp"

namespace cdhd::common {

/// Writes `summary` (an object; "version" is added when it has none) to `path`, indented, one
/// trailing newline. Returns false when the file cannot be written; the caller reports it.
template <class JsonT>
bool write_summary_file(const std::string& path, JsonT summary) {
  if (summary.is_object() && !summary.contains("version")) {
    summary["version"] = std::string(version());
  }
  std::ofstream out(path, std::ios::trunc);
  out << summary.dump(2) << "\n";
  return static_cast<bool>(out);
}

}  // namespace cdhd::common
