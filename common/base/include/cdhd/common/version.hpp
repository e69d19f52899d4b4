#pragma once
// The project version (project(cdhd VERSION ...) in the top-level CMakeLists.txt, through the
// generated <cdhd/common/version_config.hpp>): `--version` on every binary and the "version"
// key of every JSON summary. A new binary calls add_version_flag(app, "<name>") and puts
// version() into its summary.

#include <CLI/CLI.hpp>
#include <cstdio>
#include <string>
#include <string_view>

#include "cdhd/common/version_config.hpp"

namespace cdhd::common {

/// "MAJOR.MINOR.PATCH", e.g. "0.4.0".
inline constexpr std::string_view version() noexcept {
  return CDHD_VERSION;
}

/// "<program> <version>", the text --version prints.
inline std::string version_line(std::string_view program) {
  std::string line(program);
  line.append(" ").append(version());
  return line;
}

/// Adds --version to a CLI11 app: prints "<program> <version>" and exits 0 without running.
inline void add_version_flag(CLI::App& app, std::string_view program) {
  app.set_version_flag("--version", version_line(program), "print the version and exit");
}

/// For a binary without CLI11 (the Google Benchmark ones): when an argument is --version,
/// prints the version line and returns true (the caller exits 0 without running anything).
inline bool print_version_if_asked(int argc, char** argv, std::string_view program) {
  for (int i = 1; i < argc; ++i) {
    if (std::string_view(argv[i]) == "--version") {
      std::printf("%s\n", version_line(program).c_str());
      return true;
    }
  }
  return false;
}

}  // namespace cdhd::common
