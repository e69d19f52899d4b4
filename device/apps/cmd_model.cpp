// `cdhd model`: IPK / statics / DPK for one pose or one set of lengths, as JSON.
#include "commands.hpp"

namespace cdhd::tool {
namespace {
int g_exit_code = 0;
}
int exit_code() { return g_exit_code; }
void set_exit_code(int code) { g_exit_code = code; }
void add_model_command(CLI::App&) {}
}  // namespace cdhd::tool
