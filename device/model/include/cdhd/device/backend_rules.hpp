#pragma once
// The Device contract's guard rules (device_interface.hpp) in one place, with one order, for
// every backend (sim_device.cpp, can_device.cpp): which result a read() or a write() gets from
// the state the backend is in. The requests' rules are TransitionTracker::admit
// (device_interface.hpp). The conformance suite (tests/device/device_conformance.hpp) checks
// that every backend answers the same in the states where two rules meet.
//
// write(cmd), first rule that applies:
//   1. a tension non-finite or outside [t_min, t_max]  kRejected (the backend latches
//                                                       kFaultCommandRejected), in any state
//   2. not configured                                   kNotConfigured
//   3. a kFaultsBlockingCommand bit                     kFault (the backend holds t_min); also
//                                                       when the fault removed power: the
//                                                       result names the cause, not its effect
//   4. not enabled                                      kNotEnabled
//   5. otherwise                                        kOk: the backend applies the command
//
// read(now, out), once the backend has its lengths in out.q:
//   1. not configured                                   kNotConfigured, invalid
//   2. a kFaultsInvalidatingReading bit                 kFault, invalid (also when not homed)
//   3. not homed                                        kNotHomed, invalid
//   4. any other bit                                    kFault, valid
//   5. otherwise                                        kOk, valid

#include <cstdint>

#include "cdhd/device/device_interface.hpp"

namespace cdhd::device::rules {

/// write()'s result by the rules above; kOk: apply `cmd`. Real-time safe.
[[nodiscard]] inline DeviceResult write_result(const MotorCommand& cmd, const DeviceSpec& spec,
                                               bool configured, bool enabled,
                                               std::uint32_t faults) noexcept {
  if (!tensions_in_bounds(cmd.tension, spec.t_min, spec.t_max)) return DeviceResult::kRejected;
  if (!configured) return DeviceResult::kNotConfigured;
  if ((faults & kFaultsBlockingCommand) != 0) return DeviceResult::kFault;
  if (!enabled) return DeviceResult::kNotEnabled;
  return DeviceResult::kOk;
}

/// read()'s result by the rules above; sets out.faults and out.valid. Real-time safe.
[[nodiscard]] inline DeviceResult read_result(bool configured, bool homed, std::uint32_t faults,
                                              EncoderSample& out) noexcept {
  out.faults = faults;
  out.valid = false;
  if (!configured) return DeviceResult::kNotConfigured;
  if ((faults & kFaultsInvalidatingReading) != 0) return DeviceResult::kFault;
  if (!homed) return DeviceResult::kNotHomed;
  out.valid = true;
  return faults != kFaultNone ? DeviceResult::kFault : DeviceResult::kOk;
}

}  // namespace cdhd::device::rules
