// Operating state machine and fault decisions of the haptic loop.
#include "cdhd/master/safety_supervisor.hpp"

#include <cmath>

namespace cdhd::master {

using Kind = msg::OperatingStateKind;
using Command = msg::OperatingCommandKind;
using Reason = msg::StateReason;

SafetySupervisor::SafetySupervisor(const SupervisorConfig& config, device::Device& device,
                                   LoopIo& io, EventLog& events, msg::LoopCounters& counters)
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
  (void)now_ns;
  s.header.stamp_ns = 0;  // the writer stamps it with the wire clock
  s.state = state_;
  s.reason_code = reason_;
  s.homed = device_.homed();
  s.device_faults = device_.faults();
  s.transitions = counters_.transitions;
  s.set_reason(msg::to_string(reason_));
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
  transition(Kind::kFault, why, now_ns);
}

void SafetySupervisor::refuse(Command command, std::int64_t now_ns) noexcept {
  ++counters_.commands_refused;
  emit(LoopEventKind::kCommandRefused, now_ns, static_cast<std::uint8_t>(command));
}

bool SafetySupervisor::start(Goal goal, device::DeviceResult request) noexcept {
  if (request != device::DeviceResult::kOk) return false;
  goal_ = goal;
  goal_seq_ = device_.pending().seq;
  return true;
}

void SafetySupervisor::enable_now(std::int64_t now_ns) noexcept {
  drives_off_ = false;
  transition(Kind::kEnabled, Reason::kCommand, now_ns);
}

void SafetySupervisor::activate(std::int64_t now_ns) noexcept {
  publish(now_ns);
  if (device_.spec().homing_required && !device_.homed()) return;  // a home command powers it
  if (!start(Goal::kPower, device_.request_activate(now_ns))) fault(Reason::kDeviceFault, now_ns);
}

void SafetySupervisor::deactivate(std::int64_t now_ns, Reason why) noexcept {
  goal_ = Goal::kNone;
  (void)device_.request_deactivate(now_ns);
  drives_off_ = true;
  if (state_ == Kind::kEnabled || state_ == Kind::kPaused) transition(Kind::kDisabled, why, now_ns);
}

bool SafetySupervisor::apply(const msg::OperatingStateCommand& cmd, const MeasurementState& m,
                             std::int64_t now_ns) noexcept {
  ++counters_.commands;
  const Command c = cmd.command;
  switch (c) {
    case Command::kEnable:
    case Command::kResume: {
      if (state_ == Kind::kEnabled) return false;
      const bool present =
          !config_.pause_on_presence_lost || (m.buttons & msg::kButtonPresence) != 0;
      const bool powering = goal_ == Goal::kPower;  // the drives are powering up: enable when done
      if ((busy() && !powering) || state_ == Kind::kFault || !m.pose_valid ||
          device_.faults() != 0 || !present || io_.foreign_master() ||
          (c == Command::kResume && state_ != Kind::kPaused)) {
        refuse(c, now_ns);
        return false;
      }
      if (powering) {
        goal_ = c == Command::kEnable ? Goal::kEnable : Goal::kResume;
        return false;
      }
      if (device_.enabled()) {
        enable_now(now_ns);
        return true;
      }
      if (!start(c == Command::kEnable ? Goal::kEnable : Goal::kResume,
                 device_.request_activate(now_ns))) {
        refuse(c, now_ns);
      }
      return false;
    }
    case Command::kPause:
      if (state_ == Kind::kEnabled) {
        transition(Kind::kPaused, Reason::kCommand, now_ns);
      } else if (state_ != Kind::kPaused) {
        refuse(c, now_ns);
      }
      return false;
    case Command::kDisable:
      if (goal_ == Goal::kEnable || goal_ == Goal::kResume)
        goal_ = Goal::kPower;  // power, no force
      if (state_ == Kind::kEnabled || state_ == Kind::kPaused) {
        transition(Kind::kDisabled, Reason::kCommand, now_ns);
      } else if (state_ == Kind::kFault) {
        refuse(c, now_ns);  // a fault is cleared, not disabled away
      }
      return false;
    case Command::kClearFault:
      if (state_ != Kind::kFault) return false;
      if (busy() || !m.encoders_valid ||
          !start(Goal::kClearFaults, device_.request_clear_faults(now_ns))) {
        refuse(c, now_ns);
      }
      return false;
    case Command::kHome:
      if (busy() || state_ != Kind::kDisabled) {
        refuse(c, now_ns);  // homing moves the handle: never while rendering or in fault
        return false;
      }
      if (device_.enabled()) {
        drives_off_ = true;  // no motor command while the drives go over to homing
        if (!start(Goal::kPowerOffToHome, device_.request_deactivate(now_ns))) refuse(c, now_ns);
      } else if (!start(Goal::kHome, device_.request_home(now_ns))) {
        refuse(c, now_ns);
      }
      return false;
  }
  // A value outside the enum from the wire: not a command of this loop.
  ++counters_.commands_refused;
  emit(LoopEventKind::kCommandUnsupported, now_ns, static_cast<std::uint8_t>(c));
  return false;
}

