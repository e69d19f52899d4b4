#pragma once
// The haptic device as the master process sees it: eight encoders and eight motors.
//
// One interface for every backend: the simulated device (sim_device.hpp) and the CAN-backed
// device (CANopen CiA 402 drives). Backends are made by name through backend_registry.hpp.
//
// Lifecycle (ros2_control-like; see ARCHITECTURE.md "Conventions"):
//
//   construct (parse the backend's config; may allocate, throws ConfigError naming the field)
//     -> configure()              configure time: may allocate, block, throw ConfigError
//     -> request_home(now)        RT-safe, only when spec().homing_required and !homed()
//     -> request_activate(now)    RT-safe: starts powering the drives
//     -> every cycle: read(now), write(cmd), poll(now)   RT-safe, never block
//     -> request_deactivate(now)  RT-safe: starts removing motor power
//
// A request only STARTS a transition (a CiA 402 drive needs several cycles to reach
// "operation enabled", homing takes seconds); the caller polls `poll(now)` once per cycle
// until the Pending result is kDone or kFailed. Every transition has a timeout from the
// spec (`DeviceSpec::timeout_ns`): a transition that does not finish in time ends kFailed
// with kTimeout, and the backend abandons it towards the safe side (activation and homing
// stop; the drives are not left half-enabled). At most one transition is in progress;
// another request while one runs is refused with kBusy (the pending result is unchanged),
// except `request_deactivate`, which is always accepted and aborts the running transition.
//
// Fault-bit policy: the backend REPORTS fault bits (`faults()`, `EncoderSample::faults`),
// refuses unchecked commands and, in a blocking fault, holds the motors at t_min (the fault
// hold below); it takes no other safety decision. Going to FAULT, the hold time and powering
// off after it belong to the loop's safety supervisor. In particular a backend never powers
// the drives off by itself because of a fault bit; `enabled()` only goes false on its own
// when the hardware removes power (a CiA 402 drive in its Fault state), and then reports that
// truthfully.
//
// Fault hold: while a kFaultsBlockingCommand bit is set and the drives are powered by a
// completed activation (no request_deactivate since), the backend itself holds every motor it
// can still reach at spec().t_min, from the first poll() that sees the bit and in every poll()
// after it, ignoring the loop's commands: write() returns kFault and applies nothing, so the
// tensions are t_min in every fault, also where the loop's own t_min cannot be sent. The hold
// goes through the same tension -> motor scaling and limits as any command. It ends with
// request_deactivate (the supervisor's power-off after its hold time) or a fault clear. A
// motor the backend cannot reach is not commanded (a drive in Fault has no power; while a bus
// is off nothing crosses it: the hold reaches the drives once it is back); the hold never
// powers a motor that is off and never enables a drive that left operation by itself. In the
// faults that do not block commands the loop's writes are applied (the loop sends t_min).
//
//   bit                      latched?  set when                          cleared by
//   kFaultEncoderFrameLost   no        a reading did not arrive in time  the next reading in time
//   kFaultDrive              yes       a drive reports a fault           request_clear_faults
//   kFaultBusOff             yes       the CAN controller went bus-off   request_clear_faults
//   kFaultCommunication      yes       drives stopped answering          request_clear_faults
//   kFaultCommandRejected    yes       write() refused a command         request_clear_faults
//   kFaultHoming             yes       a homing run failed or timed out  request_clear_faults
//   kFaultEncoderJump        yes       an encoder stepped implausibly    request_clear_faults
//
// A clear fails (kFailed, kFaultsRemain) when the cause of a latched bit is still present
// (the drive still reports its fault, the bus is still off); the bits then stay set.
//
// read() is valid whenever the encoder path works, also while not enabled (the loop needs a
// pose before it enables) and in faults that keep the path (kFaultDrive,
// kFaultCommandRejected, kFaultHoming, kFaultEncoderJump): then `valid` is true and the result
// tells the state.
//   result   valid  when
//   kOk      true   no fault bit; enabled or not
//   kFault   true   a latched fault that keeps the encoder path
//   kFault   false  kFaultEncoderFrameLost, kFaultBusOff or kFaultCommunication
//   kNotHomed false homing is required and has not completed: lengths are not calibrated
//
// Units: cable lengths in mm, tensions in N, time in ns of CLOCK_MONOTONIC.

#include <cstdint>

#include "cdhd/common/messages.hpp"
#include "cdhd/device/geometry.hpp"

