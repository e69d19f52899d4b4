#pragma once
// The safety part of the haptic loop: the operating state machine (DISABLED / ENABLED /
// PAUSED / FAULT) and every fault decision. The other parts report what they saw (a device
// fault bit, an invalid reading, a jump, a DPK failure, a refused motor command, a tension
// outside its bounds); the supervisor decides the state, publishes operating_state on each
// transition, holds t_min in FAULT and removes motor power after the fault hold time.
// Device backends only report fault bits (device_interface.hpp); they decide nothing.
//
// It also drives the device lifecycle (device_interface.hpp): every power, homing and fault
// reset is a request whose pending result the supervisor polls once per cycle, so a drive
// that takes many cycles to enable never blocks a cycle. An enable command is accepted when
// the activation completes (or refused when it fails); home and clear-fault likewise.
// Configure time may allocate; everything else is real-time safe.

#include <cstdint>

#include "cdhd/device/device_interface.hpp"
#include "cdhd/master/loop_types.hpp"

namespace cdhd::master {

struct SupervisorConfig {
  double fault_hold_s = 2.0;           // FAULT: hold t_min this long, then motor power off
  bool pause_on_presence_lost = true;  // ENABLED -> PAUSED when the presence button drops
};

/// What the loop knows about its measurement when a command arrives.
struct MeasurementState {
  bool pose_valid = false;
  bool encoders_valid = false;
  std::uint32_t buttons = 0;
};

class SafetySupervisor {
 public:
  /// Every reference outlives the supervisor.
  SafetySupervisor(const SupervisorConfig& config, device::Device& device, LoopIo& io,
                   EventLog& events, msg::LoopCounters& counters);

  /// Publishes the initial state and starts powering the drives (pretension), unless the
  /// device needs homing first (then a home command does it).
  void activate(std::int64_t now_ns) noexcept;
  /// Motor power off; ENABLED / PAUSED end as DISABLED with `why`.
  void deactivate(std::int64_t now_ns, msg::StateReason why) noexcept;

  /// A state command. Returns true when force rendering (re)starts at once, so the caller
  /// fades its sources in from zero. A command the loop does not support is refused and
  /// counted, never dropped.
  bool apply(const msg::OperatingStateCommand& command, const MeasurementState& m,
             std::int64_t now_ns) noexcept;
  /// Once per cycle: polls the device's pending transition and completes the command that
  /// started it. Returns true when force rendering starts (an enable completed).
  bool poll_device(std::int64_t now_ns) noexcept;
  /// Another master writes this device's topics: FAULT when enabled (forces computed from
  /// two poses), and enable is refused while it lasts.
  void check_foreign_master(std::int64_t now_ns) noexcept;
  /// ENABLED -> PAUSED when the operator's presence is lost (if configured).
  void check_presence(std::uint32_t buttons, std::int64_t now_ns) noexcept;
  /// Enters FAULT for `why` (the first cause stays the reason until cleared).
  void fault(msg::StateReason why, std::int64_t now_ns) noexcept;
  /// The result of the cycle's motor command.
  void on_write(device::DeviceResult result, std::int64_t now_ns) noexcept;
  /// End of cycle: after the fault hold time, motor power off.
  void tick(std::int64_t now_ns) noexcept;

  [[nodiscard]] msg::OperatingStateKind state() const noexcept { return state_; }
  [[nodiscard]] msg::StateReason reason() const noexcept { return reason_; }
  [[nodiscard]] bool renders_force() const noexcept {
    return state_ == msg::OperatingStateKind::kEnabled;
  }
  [[nodiscard]] bool in_fault() const noexcept { return state_ == msg::OperatingStateKind::kFault; }
  /// Motor power is off (after the fault hold, or deactivated): no motor command is sent.
  [[nodiscard]] bool drives_off() const noexcept { return drives_off_; }
  /// A command is waiting for the device's transition to complete.
  [[nodiscard]] bool busy() const noexcept { return goal_ != Goal::kNone; }

 private:
  /// What the running device transition was requested for.
  enum class Goal : std::uint8_t {
    kNone,
    kPower,
    kEnable,
    kResume,
    kPowerOffToHome,
    kHome,
    kClearFaults
  };

  void transition(msg::OperatingStateKind to, msg::StateReason why, std::int64_t now_ns) noexcept;
  void emit(LoopEventKind kind, std::int64_t now_ns, std::uint8_t code = 0) noexcept;
  void refuse(msg::OperatingCommandKind command, std::int64_t now_ns) noexcept;
  /// Starts `request` for `goal`; false when the device refused it at once.
  bool start(Goal goal, device::DeviceResult request) noexcept;
  void publish(std::int64_t now_ns) noexcept;
  void enable_now(std::int64_t now_ns) noexcept;

  SupervisorConfig config_;
  device::Device& device_;
  LoopIo& io_;
  EventLog& events_;
  msg::LoopCounters& counters_;
  std::int64_t fault_hold_ns_ = 0;
  msg::OperatingStateKind state_ = msg::OperatingStateKind::kDisabled;
  msg::StateReason reason_ = msg::StateReason::kStartup;
  std::int64_t fault_since_ns_ = 0;
  bool drives_off_ = true;  // until an activation completes
  Goal goal_ = Goal::kNone;
  std::uint32_t goal_seq_ = 0;  // the device's pending seq of the goal's request
  msg::OperatingState published_{};
};

}  // namespace cdhd::master
