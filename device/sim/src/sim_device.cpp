// Simulated device backend: scripted operator, IPK lengths with noise and quantisation,
// rendered wrench through the statics of the true pose, a lifecycle that takes cycles.
#include "cdhd/device/sim_device.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "cdhd/device/backend_rules.hpp"

namespace cdhd::device {

namespace {
constexpr double kTwoPi = 6.283185307179586476925286766559;
const char* const kPoseNames[7] = {"x", "y", "z", "theta_x", "theta_y", "theta_z", "rho"};

void require_finite7(const Vec7& v, const std::string& field) {
  for (int i = 0; i < 7; ++i) {
    if (!std::isfinite(v[i])) throw ConfigError(field + "." + kPoseNames[i], "must be finite");
  }
}
void require_positive_s(double v, const std::string& field) {
  if (!(v > 0.0) || !std::isfinite(v)) throw ConfigError(field, "must be a finite number > 0");
}
constexpr std::uint32_t bit(Transition t) noexcept {
  return 1u << static_cast<unsigned>(t);
}
/// The config's own ranges and the script's order (the poses are checked against the geometry
/// by SimDevice::check_scripted_poses).
void validate_config(const SimDeviceConfig& c) {
  if (!(c.encoder_resolution_mm > 0.0) || !std::isfinite(c.encoder_resolution_mm)) {
    throw ConfigError("sim.encoder_resolution_mm", "must be a finite number > 0");
  }
  if (!(c.noise_mm >= 0.0) || !std::isfinite(c.noise_mm)) {
    throw ConfigError("sim.noise_mm", "must be a finite number >= 0");
  }
  require_finite7(c.centre, "sim.centre");
  require_finite7(c.amplitude, "sim.amplitude");
  require_finite7(c.frequency_hz, "sim.frequency_hz");
  require_finite7(c.phase, "sim.phase");
  require_positive_s(c.period_s, "sim.period_s");
  require_positive_s(c.max_tension_rate_n_s, "sim.max_tension_rate_n_s");
  if (!(c.homing_time_s >= 0.0) || !std::isfinite(c.homing_time_s)) {
    throw ConfigError("sim.homing_time_s", "must be a finite number >= 0");
  }
  if (c.activate_polls < 1) throw ConfigError("sim.activate_polls", "must be >= 1");
  if (c.deactivate_polls < 1) throw ConfigError("sim.deactivate_polls", "must be >= 1");
  if (c.clear_faults_polls < 1) throw ConfigError("sim.clear_faults_polls", "must be >= 1");
  require_positive_s(c.activate_timeout_s, "sim.activate_timeout_s");
  require_positive_s(c.deactivate_timeout_s, "sim.deactivate_timeout_s");
  require_positive_s(c.clear_faults_timeout_s, "sim.clear_faults_timeout_s");
  require_positive_s(c.homing_timeout_s, "sim.homing_timeout_s");
  if (!(c.homing_timeout_s > c.homing_time_s)) {
    throw ConfigError("sim.homing_timeout_s", "must exceed homing_time_s");
  }
  for (std::size_t i = 0; i < c.inject.size(); ++i) {
    const SimFaultEvent& e = c.inject[i];
    const std::string where = "sim.inject[" + std::to_string(i) + "]";
    if (!(e.at_s >= 0.0) || !std::isfinite(e.at_s)) {
      throw ConfigError(where + ".at_s", "must be a finite number >= 0");
    }
    if (!(e.frames_lost_s >= 0.0) || !std::isfinite(e.frames_lost_s)) {
      throw ConfigError(where + ".duration_s", "must be a finite number >= 0");
    }
  }
  if (c.motion == SimMotion::kScript && c.script.size() < 2) {
    throw ConfigError("sim.script", "motion: script needs at least 2 waypoints");
  }
  if (!(c.script_repeat_s >= 0.0) || !std::isfinite(c.script_repeat_s) ||
      (c.script_repeat_s > 0.0 && !c.script.empty() &&
       !(c.script_repeat_s > c.script.back().at_s))) {
    throw ConfigError("sim.script_repeat_s",
                      "must be 0 (no repeat) or later than the last waypoint's at_s");
  }
  if (c.motion != SimMotion::kScript && !c.script.empty()) {
    throw ConfigError("sim.script", "only for motion: script");
  }
  for (std::size_t i = 0; i < c.script.size(); ++i) {
    const SimWaypoint& w = c.script[i];
    const std::string where = "sim.script[" + std::to_string(i) + "]";
    if (!(w.at_s >= 0.0) || !std::isfinite(w.at_s)) {
      throw ConfigError(where + ".at_s", "must be a finite number >= 0");
    }
    if (i > 0 && !(w.at_s > c.script[i - 1].at_s)) {
      throw ConfigError(where + ".at_s", "must be later than the waypoint before (" +
                                             std::to_string(c.script[i - 1].at_s) + " s)");
    }
    require_finite7(w.offset, where + ".offset");
  }
}
}  // namespace

SimDevice::SimDevice(const Geometry& geometry, const SimDeviceConfig& config)
    : BackendBase(geometry), config_(config), rng_(config.seed) {
  validate_config(config_);
  std::stable_sort(config_.inject.begin(), config_.inject.end(),
                   [](const SimFaultEvent& a, const SimFaultEvent& b) { return a.at_s < b.at_s; });
  centre_ = config_.centre_from_geometry ? centre_pose(geometry_) : config_.centre;
  check_scripted_poses();
  set_common_spec(config_);
  spec_.encoder_resolution_mm = config_.encoder_resolution_mm;
  applied_.setConstant(geometry_.t_min());
}

void SimDevice::check_scripted_poses() const {
  for (std::size_t i = 0; i < config_.script.size(); ++i) {
    const double rho = centre_[6] + config_.script[i].offset[6];
    const double lo = geometry_.spec().rho_min, hi = geometry_.spec().rho_max;
    if (!(rho >= lo - 1e-12 && rho <= hi + 1e-12)) {
      constexpr double kToDeg = 180.0 / std::numbers::pi;
      throw ConfigError("sim.script[" + std::to_string(i) + "].offset",
                        "the grasp ρ = centre + offset is " + std::to_string(rho * kToDeg) +
                            " deg, outside the geometry's [" + std::to_string(lo * kToDeg) + ", " +
                            std::to_string(hi * kToDeg) + "] deg");
    }
  }
  // Every pose the motion can reach at its extremes must close and give lengths. A script
  // moves on straight lines in pose space between waypoints: its waypoints and points along
  // each segment are checked, an error names the waypoint that ends the segment.
  if (config_.motion == SimMotion::kScript) {
    constexpr int kPerSegment = 8;
    for (std::size_t i = 0; i < config_.script.size(); ++i) {
      const int steps = i == 0 ? 1 : kPerSegment;
      for (int k = 0; k < steps; ++k) {
        const double a = i == 0 ? 0.0 : static_cast<double>(k + 1) / kPerSegment;
        const Vec7 off = i == 0
                             ? config_.script[0].offset
                             : Vec7(config_.script[i - 1].offset +
                                    a * (config_.script[i].offset - config_.script[i - 1].offset));
        IpkResult kin;
        const Status s = ipk(geometry_, Vec7(centre_ + off), kin);
        if (s != Status::kOk) {
          throw ConfigError("sim.script[" + std::to_string(i) + "].offset",
                            std::string("the scripted pose has no valid IPK (") + to_string(s) +
                                ")" + (i == 0 ? "" : " on the way from the waypoint before"));
        }
      }
    }
  }
  if (config_.motion == SimMotion::kScript && config_.script_repeat_s > 0.0) {
    constexpr int kPerSegment = 8;
    const Vec7 a = config_.script.back().offset, b = config_.script.front().offset;
    for (int k = 1; k <= kPerSegment; ++k) {
      IpkResult kin;
      const double u = static_cast<double>(k) / kPerSegment;
      const Status s = ipk(geometry_, Vec7(centre_ + a + u * (b - a)), kin);
      if (s != Status::kOk) {
        throw ConfigError("sim.script_repeat_s",
                          std::string("the way back to the first waypoint has no valid IPK (") +
                              to_string(s) + ")");
      }
    }
  }
  const int samples = config_.motion == SimMotion::kLissajous ? 64 : 1;
  for (int k = 0; k < samples && config_.motion != SimMotion::kScript; ++k) {
    const Vec7 p = scripted_pose(static_cast<double>(k) * 0.173);
    IpkResult kin;
    const Status s = ipk(geometry_, p, kin);
    if (s != Status::kOk) {
      throw ConfigError(config_.motion == SimMotion::kHold ? "sim.centre" : "sim.amplitude",
                        std::string("the scripted pose has no valid IPK (") + to_string(s) + ")");
    }
  }
}

void SimDevice::configure() {
  configured_ = true;
  enabled_ = false;
  homed_ = !config_.homing_required;  // the simulator's lengths are exact unless told otherwise
  tracker_.reset();
  polls_ = 0;
  applied_.setConstant(geometry_.t_min());
  rendered_.setZero();
}

Vec7 SimDevice::scripted_pose(double t) const noexcept {
  if (config_.motion == SimMotion::kHold) return centre_;
  if (config_.motion == SimMotion::kScript) {
    const std::vector<SimWaypoint>& w = config_.script;
    const double period = config_.script_repeat_s;
    if (period > 0.0 && t >= period) t = std::fmod(t, period);
    if (period > 0.0 && t >= w.back().at_s) {  // back to the first waypoint
      const double tau = (t - w.back().at_s) / (period - w.back().at_s);
      const double s = tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau));
      return centre_ + w.back().offset + s * (w.front().offset - w.back().offset);
    }
    if (!(t > w.front().at_s)) return centre_ + w.front().offset;
    if (t >= w.back().at_s) return centre_ + w.back().offset;
    // The segment [w[i-1], w[i]) holding t: the first waypoint later than t (no allocation).
    const auto next = std::upper_bound(w.begin(), w.end(), t,
                                       [](double v, const SimWaypoint& p) { return v < p.at_s; });
    const SimWaypoint& b = *next;
    const SimWaypoint& a = *(next - 1);
    const double tau = (t - a.at_s) / (b.at_s - a.at_s);
    const double s = tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau));
    return centre_ + a.offset + s * (b.offset - a.offset);
  }
  Vec7 p = centre_;
  for (int i = 0; i < 7; ++i) {
    p[i] +=
        config_.amplitude[i] * std::sin(kTwoPi * config_.frequency_hz[i] * t + config_.phase[i]);
  }
  return p;
}