namespace cdhd::device {

/// Fault bits a backend reports (bitwise OR). Latching: see the table at the top.
/// (The values are the message vocabulary's common::msg::kDeviceFault*, idl DEVICE_FAULT_*.)
enum DeviceFault : std::uint32_t {
  kFaultNone = 0,
  kFaultEncoderFrameLost = common::msg::kDeviceFaultEncoderFrameLost,  // an encoder frame was late
  kFaultDrive = common::msg::kDeviceFaultDrive,    // a drive reports a fault (CiA 402 fault)
  kFaultBusOff = common::msg::kDeviceFaultBusOff,  // the CAN controller went bus-off
  kFaultCommunication = common::msg::kDeviceFaultCommunication,  // cannot talk to the drives at all
  kFaultCommandRejected =
      common::msg::kDeviceFaultCommandRejected,    // a tension outside [t_min, t_max]
  kFaultHoming = common::msg::kDeviceFaultHoming,  // a homing run failed or timed out
  kFaultEncoderJump =
      common::msg::kDeviceFaultEncoderJump,  // a position stepped above the threshold
};
/// Bits that clear by themselves (not latched).
inline constexpr std::uint32_t kFaultsSelfClearing = kFaultEncoderFrameLost;
/// Bits with which read() lengths are invalid.
inline constexpr std::uint32_t kFaultsInvalidatingReading =
    kFaultEncoderFrameLost | kFaultBusOff | kFaultCommunication;
/// Bits with which write() refuses the loop's commands (returns kFault, the command is not
/// applied) and the backend holds the motors at t_min itself (the fault hold, above).
inline constexpr std::uint32_t kFaultsBlockingCommand =
    kFaultDrive | kFaultBusOff | kFaultCommunication;

/// Operator buttons (bitwise OR): the message vocabulary's bits (PoseGrasp::buttons).
inline constexpr std::uint32_t kButtonNone = 0;
using common::msg::kButtonClutch;
using common::msg::kButtonPresence;
using common::msg::kButtonUser1;
using common::msg::kButtonUser2;

/// One reading of the eight active cable lengths.
struct EncoderSample {
  Vec8 q = Vec8::Zero();                // cable lengths (mm), cables 1..8
  std::int64_t stamp_ns = 0;            // when the lengths were sampled (CLOCK_MONOTONIC)
  bool valid = false;                   // false: q must not be used (lost frame, not homed, fault)
  std::uint32_t faults = kFaultNone;    // DeviceFault bits active at this reading
  std::uint32_t buttons = kButtonNone;  // common::msg::kButton* bits
};

/// One command to the eight motors.
struct MotorCommand {
  Vec8 tension = Vec8::Zero();  // cable tensions (N), cables 1..8
  std::int64_t stamp_ns = 0;    // when the command was computed (CLOCK_MONOTONIC)
};

/// Result of a device call in the loop.
enum class DeviceResult : std::uint8_t {
  kOk = 0,
  kNotEnabled,     // the drives are not powered: a command was not applied
  kFault,          // the device is in fault: see `faults()`
  kRejected,       // the command or request was refused (see pending().reason for requests)
  kBusy,           // another transition is in progress: the request was not started
  kNotHomed,       // homing is required and has not completed
  kNotConfigured,  // configure() has not run (or failed)
};
inline const char* to_string(DeviceResult s) noexcept {
  switch (s) {
    case DeviceResult::kOk:
      return "ok";
    case DeviceResult::kNotEnabled:
      return "not enabled";
    case DeviceResult::kFault:
      return "fault";
    case DeviceResult::kRejected:
      return "rejected";
    case DeviceResult::kBusy:
      return "busy";
    case DeviceResult::kNotHomed:
      return "not homed";
    case DeviceResult::kNotConfigured:
      return "not configured";
  }
  return "unknown";
}

/// Name of the lowest set fault bit ("none" for 0). Real-time safe (static strings).
inline const char* fault_name(std::uint32_t faults) noexcept {
  if (faults & kFaultEncoderFrameLost) return "encoder frame lost";
  if (faults & kFaultDrive) return "drive fault";
  if (faults & kFaultBusOff) return "bus-off";
  if (faults & kFaultCommunication) return "no communication";
  if (faults & kFaultCommandRejected) return "command rejected";
  if (faults & kFaultHoming) return "homing failed";
  if (faults & kFaultEncoderJump) return "encoder jump";
  return faults == 0 ? "none" : "unknown";
}

/// A lifecycle transition a request starts.
enum class Transition : std::uint8_t { kNone, kActivate, kDeactivate, kHome, kClearFaults };
/// Where the last requested transition is.
enum class TransitionState : std::uint8_t {
  kIdle,        // nothing requested since configure()
  kInProgress,  // poll() until it ends
  kDone,        // finished: the device is in the requested state
  kFailed,      // refused or failed: see the reason; the device is on the safe side
};
/// Why a transition failed (kNone otherwise).
enum class TransitionReason : std::uint8_t {
  kNone,
  kTimeout,        // did not finish within spec().timeout_ns(kind)
  kNotConfigured,  // configure() has not run
  kNotHomed,       // activation refused: homing is required and has not completed
  kFault,          // refused or aborted: a fault bit that blocks it is set (see faults())
  kFaultsRemain,   // clear faults: the cause of a latched bit is still present
  kEnabled,        // homing refused: the drives are enabled by the loop
  kAborted,        // superseded by request_deactivate
  kDevice,         // the backend or a drive reported a failure of its own
};
inline const char* to_string(Transition t) noexcept {
  switch (t) {
    case Transition::kNone:
      return "none";
    case Transition::kActivate:
      return "activate";
    case Transition::kDeactivate:
      return "deactivate";
    case Transition::kHome:
      return "home";
    case Transition::kClearFaults:
      return "clear faults";
  }
  return "unknown";
}
inline const char* to_string(TransitionState s) noexcept {
  switch (s) {
    case TransitionState::kIdle:
      return "idle";
    case TransitionState::kInProgress:
      return "in progress";
    case TransitionState::kDone:
      return "done";
    case TransitionState::kFailed:
      return "failed";
  }
  return "unknown";
}
inline const char* to_string(TransitionReason r) noexcept {
  switch (r) {
    case TransitionReason::kNone:
      return "none";
    case TransitionReason::kTimeout:
      return "timeout";
    case TransitionReason::kNotConfigured:
      return "not configured";
    case TransitionReason::kNotHomed:
      return "not homed";
    case TransitionReason::kFault:
      return "device fault";
    case TransitionReason::kFaultsRemain:
      return "faults remain";
    case TransitionReason::kEnabled:
      return "drives enabled";
    case TransitionReason::kAborted:
      return "aborted";
    case TransitionReason::kDevice:
      return "device failure";
  }
  return "unknown";
}

/// The result of the last request, as `poll` and `pending` report it.
struct Pending {
  Transition kind = Transition::kNone;
  TransitionState state = TransitionState::kIdle;
  TransitionReason reason = TransitionReason::kNone;
  std::uint32_t seq = 0;         // increments with every started or refused request
  std::int64_t started_ns = 0;   // `now` of the request
  std::int64_t deadline_ns = 0;  // started_ns + spec().timeout_ns(kind)
  std::int64_t finished_ns = 0;  // `now` of the poll that ended it (0 while in progress)

