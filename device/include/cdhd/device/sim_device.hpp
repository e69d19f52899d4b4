#pragma once
// Simulated device backend (selected by `--device sim`): a virtual operator hand moves the
// platform along a scripted trajectory (or holds it still) around the workspace centre. The
// eight cable lengths come from the IPK of the true pose with seeded Gaussian noise and
// encoder quantisation; the wrench the motors actually render is computed from the commanded
// tensions through the statics of the true pose (f = A_p^T t_a, A_p^T = A11 - A12 A22^-1 A21),
// so tests compare rendered with commanded. Faults can be injected for safety tests.

#include <cstdint>
#include <random>

#include "cdhd/device/device_interface.hpp"
#include "cdhd/device/model.hpp"

namespace cdhd::device {

/// How the virtual operator moves the platform.
enum class SimMotion : std::uint8_t {
  kHold,      // the pose stays at `centre`
  kLissajous  // p_i(t) = centre_i + amplitude_i sin(2π frequency_i t + phase_i)
};

struct SimDeviceConfig {
  SimMotion motion = SimMotion::kHold;
  bool centre_from_geometry = true;  // use centre_pose(geometry) instead of `centre`
  Vec7 centre = Vec7::Zero();        // pose [mm, rad] when not taken from the geometry
  Vec7 amplitude = Vec7::Zero();     // mm and rad
  Vec7 frequency_hz = Vec7::Zero();
  Vec7 phase = Vec7::Zero();         // rad
  double encoder_resolution_mm = 0.001;  // quantisation step of the cable length (> 0)
  double noise_mm = 0.0;                 // std of Gaussian length noise before quantisation
  std::uint64_t seed = 1;
  std::uint32_t buttons = kButtonPresence;  // DeviceButton bits the operator holds
  WrenchDefinition wrench = WrenchDefinition::kWholeHand;
};

/// Simulated device. Construction validates the config and the centre pose (throws
/// ConfigError naming the field); every Device member is real-time safe.
class SimDevice final : public Device {
 public:
  SimDevice(const Geometry& geometry, const SimDeviceConfig& config);

  [[nodiscard]] const char* backend_name() const noexcept override { return "sim"; }
  [[nodiscard]] const Geometry& geometry() const noexcept override { return geometry_; }
  [[nodiscard]] DeviceStatus read(std::int64_t now_ns, EncoderSample& out) noexcept override;
  [[nodiscard]] DeviceStatus write(const MotorCommand& cmd) noexcept override;
  [[nodiscard]] DeviceStatus enable() noexcept override;
  void disable() noexcept override;
  [[nodiscard]] bool enabled() const noexcept override { return enabled_; }
  [[nodiscard]] std::uint32_t faults() const noexcept override { return faults_; }
  [[nodiscard]] std::uint32_t clear_faults() noexcept override;

  // --- Simulation state (for tests and the status) ---
  /// The operator's pose at the last `read` (mm, rad).
  [[nodiscard]] const Vec7& true_pose() const noexcept { return true_pose_; }
  /// Noise-free lengths of the last `read`.
  [[nodiscard]] const Vec8& true_lengths() const noexcept { return true_q_; }
  /// The wrench the last accepted command renders at the true pose (N, N*mm).
  [[nodiscard]] const Vec7& rendered_wrench() const noexcept { return rendered_; }
  /// The tensions the motors apply (last accepted command; t_min after enable).
  [[nodiscard]] const Vec8& applied_tension() const noexcept { return applied_; }
  /// Commands accepted / refused so far.
  [[nodiscard]] std::uint64_t commands_accepted() const noexcept { return accepted_; }
  [[nodiscard]] std::uint64_t commands_rejected() const noexcept { return rejected_; }
  /// The pose at time t (s since the first read) of the scripted motion.
  [[nodiscard]] Vec7 scripted_pose(double t) const noexcept;

  // --- Fault injection (real-time safe) ---
  /// Latches DeviceFault bits until `clear_faults` (a drive fault, bus-off...).
  void inject_faults(std::uint32_t bits) noexcept { faults_ |= bits; }
  /// While set, readings are invalid and flagged kFaultEncoderFrameLost (not latched).
  void set_frames_lost(bool lost) noexcept { frames_lost_ = lost; }
  /// Adds a constant offset to the measured lengths (a calibration error or encoder slip).
  void set_length_offset(const Vec8& offset_mm) noexcept { offset_ = offset_mm; }
  /// Replaces the operator's buttons.
  void set_buttons(std::uint32_t buttons) noexcept { config_.buttons = buttons; }

 private:
  Geometry geometry_;
  SimDeviceConfig config_;
  Vec7 centre_ = Vec7::Zero();
  std::mt19937_64 rng_;
  std::normal_distribution<double> noise_{0.0, 1.0};
  bool started_ = false;
  std::int64_t start_ns_ = 0;
  bool enabled_ = false;
  bool frames_lost_ = false;
  bool statics_valid_ = false;
  std::uint32_t faults_ = kFaultNone;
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