bool SafetySupervisor::poll_device(std::int64_t now_ns) noexcept {
  const device::Pending& p = device_.poll(now_ns);
  if (goal_ == Goal::kNone || (p.seq == goal_seq_ && p.in_progress())) return false;
  const Goal goal = goal_;
  goal_ = Goal::kNone;
  const bool done = p.seq == goal_seq_ && p.done();  // a superseded request counts as failed
  switch (goal) {
    case Goal::kNone:
      break;
    case Goal::kPower:
      if (!done) {
        fault(Reason::kDeviceFault, now_ns);
      } else {
        drives_off_ = false;
      }
      break;
    case Goal::kEnable:
    case Goal::kResume:
      if (!done) {
        refuse(goal == Goal::kEnable ? Command::kEnable : Command::kResume, now_ns);
        break;
      }
      drives_off_ = false;
      if (state_ == Kind::kDisabled || state_ == Kind::kPaused) {
        enable_now(now_ns);
        return true;
      }
      break;
    case Goal::kPowerOffToHome:
      if (!done || !start(Goal::kHome, device_.request_home(now_ns)))
        refuse(Command::kHome, now_ns);
      break;
    case Goal::kHome:
      if (!done) {
        fault(Reason::kHomingFailed, now_ns);
        break;
      }
      transition(state_, Reason::kHomed, now_ns);  // publishes homed
      if (!start(Goal::kPower, device_.request_activate(now_ns)))
        fault(Reason::kDeviceFault, now_ns);
      break;
    case Goal::kClearFaults:
      if (!done) {
        refuse(Command::kClearFault, now_ns);
        break;
      }
      transition(Kind::kDisabled, Reason::kCommand, now_ns);
      if (!start(Goal::kPower, device_.request_activate(now_ns)))
        fault(Reason::kDeviceFault, now_ns);
      break;
  }
  return false;
}

void SafetySupervisor::check_foreign_master(std::int64_t now_ns) noexcept {
  if (state_ != Kind::kFault && state_ != Kind::kDisabled && io_.foreign_master()) {
    fault(Reason::kSecondMaster, now_ns);
  }
}

void SafetySupervisor::check_presence(std::uint32_t buttons, std::int64_t now_ns) noexcept {
  if (state_ == Kind::kEnabled && config_.pause_on_presence_lost &&
      (buttons & msg::kButtonPresence) == 0) {
    transition(Kind::kPaused, Reason::kPresenceLost, now_ns);
  }
}

void SafetySupervisor::on_write(device::DeviceResult r, std::int64_t now_ns) noexcept {
  if (r == device::DeviceResult::kOk) return;
  ++counters_.device_write_errors;
  if (r == device::DeviceResult::kRejected) {
    fault(Reason::kDeviceWriteFailed, now_ns);
  } else if (r == device::DeviceResult::kFault ||
             (r == device::DeviceResult::kNotEnabled && state_ == Kind::kEnabled)) {
    fault(Reason::kDeviceFault, now_ns);
  }
}

void SafetySupervisor::tick(std::int64_t now_ns) noexcept {
  if (state_ == Kind::kFault && !drives_off_ && now_ns - fault_since_ns_ >= fault_hold_ns_) {
    goal_ = Goal::kNone;
    (void)device_.request_deactivate(now_ns);
    drives_off_ = true;
    emit(LoopEventKind::kDrivesOff, now_ns);
  }
}

}  // namespace cdhd::master