  [[nodiscard]] bool in_progress() const noexcept { return state == TransitionState::kInProgress; }
  [[nodiscard]] bool done() const noexcept { return state == TransitionState::kDone; }
  [[nodiscard]] bool failed() const noexcept { return state == TransitionState::kFailed; }
};

/// What a backend is and can do, known after construction (final after configure()).
struct DeviceSpec {
  double t_min = 0.0;                    // N, lowest tension a motor holds (pretension)
  double t_max = 0.0;                    // N, highest tension a command may ask
  double max_tension_rate_n_s = 0.0;     // N/s a motor can follow; the loop ramps within it
  double encoder_resolution_mm = 0.0;    // cable length per encoder count (mm)
  std::int64_t read_period_ns = 0;       // period of fresh encoder readings
  std::int64_t write_period_ns = 0;      // period at which commands reach the motors
  bool homing_required = false;          // activation is refused until homed()
  std::int64_t activate_timeout_ns = 0;  // per-transition timeouts (> 0)
  std::int64_t deactivate_timeout_ns = 0;
  std::int64_t homing_timeout_ns = 0;
  std::int64_t clear_faults_timeout_ns = 0;
  /// How long readings may be lost (kFaultEncoderFrameLost alone) before the loop goes to
  /// FAULT; within it the loop holds t_min and fades the rendering in again when they return.
  /// 0: the first lost reading is a FAULT.
  std::int64_t reading_gap_ns = 0;

