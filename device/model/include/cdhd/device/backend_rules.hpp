#pragma once
// The Device contract's guard rules (device_interface.hpp) in one place, with one order, for
// every backend (sim_device.cpp, can_device.cpp): which result a read() or a write() gets from
// the state the backend is in. The requests' rules are TransitionTracker::admit
// (device_interface.hpp). BackendBase (below) applies them for every backend: read(), write()
// and the four requests are its own (final), a backend only supplies what happens once a rule
// let a call through. The conformance suite (tests/device/device_conformance.hpp) checks that
// every backend answers the same in the states where two rules meet.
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

#include <cmath>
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

namespace cdhd::device {

/// The part every backend shares: the state the rules read (geometry, spec, configured,
/// enabled, homed, the transition tracker) and the Device members that only apply them, in
/// the rules' one order. A backend implements the hooks: what a started transition does
/// first, what a reading samples, what an accepted or a refused command does. Real-time safe
/// like Device.
class BackendBase : public Device {
 public:
  [[nodiscard]] const Geometry& geometry() const noexcept final { return geometry_; }
  [[nodiscard]] const DeviceSpec& spec() const noexcept final { return spec_; }
  [[nodiscard]] bool configured() const noexcept final { return configured_; }
  [[nodiscard]] const Pending& pending() const noexcept final { return tracker_.pending(); }
  [[nodiscard]] bool enabled() const noexcept final { return enabled_; }
  [[nodiscard]] bool homed() const noexcept final { return homed_; }

  [[nodiscard]] DeviceResult request_activate(std::int64_t now_ns) noexcept final {
    return request(Transition::kActivate, now_ns);
  }
  [[nodiscard]] DeviceResult request_deactivate(std::int64_t now_ns) noexcept final {
    return request(Transition::kDeactivate, now_ns);
  }
  [[nodiscard]] DeviceResult request_home(std::int64_t now_ns) noexcept final {
    return request(Transition::kHome, now_ns);
  }
  [[nodiscard]] DeviceResult request_clear_faults(std::int64_t now_ns) noexcept final {
    return request(Transition::kClearFaults, now_ns);
  }

  /// The stamp and the operator's buttons, then the rules: a configured backend samples its
  /// lengths first (sample()), whose faults the result then reflects.
  [[nodiscard]] DeviceResult read(std::int64_t now_ns, EncoderSample& out) noexcept final {
    out.stamp_ns = now_ns;
    out.buttons = operator_buttons();
    if (!configured_) return rules::read_result(false, homed_, faults(), out);
    sample(now_ns, out);
    return rules::read_result(true, homed_, faults(), out);
  }
  /// The rules decide; a refused command is counted and latched (command_rejected()), an
  /// admitted one applied (apply()). Otherwise nothing is applied (in a blocking fault the
  /// backend's poll() holds t_min).
  [[nodiscard]] DeviceResult write(const MotorCommand& cmd) noexcept final {
    const DeviceResult r = rules::write_result(cmd, spec_, configured_, enabled_, faults());
    if (r == DeviceResult::kRejected) command_rejected();
    if (r == DeviceResult::kOk) apply(cmd);
    return r;
  }

 protected:
  explicit BackendBase(const Geometry& geometry) : geometry_(geometry) {}

  /// Transition `t` was admitted and started (pending() in progress with the spec's timeout):
  /// the backend's first step. It may finish it at once (tracker_.finish) when there is
  /// nothing to do.
  virtual void begin(Transition t, std::int64_t now_ns) noexcept = 0;
  /// The buttons a reading carries unless sample() sets them (common::msg::kButton* bits).
  [[nodiscard]] virtual std::uint32_t operator_buttons() const noexcept = 0;
  /// A configured read(): fills out.q (and out.buttons when the backend knows them) and
  /// updates the self-clearing fault bits faults() reports.
  virtual void sample(std::int64_t now_ns, EncoderSample& out) noexcept = 0;
  /// write() refused a command by rule 1: latch kFaultCommandRejected.
  virtual void command_rejected() noexcept = 0;
  /// write() admitted a command: the motors apply it.
  virtual void apply(const MotorCommand& cmd) noexcept = 0;

  /// The spec's entries every backend config names alike (period_s, max_tension_rate_n_s,
  /// homing_required, activate/deactivate/homing/clear_faults_timeout_s); the tension bounds
  /// from the geometry.
  template <class Config>
  void set_common_spec(const Config& c) noexcept {
    const auto ns = [](double s) { return static_cast<std::int64_t>(std::llround(s * 1e9)); };
    spec_.t_min = geometry_.t_min();
    spec_.t_max = geometry_.t_max();
    spec_.max_tension_rate_n_s = c.max_tension_rate_n_s;
    spec_.read_period_ns = ns(c.period_s);
    spec_.write_period_ns = spec_.read_period_ns;
    spec_.homing_required = c.homing_required;
    spec_.activate_timeout_ns = ns(c.activate_timeout_s);
    spec_.deactivate_timeout_ns = ns(c.deactivate_timeout_s);
    spec_.homing_timeout_ns = ns(c.homing_timeout_s);
    spec_.clear_faults_timeout_ns = ns(c.clear_faults_timeout_s);
  }

  Geometry geometry_;
  DeviceSpec spec_;
  bool configured_ = false;
  bool enabled_ = false;
  bool homed_ = false;
  TransitionTracker tracker_;

 private:
  /// The requests' rules (TransitionTracker::admit), then the start with the spec's timeout.
  DeviceResult request(Transition t, std::int64_t now_ns) noexcept {
    const TransitionTracker::Facts facts{configured_, enabled_, homed_, spec_.homing_required,
                                         faults()};
    if (const DeviceResult r = tracker_.admit(t, facts, now_ns); r != DeviceResult::kOk) return r;
    tracker_.start(t, now_ns, spec_.timeout_ns(t));
    begin(t, now_ns);
    return DeviceResult::kOk;
  }
};

}  // namespace cdhd::device
