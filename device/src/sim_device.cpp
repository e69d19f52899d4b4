// Simulated device backend: scripted operator, IPK lengths with noise and quantisation,
// rendered wrench through the statics of the true pose.
#include "cdhd/device/sim_device.hpp"

#include <cmath>
#include <string>

namespace cdhd::device {

namespace {
constexpr double kTwoPi = 6.283185307179586476925286766559;
const char* const kPoseNames[7] = {"x", "y", "z", "theta_x", "theta_y", "theta_z", "rho"};

void require_finite(const Vec7& v, const std::string& field) {
  for (int i = 0; i < 7; ++i) {
    if (!std::isfinite(v[i])) throw ConfigError(field + "." + kPoseNames[i], "must be finite");
  }
}
}  // namespace

SimDevice::SimDevice(const Geometry& geometry, const SimDeviceConfig& config)
    : geometry_(geometry), config_(config), rng_(config.seed) {
  if (!(config_.encoder_resolution_mm > 0.0) || !std::isfinite(config_.encoder_resolution_mm)) {
    throw ConfigError("sim.encoder_resolution_mm", "must be a finite number > 0");
  }
  if (!(config_.noise_mm >= 0.0) || !std::isfinite(config_.noise_mm)) {
    throw ConfigError("sim.noise_mm", "must be a finite number >= 0");
  }
  require_finite(config_.centre, "sim.centre");
  require_finite(config_.amplitude, "sim.amplitude");
  require_finite(config_.frequency_hz, "sim.frequency_hz");
  require_finite(config_.phase, "sim.phase");
  centre_ = config_.centre_from_geometry ? centre_pose(geometry_) : config_.centre;

  // Every pose the motion can reach at its extremes must close and give lengths.
  const int samples = config_.motion == SimMotion::kHold ? 1 : 64;
  for (int k = 0; k < samples; ++k) {
    const Vec7 p = scripted_pose(static_cast<double>(k) * 0.173);
    IpkResult kin;
    const Status s = ipk(geometry_, p, kin);
    if (s != Status::kOk) {
      throw ConfigError(config_.motion == SimMotion::kHold ? "sim.centre" : "sim.amplitude",
                        std::string("the scripted pose has no valid IPK (") + to_string(s) + ")");
    }
  }
  applied_.setConstant(geometry_.t_min());
}

Vec7 SimDevice::scripted_pose(double t) const noexcept {
  if (config_.motion == SimMotion::kHold) return centre_;
  Vec7 p = centre_;
  for (int i = 0; i < 7; ++i) {
    p[i] += config_.amplitude[i] * std::sin(kTwoPi * config_.frequency_hz[i] * t + config_.phase[i]);
  }
  return p;
}

DeviceStatus SimDevice::read(std::int64_t now_ns, EncoderSample& out) noexcept {
  if (!started_) {
    started_ = true;
    start_ns_ = now_ns;
  }
  const double t = 1e-9 * static_cast<double>(now_ns - start_ns_);
  true_pose_ = scripted_pose(t);
  out.stamp_ns = now_ns;
  out.buttons = config_.buttons;
  statics_valid_ = statics(geometry_, true_pose_, config_.wrench, statics_) == Status::kOk &&
                   velocity_map(statics_.at, a_p_) == Status::kOk;
  true_q_ = statics_.kin.q;
  const double step = config_.encoder_resolution_mm;
  for (int j = 0; j < 8; ++j) {
    const double noisy = true_q_[j] + offset_[j] + config_.noise_mm * noise_(rng_);
    out.q[j] = step * std::round(noisy / step);
  }
  std::uint32_t active = faults_;
  if (frames_lost_ || !statics_valid_) active |= kFaultEncoderFrameLost;
  out.faults = active;
  out.valid = (active & (kFaultEncoderFrameLost | kFaultBusOff | kFaultCommunication)) == 0;
  if (!out.valid) return DeviceStatus::kFault;
  return faults_ != kFaultNone ? DeviceStatus::kFault : DeviceStatus::kOk;
}

DeviceStatus SimDevice::write(const MotorCommand& cmd) noexcept {
  if (!tensions_in_bounds(cmd.tension, geometry_.t_min(), geometry_.t_max())) {
    ++rejected_;
    faults_ |= kFaultCommandRejected;
    return DeviceStatus::kRejected;
  }
  if (!enabled_) return DeviceStatus::kNotEnabled;
  if ((faults_ & (kFaultDrive | kFaultBusOff | kFaultCommunication)) != 0) {
    return DeviceStatus::kFault;
  }
  ++accepted_;
  applied_ = cmd.tension;
  rendered_ = statics_valid_ ? Vec7(a_p_.transpose() * applied_) : Vec7::Zero();
  return DeviceStatus::kOk;
}

DeviceStatus SimDevice::enable() noexcept {
  if ((faults_ & (kFaultDrive | kFaultBusOff | kFaultCommunication)) != 0) {
    return DeviceStatus::kFault;
  }
  if (!enabled_) applied_.setConstant(geometry_.t_min());
  enabled_ = true;
  return DeviceStatus::kOk;
}

void SimDevice::disable() noexcept {
  enabled_ = false;
  rendered_.setZero();
}

std::uint32_t SimDevice::clear_faults() noexcept {
  faults_ = kFaultNone;
  return faults_;
}

}  // namespace cdhd::device