  /// The timeout of a transition (0 for kNone).
  [[nodiscard]] std::int64_t timeout_ns(Transition t) const noexcept {
    switch (t) {
      case Transition::kActivate:
        return activate_timeout_ns;
      case Transition::kDeactivate:
        return deactivate_timeout_ns;
      case Transition::kHome:
        return homing_timeout_ns;
      case Transition::kClearFaults:
        return clear_faults_timeout_ns;
      case Transition::kNone:
        break;
    }
    return 0;
  }
};

/// A device backend. Everything but `configure` is real-time safe (no heap, no locks, no
/// blocking I/O, no exceptions).
class Device {
 public:
  virtual ~Device() = default;
  Device() = default;
  Device(const Device&) = delete;
  Device& operator=(const Device&) = delete;

  /// A short static name of the backend ("sim", "can"), for logs and status.
  [[nodiscard]] virtual const char* backend_name() const noexcept = 0;
  /// The geometry the device was built to (anchors; tension bounds as in spec()).
  [[nodiscard]] virtual const Geometry& geometry() const noexcept = 0;
  /// What the backend is and can do. Real-time safe.
  [[nodiscard]] virtual const DeviceSpec& spec() const noexcept = 0;

  /// Configure time, once before any request: opens the bus, configures the drives. May
  /// allocate and block; throws ConfigError (naming the field), BusError or DeviceError. After
  /// it: not enabled, pending() idle, homed() true only when homing is not required (the
  /// calibration was validated) or a retained homing is valid.
  virtual void configure() = 0;
  [[nodiscard]] virtual bool configured() const noexcept = 0;

  // --- Lifecycle requests: start a transition; real-time safe, never block ---
  // Each returns kOk when the transition started (pending() kInProgress, or already kDone
  // when there was nothing to do), kBusy when another transition runs (pending() unchanged),
  // and otherwise the refusal (pending() kFailed with the reason).

  /// Starts powering the drives; they then hold t_min until the first accepted write().
  /// Refused: kNotConfigured, kNotHomed (homing required), kFault (a kFaultsBlockingCommand
  /// bit or kFaultHoming is set).
  [[nodiscard]] virtual DeviceResult request_activate(std::int64_t now_ns) noexcept = 0;
  /// Starts removing motor power. Always accepted (also in fault, also while another
  /// transition runs, which ends kFailed/kAborted); the motors stop applying commands at
  /// once, `enabled()` is false when it is done.
  [[nodiscard]] virtual DeviceResult request_deactivate(std::int64_t now_ns) noexcept = 0;
  /// Starts a homing run (drives not enabled by the loop). Refused: kNotConfigured, kRejected
  /// (enabled, reason kEnabled), kFault. On success homed() is true; a failure or timeout
  /// sets kFaultHoming and leaves homed() false.
  [[nodiscard]] virtual DeviceResult request_home(std::int64_t now_ns) noexcept = 0;
  /// Starts clearing the latched fault bits (drive fault reset, bus restart). Refused:
  /// kNotConfigured. Done: faults() has no latched bit; the drives are then not enabled
  /// unless they were and stayed so (re-activate). Failed (kFaultsRemain): a cause remains.
  [[nodiscard]] virtual DeviceResult request_clear_faults(std::int64_t now_ns) noexcept = 0;

  /// Advances the running transition, applies its timeout, sends the fault hold (t_min in a
  /// blocking fault while powered) and returns pending(). Call once per cycle (cheap when
  /// nothing runs).
  [[nodiscard]] virtual const Pending& poll(std::int64_t now_ns) noexcept = 0;
  /// The result of the last request, as of the last poll (or request).
  [[nodiscard]] virtual const Pending& pending() const noexcept = 0;

  /// The drives are powered and follow write() (CiA 402 "operation enabled").
  [[nodiscard]] virtual bool enabled() const noexcept = 0;
  /// The encoder lengths are calibrated: a homing run completed, or homing is not required
  /// and the calibration was validated at configure().
  [[nodiscard]] virtual bool homed() const noexcept = 0;

  // --- Cycle I/O ---

  /// Reads the latest cable lengths (see the table at the top for the result and `valid`).
  /// `now_ns` is the caller's cycle time: a backend uses it to judge a frame's age (and the
  /// simulator to advance its operator).
  [[nodiscard]] virtual DeviceResult read(std::int64_t now_ns, EncoderSample& out) noexcept = 0;
  /// Sends eight tensions. A command with any entry non-finite or outside
  /// [spec().t_min, spec().t_max] is refused first, whatever the state (kRejected,
  /// kFaultCommandRejected latched, nothing applied), so nothing unchecked reaches a motor
  /// even if a caller is wrong. Then: kNotConfigured, kNotEnabled (not enabled, also while
  /// activating: nothing applied), kFault (a kFaultsBlockingCommand bit: the command is not
  /// applied; the motors hold t_min, see the fault hold), kOk (the motors apply it).
  [[nodiscard]] virtual DeviceResult write(const MotorCommand& cmd) noexcept = 0;

