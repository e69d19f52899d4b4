#pragma once
// The haptic device as the master process sees it: eight encoders and eight motors.
//
// One interface for every backend: the simulated device (sim_device.hpp) and the CAN-backed
// device (CANopen CiA 402 drives). Construction and `configure`-like set-up of a backend may
// allocate and throw; every member of `Device` is called from the 1 kHz loop and must be
// real-time safe (no heap, no locks, no blocking I/O, no exceptions).
//
// Units: cable lengths in mm, tensions in N, time in ns of CLOCK_MONOTONIC.

#include <cstdint>

#include "cdhd/device/geometry.hpp"

namespace cdhd::device {

/// Fault bits a backend reports (bitwise OR).
enum DeviceFault : std::uint32_t {
  kFaultNone = 0,
  kFaultEncoderFrameLost = 1u << 0,  // an encoder frame did not arrive in time
  kFaultDrive = 1u << 1,             // a drive reports a fault (CiA 402 fault state)
  kFaultBusOff = 1u << 2,            // the CAN controller went bus-off
  kFaultCommunication = 1u << 3,     // the backend cannot talk to the drives at all
  kFaultCommandRejected = 1u << 4,   // a tension command was outside [t_min, t_max] or non-finite
};

/// Operator buttons, carried to `measured_cp` (bitwise OR).
enum DeviceButton : std::uint32_t {
  kButtonNone = 0,
  kButtonClutch = 1u << 0,    // operator holds the clutch: reposition without moving the slave
  kButtonPresence = 1u << 1,  // operator's hand is on the handle
};

/// One reading of the eight active cable lengths.
struct EncoderSample {
  Vec8 q = Vec8::Zero();          // cable lengths (mm), cables 1..8
  std::int64_t stamp_ns = 0;      // when the lengths were sampled (CLOCK_MONOTONIC)
  bool valid = false;             // false: q must not be used (lost frame, not homed, fault)
  std::uint32_t faults = kFaultNone;   // DeviceFault bits active at this reading
  std::uint32_t buttons = kButtonNone;  // DeviceButton bits
};

/// One command to the eight motors.
struct MotorCommand {
  Vec8 tension = Vec8::Zero();  // cable tensions (N), cables 1..8
  std::int64_t stamp_ns = 0;    // when the command was computed (CLOCK_MONOTONIC)
};

/// Result of a device call in the loop.
enum class DeviceStatus : std::uint8_t {
  kOk = 0,
  kNotEnabled,  // the drives are not powered: a command was not applied
  kFault,       // the device is in fault: see `faults()`
  kRejected,    // the command was refused (non-finite or outside the tension bounds)
};
inline const char* to_string(DeviceStatus s) noexcept {
  switch (s) {
    case DeviceStatus::kOk: return "ok";
    case DeviceStatus::kNotEnabled: return "not enabled";
    case DeviceStatus::kFault: return "fault";
    case DeviceStatus::kRejected: return "rejected";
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
  return faults == 0 ? "none" : "unknown";
}

/// A device backend. All members are real-time safe.
class Device {
 public:
  virtual ~Device() = default;
  Device() = default;
  Device(const Device&) = delete;
  Device& operator=(const Device&) = delete;

  /// A short static name of the backend ("sim", "can"), for logs and status.
  [[nodiscard]] virtual const char* backend_name() const noexcept = 0;
  /// The geometry the device was built to (tension bounds, anchors).
  [[nodiscard]] virtual const Geometry& geometry() const noexcept = 0;

  /// Reads the latest cable lengths. `now_ns` is the caller's cycle time: a backend uses it
  /// to judge a frame's age (and the simulator to advance its operator).
  [[nodiscard]] virtual DeviceStatus read(std::int64_t now_ns, EncoderSample& out) noexcept = 0;
  /// Sends eight tensions. The backend refuses a command with any entry non-finite or outside
  /// [t_min, t_max] of `geometry()` (kRejected, kFaultCommandRejected set), so nothing
  /// unchecked reaches a motor even if a caller is wrong.
  [[nodiscard]] virtual DeviceStatus write(const MotorCommand& cmd) noexcept = 0;

  /// Powers the drives (they then hold the last command, initially t_min).
  [[nodiscard]] virtual DeviceStatus enable() noexcept = 0;
  /// Removes motor power.
  virtual void disable() noexcept = 0;
  [[nodiscard]] virtual bool enabled() const noexcept = 0;

  /// Active DeviceFault bits.
  [[nodiscard]] virtual std::uint32_t faults() const noexcept = 0;
  /// Tries to clear latched faults (drive fault reset); returns the bits still active.
  [[nodiscard]] virtual std::uint32_t clear_faults() noexcept = 0;
};

/// True when every entry of `t` is finite and inside [t_min, t_max]. Real-time safe.
[[nodiscard]] inline bool tensions_in_bounds(const Vec8& t, double t_min, double t_max) noexcept {
  for (int i = 0; i < 8; ++i) {
    const double v = t[i];
    if (!(v >= t_min && v <= t_max)) return false;  // also false for NaN
  }
  return true;
}

}  // namespace cdhd::device
