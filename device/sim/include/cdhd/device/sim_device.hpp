#pragma once
// Simulated device backend (registered as `sim`, backend_registry.hpp): a virtual operator hand
// moves the platform along a scripted trajectory (or holds it still) around the workspace centre.
// The eight cable lengths come from the IPK of the true pose with seeded Gaussian noise and encoder
// quantisation; the wrench the motors actually render is computed from the commanded tensions
// through the statics of the true pose (f = A_p^T t_a, A_p^T = A11 - A12 A22^-1 A21), so tests
// compare rendered with commanded. Faults can be injected for safety tests. In a blocking fault
// while enabled every poll() holds all eight motors at t_min (the Device contract's fault hold:
// the simulated drives are all reachable) until a deactivation or a fault clear.

#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "cdhd/device/backend_rules.hpp"
#include "cdhd/device/device_interface.hpp"
#include "cdhd/device/model.hpp"

namespace YAML {
class Node;
}

namespace cdhd::device {

/// How the virtual operator moves the platform.
enum class SimMotion : std::uint8_t {
  kHold,       // the pose stays at `centre`
  kLissajous,  // p_i(t) = centre_i + amplitude_i sin(2π frequency_i t + phase_i)
  kScript      // through the `script` waypoints (minimum-jerk between them), buttons per waypoint
};

/// One waypoint of the scripted operator session (SimMotion::kScript): the hand is at
/// centre + offset at `at_s` (seconds since the first read) and holds `buttons` from then
/// until the next waypoint. Between two waypoints the pose follows the minimum-jerk profile
/// p = p_i + (p_{i+1} - p_i) s(τ), s(τ) = 10τ³ - 15τ⁴ + 6τ⁵, τ = (t - t_i) / (t_{i+1} - t_i):
/// it passes every waypoint at its time with zero velocity and acceleration, so velocity and
/// acceleration are continuous. Before the first waypoint the hand is at the first one with
/// the section's buttons; after the last it stays at the last one.
struct SimWaypoint {
  double at_s = 0.0;
  Vec7 offset = Vec7::Zero();  // from centre: x y z [mm], θx θy θz ρ [rad]
  std::uint32_t buttons = kButtonPresence;
};

/// A fault the simulator injects at a scripted time (seconds since the first read).
struct SimFaultEvent {
  double at_s = 0.0;
  std::uint32_t faults = kFaultNone;  // latched DeviceFault bits set at `at_s`
  double frames_lost_s = 0.0;         // encoder frames lost for this long from `at_s`
};

struct SimDeviceConfig {
  // --- The operator's hand ---
  SimMotion motion = SimMotion::kHold;
  bool centre_from_geometry = true;  // use centre_pose(geometry) instead of `centre`
  Vec7 centre = Vec7::Zero();        // pose [mm, rad] when not taken from the geometry
  Vec7 amplitude = Vec7::Zero();     // mm and rad
  Vec7 frequency_hz = Vec7::Zero();
  Vec7 phase = Vec7::Zero();        // rad
  std::vector<SimWaypoint> script;  // kScript: at least 2, at_s strictly increasing
  /// kScript: 0 holds the last waypoint after its time; > the last at_s repeats the session
  /// with this period (last -> first waypoint by minimum jerk until the period ends).
  double script_repeat_s = 0.0;
  std::uint32_t buttons = kButtonPresence;  // common::msg::kButton* bits the operator holds
  WrenchDefinition wrench = WrenchDefinition::kWholeHand;

  // --- Encoders ---
  double encoder_resolution_mm = 0.001;  // quantisation step of the cable length (> 0)
  double noise_mm = 0.0;                 // std of Gaussian length noise before quantisation
  std::uint64_t seed = 1;

  // --- Drives and lifecycle (DeviceSpec) ---
  double period_s = 0.001;               // read and write period
  double max_tension_rate_n_s = 5000.0;  // reported in the spec (> 0)
  bool homing_required = false;          // true: activation refused until a homing run
  double homing_time_s = 0.2;            // a homing run completes after this long (>= 0)
  int activate_polls = 3;                // polls until an activation completes (>= 1)
  int deactivate_polls = 1;              // polls until a deactivation completes (>= 1)
  int clear_faults_polls = 1;            // polls until a fault clear completes (>= 1)
  // Per-transition timeouts (> 0). The simulator completes in polls, so these only catch a
  // stuck transition; they exceed the scheduling stalls of a loaded machine (tens of ms
  // between two cycles), which would otherwise time an activation out.
  double activate_timeout_s = 1.0;
  double deactivate_timeout_s = 1.0;
  double homing_timeout_s = 1.0;  // must exceed homing_time_s
  double clear_faults_timeout_s = 1.0;

  // --- Scripted faults ---
  std::vector<SimFaultEvent> inject;
};

/// Parses the simulator's config section (YAML mapping, or a null node for the defaults)
/// through the table-driven binding (common::YamlSchema): every key has a type, a range and
/// a unit, unknown and duplicate keys are refused; `where` prefixes the field in errors
/// ("device.sim" -> "device.sim.noise_mm", "device.sim.inject[1].at_s"). The keys are the
/// table sim_config_keys() prints (docs/config.md). Configure time (throws ConfigError).
SimDeviceConfig parse_sim_config(const YAML::Node& node, const std::string& where = "device.sim");
/// Markdown table of the section's keys: key, type, range, unit, default, description.
std::string sim_config_keys(const std::string& where = "device.sim");
/// parse_sim_config + the SimDevice constructor, errors named under `where`: the factory of
/// the built-in `sim` backend (backend_registry.hpp). Not configured yet.
std::unique_ptr<Device> make_sim_device(const YAML::Node& node, const Geometry& geometry,
                                        const std::string& where = "device.sim");

/// Simulated device. Construction validates the config and the scripted poses (throws
/// ConfigError naming the field "sim.<key>"); every Device member but configure() is
/// real-time safe. Activation completes after `activate_polls` polls, homing after
/// `homing_time_s` of poll time; injected faults latch until a fault clear.
class SimDevice final : public BackendBase {
 public:
  SimDevice(const Geometry& geometry, const SimDeviceConfig& config);

