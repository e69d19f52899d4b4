#pragma once
// A console's endpoints on one device's operating state (`cdhd state`, the SDK's state_client
// example): <device>/operating_state (transient local: the current state on matching) and
// <device>/status read, <device>/state_command written. Header-only over the DDS layer.

#include <chrono>
#include <map>
#include <string>
#include <thread>

#include "cdhd/common/dds.hpp"
#include "cdhd/common/messages.hpp"
#include "cdhd/common/topics.hpp"

namespace cdhd::common {

/// The state `command` leads to when the master accepts it: ENABLED for enable and resume,
/// PAUSED for pause, DISABLED for the others (home ends DISABLED and homed).
[[nodiscard]] constexpr msg::OperatingStateKind target_state(
    msg::OperatingCommandKind command) noexcept {
  using C = msg::OperatingCommandKind;
  using K = msg::OperatingStateKind;
  if (command == C::kEnable || command == C::kResume) return K::kEnabled;
  return command == C::kPause ? K::kPaused : K::kDisabled;
}

/// The state commands by their command-line names (enable, disable, pause, resume, home,
/// clear-fault).
inline const std::map<std::string, msg::OperatingCommandKind>& state_command_names() {
  using C = msg::OperatingCommandKind;
  static const std::map<std::string, C> names{
      {"enable", C::kEnable}, {"disable", C::kDisable}, {"pause", C::kPause},
      {"resume", C::kResume}, {"home", C::kHome},       {"clear-fault", C::kClearFault}};
  return names;
}

struct StateClient {
  Reader<cdhd::OperatingState> state_reader;
  Reader<cdhd::DeviceStatus> status_reader;
  Writer<cdhd::OperatingStateCommand> writer;
  msg::OperatingState state;  // the newest read (read())
  msg::DeviceStatus status;
  bool have_state = false, have_status = false;

  StateClient(Participant& participant, const std::string& device)
      : state_reader(participant, topics::topic_name(device, topics::kOperatingState),
                     topics::kOperatingState.reader_profile),
        status_reader(participant, topics::topic_name(device, topics::kStatus),
                      topics::kStatus.reader_profile),
        writer(participant, topics::topic_name(device, topics::kStateCommand),
               topics::kStateCommand.writer_profile) {}

  /// The newest state and status, when new ones came.
  void read() {
    have_state |= state_reader.read(0, state);
    have_status |= status_reader.read(0, status);
  }

  /// The writer matched a reader (the master's).
  [[nodiscard]] bool matched() const { return writer.stats().matched > 0; }

  /// Reads every 10 ms until the master's state and status are here and the command writer
  /// matched, at most `timeout`; true when all three are (have_state, have_status and
  /// matched() say which is missing).
  bool wait_for_master(std::chrono::duration<double> timeout) {
    const auto until = std::chrono::steady_clock::now() + timeout;
    while (true) {
      read();
      if (have_state && have_status && matched()) return true;
      if (std::chrono::steady_clock::now() >= until) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }

  /// Writes `command` for the device whose state was read (the master answers its own
  /// device id only); false when it could not be written.
  bool send(msg::OperatingCommandKind command, std::uint32_t issuer_id = 0) {
    msg::OperatingStateCommand c;
    c.device_id = state.device_id;
    c.issuer_id = issuer_id;
    c.command = command;
    return writer.write(c);
  }
};

}  // namespace cdhd::common