  /// Active DeviceFault bits (latched ones and the self-clearing ones of the last reading).
  [[nodiscard]] virtual std::uint32_t faults() const noexcept = 0;
};

/// True when every entry of `t` is finite and inside [t_min, t_max]. Real-time safe.
[[nodiscard]] inline bool tensions_in_bounds(const Vec8& t, double t_min, double t_max) noexcept {
  for (int i = 0; i < 8; ++i) {
    const double v = t[i];
    if (!(v >= t_min && v <= t_max)) return false;  // also false for NaN
  }
  return true;
}

/// Book-keeping of one transition at a time with its timeout, for backends (real-time safe).
/// A backend calls `start` or `refuse` in its request_*, `finish`/`fail` when its state
/// machine ends, and `expired` in poll() to apply the timeout.
class TransitionTracker {
 public:
  [[nodiscard]] const Pending& pending() const noexcept { return p_; }
  [[nodiscard]] bool running(Transition t) const noexcept {
    return p_.in_progress() && p_.kind == t;
  }
  void reset() noexcept { p_ = Pending{}; }
  void start(Transition t, std::int64_t now_ns, std::int64_t timeout_ns) noexcept {
    p_.kind = t;
    p_.state = TransitionState::kInProgress;
    p_.reason = TransitionReason::kNone;
    ++p_.seq;
    p_.started_ns = now_ns;
    p_.deadline_ns = now_ns + timeout_ns;
    p_.finished_ns = 0;
  }
  /// A request refused on the spot: kFailed at once.
  void refuse(Transition t, TransitionReason why, std::int64_t now_ns) noexcept {
    start(t, now_ns, 0);
    fail(why, now_ns);
  }
  void finish(std::int64_t now_ns) noexcept {
    p_.state = TransitionState::kDone;
    p_.finished_ns = now_ns;
  }
  void fail(TransitionReason why, std::int64_t now_ns) noexcept {
    p_.state = TransitionState::kFailed;
    p_.reason = why;
    p_.finished_ns = now_ns;
  }
  /// What a backend is at a request, for `admit`.
  struct Facts {
    bool configured = false;
    bool enabled = false;
    bool homed = false;
    bool homing_required = false;
    std::uint32_t faults = 0;  // Device::faults()
  };
  /// The Device contract's preconditions of a request, one set for every backend: kOk when
  /// transition `t` may start (the backend then calls `start`); otherwise the result to return,
  /// the request refused here with its reason (kBusy leaves the running transition alone).
  /// A deactivation is never refused once configured: it aborts a running transition.
  [[nodiscard]] DeviceResult admit(Transition t, const Facts& f, std::int64_t now_ns) noexcept {
    if (!f.configured) {
      refuse(t, TransitionReason::kNotConfigured, now_ns);
      return DeviceResult::kNotConfigured;
    }
    if (t == Transition::kDeactivate) {
      if (p_.in_progress()) fail(TransitionReason::kAborted, now_ns);
      return DeviceResult::kOk;
    }
    if (p_.in_progress()) return DeviceResult::kBusy;
    if (t == Transition::kActivate) {
      if ((f.faults & (kFaultsBlockingCommand | kFaultHoming)) != 0) {
        refuse(t, TransitionReason::kFault, now_ns);
        return DeviceResult::kFault;
      }
      if (f.homing_required && !f.homed) {
        refuse(t, TransitionReason::kNotHomed, now_ns);
        return DeviceResult::kNotHomed;
      }
    }
    if (t == Transition::kHome) {
      if (f.enabled) {
        refuse(t, TransitionReason::kEnabled, now_ns);
        return DeviceResult::kRejected;
      }
      if ((f.faults & kFaultsBlockingCommand) != 0) {
        refuse(t, TransitionReason::kFault, now_ns);
        return DeviceResult::kFault;
      }
    }
    return DeviceResult::kOk;
  }
  /// True (and the transition failed with kTimeout) when it runs past its deadline.
  [[nodiscard]] bool expired(std::int64_t now_ns) noexcept {
    if (!p_.in_progress() || now_ns <= p_.deadline_ns) return false;
    fail(TransitionReason::kTimeout, now_ns);
    return true;
  }

 private:
  Pending p_;
};

}  // namespace cdhd::device