  [[nodiscard]] const char* backend_name() const noexcept override { return "sim"; }
  void configure() override;
  [[nodiscard]] const Pending& poll(std::int64_t now_ns) noexcept override;
  [[nodiscard]] std::uint32_t faults() const noexcept override;

  // --- Simulation state (for tests and the status) ---
  /// The operator's pose at the last `read` (mm, rad).
  [[nodiscard]] const Vec7& true_pose() const noexcept { return true_pose_; }
  /// Noise-free lengths of the last `read`.
  [[nodiscard]] const Vec8& true_lengths() const noexcept { return true_q_; }
  /// The wrench the last accepted command renders at the true pose (N, N*mm).
  [[nodiscard]] const Vec7& rendered_wrench() const noexcept { return rendered_; }
  /// The tensions the motors apply (last accepted command; t_min after activation and in the
  /// fault hold).
  [[nodiscard]] const Vec8& applied_tension() const noexcept { return applied_; }
  /// The device holds the motors at t_min itself (a blocking fault while enabled).
  [[nodiscard]] bool holding() const noexcept {
    return enabled_ && (faults() & kFaultsBlockingCommand) != 0;
  }
  /// Commands accepted / refused so far.
  [[nodiscard]] std::uint64_t commands_accepted() const noexcept { return accepted_; }
  [[nodiscard]] std::uint64_t commands_rejected() const noexcept { return rejected_; }
  /// The pose at time t (s since the first read) of the scripted motion.
  [[nodiscard]] Vec7 scripted_pose(double t) const noexcept;
  /// The operator's buttons at time t: the script's (kScript: the last waypoint at or before
  /// t, the section's before the first) unless set_buttons() replaced them.
  [[nodiscard]] std::uint32_t scripted_buttons(double t) const noexcept;

  // --- Fault injection (real-time safe) ---
  /// Latches DeviceFault bits until a fault clear (a drive fault, bus-off...).
  void inject_faults(std::uint32_t bits) noexcept { faults_ |= bits & ~kFaultsSelfClearing; }
  /// The cause of these latched bits stays present: they are set now, and a fault clear
  /// fails (kFaultsRemain) until the cause is removed with 0.
  void set_persistent_faults(std::uint32_t bits) noexcept;
  /// While set, readings are invalid and flagged kFaultEncoderFrameLost (not latched).
  void set_frames_lost(bool lost) noexcept { frames_lost_ = lost; }
  /// While set, a transition of this kind never completes (it then times out).
  void set_stalled(Transition kind, bool stalled) noexcept;
  /// Adds a constant offset to the measured lengths (a calibration error or encoder slip).
  void set_length_offset(const Vec8& offset_mm) noexcept { offset_ = offset_mm; }
  /// Replaces the operator's buttons (also those of a script, from now on).
  void set_buttons(std::uint32_t buttons) noexcept {
    config_.buttons = buttons;
    buttons_set_ = true;
  }

 private:
  void begin(Transition t, std::int64_t now_ns) noexcept override;
  [[nodiscard]] std::uint32_t operator_buttons() const noexcept override { return config_.buttons; }
  void sample(std::int64_t now_ns, EncoderSample& out) noexcept override;
  void command_rejected() noexcept override;
  void apply(const MotorCommand& cmd) noexcept override;
  /// Every grasp of the script inside the geometry's range and every pose the motion reaches
  /// at its extremes with an IPK (throws ConfigError naming the waypoint or key).
  void check_scripted_poses() const;
  void advance(std::int64_t now_ns) noexcept;
  void run_scripted_faults(double t) noexcept;

  SimDeviceConfig config_;
  Vec7 centre_ = Vec7::Zero();
  std::mt19937_64 rng_;
  std::normal_distribution<double> noise_{0.0, 1.0};
  bool buttons_set_ = false;
  bool started_ = false;
  std::int64_t start_ns_ = 0;
  int polls_ = 0;
  std::uint32_t stalled_ = 0;  // bit (1 << Transition)
  bool frames_lost_ = false;
  bool frame_lost_now_ = false;  // the last reading was lost
  double frames_lost_until_s_ = -1.0;
  std::size_t next_event_ = 0;
  bool statics_valid_ = false;
  std::uint32_t faults_ = kFaultNone;      // latched
  std::uint32_t persistent_ = kFaultNone;  // causes still present
  Vec7 true_pose_ = Vec7::Zero();
  Vec8 true_q_ = Vec8::Zero();
  Vec8 offset_ = Vec8::Zero();
  Vec8 applied_ = Vec8::Zero();
  Vec7 rendered_ = Vec7::Zero();
  StaticsData statics_;
  Mat8x7 a_p_ = Mat8x7::Zero();
  std::uint64_t accepted_ = 0;
  std::uint64_t rejected_ = 0;
};

}  // namespace cdhd::device
