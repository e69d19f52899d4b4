// Names of the message enums (one to_string per enum) and the reason text helpers.
#include "cdhd/common/messages.hpp"

#include <algorithm>
#include <cstring>

namespace cdhd::common::msg {

namespace {
void copy_reason(std::array<char, kReasonLength + 1>& reason, std::string_view text) noexcept {
  const std::size_t n = std::min(text.size(), kReasonLength);
  std::memcpy(reason.data(), text.data(), n);
  reason[n] = '\0';
}
std::string_view view_reason(const std::array<char, kReasonLength + 1>& reason) noexcept {
  return std::string_view(reason.data(), ::strnlen(reason.data(), reason.size()));
}
}  // namespace

void OperatingState::set_reason(std::string_view text) noexcept {
  copy_reason(reason, text);
}
std::string_view OperatingState::reason_view() const noexcept {
  return view_reason(reason);
}
void NodeStatus::set_reason(std::string_view text) noexcept {
  copy_reason(reason, text);
}
std::string_view NodeStatus::reason_view() const noexcept {
  return view_reason(reason);
}

std::uint32_t device_id_for(std::string_view device_name) noexcept {
  std::uint32_t h = 2166136261u;  // FNV-1a, 32 bits
  for (const char ch : device_name) {
    h ^= static_cast<unsigned char>(ch);
    h *= 16777619u;
  }
  return h == 0 ? 1u : h;
}

std::string_view to_string(OperatingStateKind state) noexcept {
  switch (state) {
    case OperatingStateKind::kDisabled:
      return "DISABLED";
    case OperatingStateKind::kEnabled:
      return "ENABLED";
    case OperatingStateKind::kPaused:
      return "PAUSED";
    case OperatingStateKind::kFault:
      return "FAULT";
  }
  return "UNKNOWN";
}

std::string_view to_string(OperatingCommandKind command) noexcept {
  switch (command) {
    case OperatingCommandKind::kEnable:
      return "enable";
    case OperatingCommandKind::kDisable:
      return "disable";
    case OperatingCommandKind::kPause:
      return "pause";
    case OperatingCommandKind::kResume:
      return "resume";
    case OperatingCommandKind::kHome:
      return "home";
    case OperatingCommandKind::kClearFault:
      return "clear_fault";
  }
  return "unknown";
}

std::string_view to_string(SourceMode mode) noexcept {
  switch (mode) {
    case SourceMode::kUnused:
      return "unused";
    case SourceMode::kActive:
      return "active";
    case SourceMode::kFadingIn:
      return "fading_in";
    case SourceMode::kFadingOut:
      return "fading_out";
    case SourceMode::kLost:
      return "lost";
  }
  return "unknown";
}

std::string_view to_string(StateReason r) noexcept {
  switch (r) {
    case StateReason::kNone:
      return "none";
    case StateReason::kStartup:
      return "startup";
    case StateReason::kCommand:
      return "command";
    case StateReason::kPresenceLost:
      return "presence lost";
    case StateReason::kDeviceFault:
      return "device fault";
    case StateReason::kEncoderInvalid:
      return "encoder frames invalid";
    case StateReason::kEncoderJump:
      return "implausible encoder jump";
    case StateReason::kDpkNotConverged:
      return "direct kinematics did not converge";
    case StateReason::kDeviceWriteFailed:
      return "motor command refused";
    case StateReason::kTensionOutOfBounds:
      return "tension outside bounds";
    case StateReason::kHomed:
      return "homed";
    case StateReason::kHomingFailed:
      return "homing failed";
    case StateReason::kDurationElapsed:
      return "duration elapsed";
    case StateReason::kSecondMaster:
      return "another master on this device";
  }
  return "unknown";
}

std::string_view to_string(NodeKind kind) noexcept {
  switch (kind) {
    case NodeKind::kOther:
      return "other";
    case NodeKind::kEcho:
      return "echo";
    case NodeKind::kMapper:
      return "mapper";
    case NodeKind::kRobotSim:
      return "robot-sim";
    case NodeKind::kRobot:
      return "robot";
    case NodeKind::kVirtualEnv:
      return "virtual-env";
  }
  return "unknown";
}

std::string_view to_string(NodeState state) noexcept {
  switch (state) {
    case NodeState::kStarting:
      return "STARTING";
    case NodeState::kWaiting:
      return "WAITING";
    case NodeState::kActive:
      return "ACTIVE";
    case NodeState::kHolding:
      return "HOLDING";
    case NodeState::kFault:
      return "FAULT";
  }
  return "UNKNOWN";
}

}  // namespace cdhd::common::msg