std::uint32_t SimDevice::scripted_buttons(double t) const noexcept {
  if (config_.motion != SimMotion::kScript || buttons_set_) return config_.buttons;
  const std::vector<SimWaypoint>& w = config_.script;
  if (config_.script_repeat_s > 0.0 && t >= config_.script_repeat_s) {
    t = std::fmod(t, config_.script_repeat_s);
  }
  if (t < w.front().at_s) return config_.buttons;
  const auto next = std::upper_bound(w.begin(), w.end(), t,
                                     [](double v, const SimWaypoint& p) { return v < p.at_s; });
  return (next - 1)->buttons;
}

std::uint32_t SimDevice::faults() const noexcept {
  return faults_ | persistent_ | (frame_lost_now_ ? kFaultEncoderFrameLost : kFaultNone);
}

void SimDevice::set_persistent_faults(std::uint32_t bits) noexcept {
  persistent_ = bits & ~kFaultsSelfClearing;
  faults_ |= persistent_;
}

void SimDevice::set_stalled(Transition kind, bool stalled) noexcept {
  if (stalled) {
    stalled_ |= bit(kind);
  } else {
    stalled_ &= ~bit(kind);
  }
}

// --- Lifecycle ---

void SimDevice::begin(Transition t, std::int64_t now_ns) noexcept {
  polls_ = 0;
  if (t == Transition::kActivate && enabled_) tracker_.finish(now_ns);  // nothing to do
  if (t == Transition::kDeactivate) {
    enabled_ = false;  // the simulated drives drop power at once; the transition confirms it
    rendered_.setZero();
  }
  if (t == Transition::kHome) homed_ = false;  // a new run drops the old reference until done
}

