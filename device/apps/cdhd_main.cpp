// `cdhd`: the device tool. Each subcommand lives in its own file under apps/ and registers
// itself here. `cdhd topic ...` and `cdhd state ...` need DDS, which this tool does not link:
// like git, they run the sibling executable `cdhd-topic` (next to this one, else on PATH).
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cdhd/common/app.hpp>
#include <cerrno>
#include <cstring>
#include <exception>
#include <filesystem>
#include <iostream>
#include <string>
#include <string_view>
#include <vector>

#include "commands.hpp"

namespace {

/// Runs `cdhd-topic <argv[1]> <argv[2]> ...` in place of this process; returns only on error.
int exec_topic_tool(int argc, char** argv) {
  std::vector<std::string> candidates;
  std::error_code ec;
  const auto self = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) candidates.push_back((self.parent_path() / "cdhd-topic").string());
  std::vector<char*> args;
  for (int i = 0; i < argc; ++i) args.push_back(argv[i]);
  args.push_back(nullptr);
  for (const auto& path : candidates) {
    if (::access(path.c_str(), X_OK) == 0) {
      args[0] = const_cast<char*>(path.c_str());
      ::execv(path.c_str(), args.data());
      std::cerr << "cdhd: cannot run " << path << ": " << std::strerror(errno) << "\n";
      return 1;
    }
  }
  static char name[] = "cdhd-topic";
  args[0] = name;
  ::execvp(name, args.data());  // on PATH
  std::cerr << "cdhd: `cdhd " << argv[1]
            << "` needs the cdhd-topic executable (DDS topic tools), found neither next to "
            << (candidates.empty() ? std::string("cdhd") : candidates.front()) << " nor on PATH\n";
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc > 1 && (std::string_view(argv[1]) == "topic" || std::string_view(argv[1]) == "state")) {
    return exec_topic_tool(argc, argv);
  }
  cdhd::common::App start(
      "cdhd", "cdhd: model, workspace and design tools for the 7-DOF cable haptic device");
  CLI::App& app = start.cli();
  // A config error of a subcommand (it runs during the parse) is exit 2, any other error 1.
  return start.run([&] {
    app.require_subcommand(1);
    // The defaults name shipped configs: a missing deploy directory throws here already.
    cdhd::tool::add_model_command(app);
    cdhd::tool::add_workspace_commands(app);
    // Listed for --help; run by cdhd-topic (above).
    app.add_subcommand("topic", "list | echo | hz | info TOPIC: the DDS topics (runs cdhd-topic)");
    app.add_subcommand("state",
                       "enable | disable | pause | resume | home | clear-fault --device-name NAME: "
                       "command a master (runs cdhd-topic)");
    if (const int rc = start.parse(argc, argv); rc >= 0) return rc;
    return cdhd::tool::exit_code();
  });
}
