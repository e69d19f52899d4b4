// `cdhd workspace` and `cdhd design`: filled in by the workspace issue.
#include "commands.hpp"

namespace cdhd::tool {
void add_workspace_commands(CLI::App&) {}
}  // namespace cdhd::tool