const Pending& SimDevice::poll(std::int64_t now_ns) noexcept {
  advance(now_ns);
  if (holding()) {
    // The fault hold: the simulated drives are all reachable; t_min whatever the loop sends.
    applied_.setConstant(spec_.t_min);
    rendered_ = statics_valid_ ? Vec7(a_p_.transpose() * applied_) : Vec7::Zero();
  }
  return tracker_.pending();
}

void SimDevice::advance(std::int64_t now_ns) noexcept {
  const Pending& p = tracker_.pending();
  if (!p.in_progress()) return;
  const Transition kind = p.kind;
  if (tracker_.expired(now_ns)) {  // abandon towards the safe side
    if (kind == Transition::kActivate) enabled_ = false;
    if (kind == Transition::kHome) {
      homed_ = false;
      faults_ |= kFaultHoming;
    }
    return;
  }
  if ((stalled_ & bit(kind)) != 0) return;
  ++polls_;
  switch (kind) {
    case Transition::kActivate:
      if ((faults() & kFaultsBlockingCommand) != 0) {
        tracker_.fail(TransitionReason::kFault, now_ns);
      } else if (polls_ >= config_.activate_polls) {
        applied_.setConstant(geometry_.t_min());  // the drives start at pretension
        enabled_ = true;
        tracker_.finish(now_ns);
      }
      break;
    case Transition::kDeactivate:
      if (polls_ >= config_.deactivate_polls) tracker_.finish(now_ns);
      break;
    case Transition::kHome:
      if ((faults() & kFaultsBlockingCommand) != 0) {
        faults_ |= kFaultHoming;
        tracker_.fail(TransitionReason::kFault, now_ns);
      } else if (now_ns - p.started_ns >=
                 static_cast<std::int64_t>(std::llround(config_.homing_time_s * 1e9))) {
        homed_ = true;
        tracker_.finish(now_ns);
      }
      break;
    case Transition::kClearFaults:
      if (polls_ >= config_.clear_faults_polls) {
        faults_ = persistent_;  // what still has a cause comes back at once
        if (persistent_ != 0) {
          tracker_.fail(TransitionReason::kFaultsRemain, now_ns);
        } else {
          tracker_.finish(now_ns);
        }
      }
      break;
    case Transition::kNone:
      break;
  }
}

