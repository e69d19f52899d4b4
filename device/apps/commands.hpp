#pragma once
#include <CLI/CLI.hpp>

namespace cdhd::tool {
/// `cdhd model ...` (cmd_model.cpp).
void add_model_command(CLI::App& app);
/// `cdhd workspace ...` and `cdhd design ...` (cmd_workspace.cpp).
void add_workspace_commands(CLI::App& app);
/// Exit code set by the subcommand that ran (0 unless it failed).
int exit_code();
void set_exit_code(int code);
}  // namespace cdhd::tool
