#pragma once
// Where the stack's shipped files (device configs, Fast DDS XML profiles, node configs,
// tools) are found at run time, so that a build tree and an installed prefix both work:
//   1. $CDHD_DEPLOY_DIR, when set;
//   2. <directory of the executable>/../share/cdhd (an install prefix: bin/ beside share/;
//      the build tree links build/share/cdhd to the source deploy/ folder);
// Nothing is compiled in from the source tree.

#include <string>

namespace cdhd::common {

/// The deploy directory. Throws ConfigError (CDHD_DEPLOY_DIR is not a directory) or, when none
/// exists, an Error saying where it looked.
std::string deploy_dir();
/// deploy_dir() + "/" + relative, e.g. deploy_file("dds/cdhd_profiles.xml").
std::string deploy_file(const std::string& relative);

}  // namespace cdhd::common
