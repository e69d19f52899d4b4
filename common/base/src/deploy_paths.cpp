#include "cdhd/common/deploy_paths.hpp"

#include <cstdlib>
#include <filesystem>
#include <string>

#include "cdhd/common/errors.hpp"

namespace cdhd::common {

namespace fs = std::filesystem;

std::string deploy_dir() {
  if (const char* env = std::getenv("CDHD_DEPLOY_DIR"); env != nullptr && *env != '\0') {
    if (!fs::is_directory(env)) {
      throw ConfigError("CDHD_DEPLOY_DIR", std::string("'") + env + "' is not a directory");
    }
    return env;
  }
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path candidate = exe.parent_path().parent_path() / "share" / "cdhd";
    if (fs::is_directory(candidate, ec)) return candidate.string();
    // A test or tool two levels down in the build tree (build/tests/x, build/remote/x).
    const fs::path up = exe.parent_path().parent_path().parent_path() / "share" / "cdhd";
    if (fs::is_directory(up, ec)) return up.string();
  }
  // An installation without its share/cdhd: a runtime error (exit 1), not a config error.
  throw Error("CDHD_DEPLOY_DIR",
              "deploy directory not found: set CDHD_DEPLOY_DIR, or run from an "
              "install prefix (bin/ beside share/cdhd) or the build tree (" +
                  (ec ? std::string("/proc/self/exe unreadable") : exe.string()) + ")");
}

std::string deploy_file(const std::string& relative) {
  return deploy_dir() + "/" + relative;
}

}  // namespace cdhd::common
