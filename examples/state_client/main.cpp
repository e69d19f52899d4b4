// state_client: sends one <device>/state_command (enable, disable, pause, resume, home,
// clear-fault) and waits for <device>/operating_state to confirm it. A refusal shows as the
// master's commands_refused counter rising on <device>/status with the state unchanged.
// Exit: 0 confirmed, 2 refused, 3 no answer in time, 1 no master.
#include <CLI/CLI.hpp>
#include <cdhd/common/dds.hpp>
#include <cdhd/common/dds_cli.hpp>
#include <cdhd/common/state_client.hpp>
#include <cdhd/common/topics.hpp>
#include <cdhd/common/version.hpp>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <thread>

namespace cc = cdhd::common;
using cc::msg::OperatingCommandKind;
using cc::msg::OperatingStateKind;

int main(int argc, char** argv) {
  // The SDK's profiles unless $CDHD_DDS_PROFILES names others (or --profiles-file does).
  ::setenv("CDHD_DDS_PROFILES", CDHD_SDK_PROFILES_FILE, 0);
  // The SDK's start-up layer (docs/config.md, "Command line").
  cc::App start("state_client",
                "state_client: command the master's operating state (cdhd SDK example)");
  CLI::App& app = start.cli();
  cc::DdsCli dds;
  cc::add_dds_options(start, dds);
  std::string device = "cdhd";
  OperatingCommandKind command = OperatingCommandKind::kDisable;
  std::string command_name;
  double timeout_s = 5.0;
  const std::map<std::string, OperatingCommandKind>& names = cc::state_command_names();
  app.add_option("command", command_name, "enable, disable, pause, resume, home, clear-fault")
      ->required()
      ->check(CLI::IsMember(names));
  cc::add_device_name(start, device)->capture_default_str();
  app.add_option("--timeout", timeout_s, "wait this long for the answer [s]")
      ->capture_default_str();
  if (const int rc = start.parse(argc, argv); rc >= 0) return rc;
  command = names.at(command_name);

  cc::Participant participant(cc::participant_options(dds, "state_client"));
  cc::StateClient client(participant, device);
  const auto wait = std::chrono::duration<double>(timeout_s);
  if (!client.wait_for_master(wait)) {
    std::fprintf(stderr, "state_client: no master on %s (domain %u)\n", device.c_str(),
                 participant.domain_id());
    return cc::code(cc::Exit::kPeerTimeout);
  }
  const cc::msg::OperatingState& s = client.state;
  const std::uint64_t refused_before = client.status.counters.commands_refused;
  const OperatingStateKind want = cc::target_state(command);
  (void)client.send(command);
  const auto answer_until = std::chrono::steady_clock::now() + wait;
  while (std::chrono::steady_clock::now() < answer_until) {
    client.read();
    const bool done = command == OperatingCommandKind::kHome
                          ? s.reason_code == cc::msg::StateReason::kHomed
                          : s.state == want;
    if (done || client.status.counters.commands_refused > refused_before) {
      std::printf("%s: %s, state %s (%s)\n", std::string(cc::msg::to_string(command)).c_str(),
                  done ? "confirmed" : "refused", std::string(cc::msg::to_string(s.state)).c_str(),
                  std::string(s.reason_view()).c_str());
      return done ? 0 : cc::code(cc::Exit::kRefused);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::printf("%s: no answer\n", std::string(cc::msg::to_string(command)).c_str());
  return cc::code(cc::Exit::kPeerTimeout);
}
