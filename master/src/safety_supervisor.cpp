// Operating state machine and fault decisions of the haptic loop.
#include "cdhd/master/safety_supervisor.hpp"

#include <cmath>

namespace cdhd::master {

using Kind = msg::OperatingStateKind;
using Command = msg::OperatingCommandKind;
using Reason = msg::StateReason;

SafetySupervisor::SafetySupervisor(const SupervisorConfig& config, device::Device& device, LoopIo& io,
                                   EventLog& events, msg::LoopCounters& counters)
    : config_(config),
      device_(device),
      io_(io),
      events_(events),
      counters_(counters),
      fault_hold_ns_(static_cast<std::int64_t>(std::llround(config.fault_hold_s * 1e9))) {}

void SafetySupervisor::emit(LoopEventKind kind, std::int64_t now_ns, std::uint8_t code) noexcept {
  LoopEvent e;
  e.stamp_ns = now_ns;
  e.kind = kind;
  e.state = state_;
  e.reason = reason_;
  e.code = code;
  e.device_faults = device_.faults();
  events_.emit(e);
}

void SafetySupervisor::publish(std::int64_t now_ns) noexcept {
  msg::OperatingState& s = published_;
  s.header.stamp_ns = 0;  // the writer stamps it with the wire clock
  s.state = state_;
  s.reason_code = reason_;
  s.homed = true;  // the simulated device needs no homing run (the device lifecycle reports it)
  s.device_faults = device_.faults();
  s.transitions = counters_.transitions;
  s.set_reason(msg::to_string(reason_));
  (void)now_ns;
  io_.post_state(s);
}

void SafetySupervisor::transition(Kind to, Reason why, std::int64_t now_ns) noexcept {
  state_ = to;
  reason_ = why;
  ++counters_.transitions;
  publish(now_ns);
  emit(LoopEventKind::kStateChanged, now_ns);
}

void SafetySupervisor::fault(Reason why, std::int64_t now_ns) noexcept {
  if (state_ == Kind::kFault) return;  // the first cause stays the reason
  fault_since_ns_ = now_ns;
  drives_off_ = false;
  transition(Kind::kFault, why, now_ns);
}

bool SafetySupervisor::power_on() noexcept {
  if (!device_.enabled() && device_.enable() != device::DeviceStatus::kOk) return false;
  drives_off_ = false;
  return true;
}

void SafetySupervisor::activate(std::int64_t now_ns) noexcept {
  publish(now_ns);
  if (device_.enable() != device::DeviceStatus::kOk) fault(Reason::kDeviceFault, now_ns);
}

void SafetySupervisor::deactivate(std::int64_t now_ns, Reason why) noexcept {
  device_.disable();
  drives_off_ = true;
  if (state_ == Kind::kEnabled || state_ == Kind::kPaused) transition(Kind::kDisabled, why, now_ns);
}

bool SafetySupervisor::apply(const msg::OperatingStateCommand& cmd, const MeasurementState& m,
                             std::int64_t now_ns) noexcept {
  ++counters_.commands;
  bool refused = false;
  bool starts = false;
  switch (cmd.command) {
    case Command::kEnable:
    case Command::kResume: {
      if (state_ == Kind::kEnabled) break;
      const bool present = !config_.pause_on_presence_lost || (m.buttons & msg::kButtonPresence) != 0;
      if (state_ == Kind::kFault || !m.pose_valid || device_.faults() != 0 || !present ||
          (cmd.command == Command::kResume && state_ != Kind::kPaused) || !power_on()) {
        refused = true;
        break;
      }
      starts = true;
      transition(Kind::kEnabled, Reason::kCommand, now_ns);
      break;
    }
    case Command::kPause:
      if (state_ == Kind::kEnabled) {
        transition(Kind::kPaused, Reason::kCommand, now_ns);
      } else if (state_ != Kind::kPaused) {
        refused = true;
      }
      break;
    case Command::kDisable:
      if (state_ == Kind::kEnabled || state_ == Kind::kPaused) {
        transition(Kind::kDisabled, Reason::kCommand, now_ns);
      } else if (state_ == Kind::kFault) {
        refused = true;  // a fault is cleared, not disabled away
      }
      break;
    case Command::kClearFault:
      if (state_ != Kind::kFault) break;
      if (device_.clear_faults() != 0 || !m.encoders_valid || !power_on()) {
        refused = true;
        break;
      }
      transition(Kind::kDisabled, Reason::kCommand, now_ns);
      break;
    case Command::kHome:
      ++counters_.commands_refused;
      emit(LoopEventKind::kCommandUnsupported, now_ns, static_cast<std::uint8_t>(cmd.command));
      return false;
    default:  // a value outside the enum from the wire
      ++counters_.commands_refused;
      emit(LoopEventKind::kCommandUnsupported, now_ns, static_cast<std::uint8_t>(cmd.command));
      return false;
  }
  if (refused) {
    ++counters_.commands_refused;
    emit(LoopEventKind::kCommandRefused, now_ns, static_cast<std::uint8_t>(cmd.command));
  }
  return starts;
}

void SafetySupervisor::check_presence(std::uint32_t buttons, std::int64_t now_ns) noexcept {
  if (state_ == Kind::kEnabled && config_.pause_on_presence_lost && (buttons & msg::kButtonPresence) == 0) {
    transition(Kind::kPaused, Reason::kPresenceLost, now_ns);
  }
}

void SafetySupervisor::on_write(device::DeviceStatus r, std::int64_t now_ns) noexcept {
  if (r == device::DeviceStatus::kOk) return;
  ++counters_.device_write_errors;
  if (r == device::DeviceStatus::kRejected) {
    fault(Reason::kDeviceWriteFailed, now_ns);
  } else if (r == device::DeviceStatus::kFault || (r == device::DeviceStatus::kNotEnabled && state_ == Kind::kEnabled)) {
    fault(Reason::kDeviceFault, now_ns);
  }
}

void SafetySupervisor::tick(std::int64_t now_ns) noexcept {
  if (state_ == Kind::kFault && !drives_off_ && now_ns - fault_since_ns_ >= fault_hold_ns_) {
    device_.disable();
    drives_off_ = true;
    emit(LoopEventKind::kDrivesOff, now_ns);
  }
}

}  // namespace cdhd::master