// --- Cycle I/O ---

void SimDevice::run_scripted_faults(double t) noexcept {
  while (next_event_ < config_.inject.size() && config_.inject[next_event_].at_s <= t) {
    const SimFaultEvent& e = config_.inject[next_event_++];
    inject_faults(e.faults);
    if (e.frames_lost_s > 0.0)
      frames_lost_until_s_ = std::max(frames_lost_until_s_, e.at_s + e.frames_lost_s);
  }
}

void SimDevice::sample(std::int64_t now_ns, EncoderSample& out) noexcept {
  if (!started_) {
    started_ = true;
    start_ns_ = now_ns;
  }
  const double t = 1e-9 * static_cast<double>(now_ns - start_ns_);
  run_scripted_faults(t);
  true_pose_ = scripted_pose(t);
  out.buttons = scripted_buttons(t);
  statics_valid_ = statics(geometry_, true_pose_, config_.wrench, statics_) == Status::kOk &&
                   velocity_map(statics_.at, a_p_) == Status::kOk;
  true_q_ = statics_.kin.q;
  const double step = config_.encoder_resolution_mm;
  for (int j = 0; j < 8; ++j) {
    const double noisy = true_q_[j] + offset_[j] + config_.noise_mm * noise_(rng_);
    out.q[j] = step * std::round(noisy / step);
  }
  frame_lost_now_ = frames_lost_ || t < frames_lost_until_s_ || !statics_valid_;
}

void SimDevice::command_rejected() noexcept {
  ++rejected_;
  faults_ |= kFaultCommandRejected;
}

void SimDevice::apply(const MotorCommand& cmd) noexcept {
  ++accepted_;
  applied_ = cmd.tension;
  rendered_ = statics_valid_ ? Vec7(a_p_.transpose() * applied_) : Vec7::Zero();
}

}  // namespace cdhd::device
