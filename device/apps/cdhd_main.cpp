// `cdhd`: the device tool. Each subcommand lives in its own file under apps/ and registers
// itself here.
#include <CLI/CLI.hpp>
#include <exception>
#include <iostream>

#include "commands.hpp"

int main(int argc, char** argv) {
  CLI::App app{"cdhd: model, workspace and design tools for the 7-DOF cable haptic device"};
  app.require_subcommand(1);
  cdhd::tool::add_model_command(app);
  cdhd::tool::add_workspace_commands(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 1;
  }
  return cdhd::tool::exit_code();
}
