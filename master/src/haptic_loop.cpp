// The haptic loop core: one cycle per `step`, real-time safe after construction.
#include "cdhd/master/haptic_loop.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <string>

namespace cdhd::master {

using device::ConfigError;
using device::Vec7;
using device::Vec8;

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kMmPerM = 1000.0;

std::string field(std::size_t i, const char* name) {
  return "sources[" + std::to_string(i) + "]." + name;
}
void require_positive(double v, const std::string& name) {
  if (!(v > 0.0) || !std::isfinite(v)) throw ConfigError(name, "must be a finite number > 0");
}

/// SI wrench (N, N*m) -> model units (N, N*mm).
Vec7 to_model(const std::array<double, 7>& w) noexcept {
  Vec7 f;
  for (int i = 0; i < 3; ++i) f[i] = w[i];
  for (int i = 3; i < 7; ++i) f[i] = w[i] * kMmPerM;
  return f;
}
std::array<double, 7> to_si(const Vec7& f) noexcept {
  std::array<double, 7> w{};
  for (int i = 0; i < 3; ++i) w[i] = f[i];
  for (int i = 3; i < 7; ++i) w[i] = f[i] / kMmPerM;
  return w;
}
/// Scales the 3-vector at `offset` down to norm `limit` (direction kept).
void saturate(Vec7& f, int offset, double limit) noexcept {
  const double n = f.segment<3>(offset).norm();
  if (n > limit) f.segment<3>(offset) *= limit / n;
}
}  // namespace

const char* to_string(OperatingState s) noexcept {
  switch (s) {
    case OperatingState::kDisabled: return "DISABLED";
    case OperatingState::kEnabled: return "ENABLED";
    case OperatingState::kPaused: return "PAUSED";
    case OperatingState::kFault: return "FAULT";
  }
  return "UNKNOWN";
}

const char* to_string(StateReason r) noexcept {
  switch (r) {
    case StateReason::kNone: return "none";
    case StateReason::kStartup: return "startup";
    case StateReason::kCommand: return "command";
    case StateReason::kPresenceLost: return "presence lost";
    case StateReason::kDeviceFault: return "device fault";
    case StateReason::kEncoderInvalid: return "encoder frames invalid";
    case StateReason::kEncoderJump: return "implausible encoder jump";
    case StateReason::kDpkNotConverged: return "direct kinematics did not converge";
    case StateReason::kDeviceWriteFailed: return "motor command refused";
    case StateReason::kTensionOutOfBounds: return "tension outside bounds";
  }
  return "unknown";
}

const char* to_string(StateCommandKind k) noexcept {
  switch (k) {
    case StateCommandKind::kEnable: return "enable";
    case StateCommandKind::kDisable: return "disable";
    case StateCommandKind::kPause: return "pause";
    case StateCommandKind::kResume: return "resume";
    case StateCommandKind::kClearFault: return "clear_fault";
  }
  return "unknown";
}

const char* to_string(RejectCause c) noexcept {
  switch (c) {
    case RejectCause::kNonFinite: return "non-finite value";
    case RejectCause::kForceRange: return "force out of range";
    case RejectCause::kMomentRange: return "moment out of range";
    case RejectCause::kGraspRange: return "grasp moment out of range";
  }
  return "accepted";
}

void validate(const LoopConfig& c) {
  if (!(c.rate_hz >= 100.0 && c.rate_hz <= 10000.0)) {
    throw ConfigError("loop.rate_hz", "must be in [100, 10000]");
  }
  if (!(c.status_rate_hz > 0.0 && c.status_rate_hz <= c.rate_hz)) {
    throw ConfigError("loop.status_rate_hz", "must be in (0, rate_hz]");
  }
  if (!(c.fault_hold_s >= 0.0) || !std::isfinite(c.fault_hold_s)) {
    throw ConfigError("loop.fault_hold_s", "must be a finite number >= 0");
  }
  require_positive(c.max_cable_speed_mm_s, "loop.max_cable_speed_mm_s");
  require_positive(c.max_dpk_residual_mm, "loop.max_dpk_residual_mm");
  require_positive(c.velocity_cutoff_hz, "loop.velocity_cutoff_hz");
  if (c.dpk.max_iterations < 1) throw ConfigError("loop.dpk_max_iterations", "must be >= 1");
  if (c.sources.size() > static_cast<std::size_t>(kMaxSources)) {
    throw ConfigError("sources", "at most " + std::to_string(kMaxSources) + " force sources");
  }
  std::set<std::uint32_t> ids;
  std::set<std::string> names;
  for (std::size_t i = 0; i < c.sources.size(); ++i) {
    const SourceConfig& s = c.sources[i];
    if (s.name.empty()) throw ConfigError(field(i, "name"), "must not be empty");
    if (!names.insert(s.name).second) throw ConfigError(field(i, "name"), "duplicate '" + s.name + "'");
    if (!ids.insert(s.id).second) {
      throw ConfigError(field(i, "id"), "duplicate source id " + std::to_string(s.id));
    }
    if (!(s.gain >= 0.0) || !std::isfinite(s.gain)) throw ConfigError(field(i, "gain"), "must be a finite number >= 0");
    require_positive(s.max_force_n, field(i, "max_force_n"));
    require_positive(s.max_moment_nm, field(i, "max_moment_nm"));
    require_positive(s.max_grasp_nm, field(i, "max_grasp_nm"));
    require_positive(s.reject_force_n, field(i, "reject_force_n"));
    require_positive(s.reject_moment_nm, field(i, "reject_moment_nm"));
    require_positive(s.reject_grasp_nm, field(i, "reject_grasp_nm"));
    require_positive(s.fade_out_s, field(i, "fade_out_s"));
    require_positive(s.fade_in_s, field(i, "fade_in_s"));
    require_positive(s.stale_after_s, field(i, "stale_after_s"));
  }
}

HapticLoop::HapticLoop(const LoopConfig& config, device::Device& device, LoopIo& io)
    : config_(config), device_(device), io_(io), geometry_(device.geometry()) {
  validate(config_);
  period_s_ = 1.0 / config_.rate_hz;
  status_every_ = std::max<std::int64_t>(1, std::llround(config_.rate_hz / config_.status_rate_hz));
  source_count_ = static_cast<int>(config_.sources.size());
  for (int i = 0; i < source_count_; ++i) sources_[i].cfg = config_.sources[i];
  command_.tension.setConstant(geometry_.t_min());
  hold_pretension();
}

int HapticLoop::source_index(std::uint32_t id) const noexcept {
  for (int i = 0; i < source_count_; ++i) {
    if (sources_[i].cfg.id == id) return i;
  }
  return -1;
}

void HapticLoop::emit(LoopEventKind kind, std::int64_t now_ns, std::uint8_t source,
                      std::uint8_t code) noexcept {
  LoopEvent e;
  e.stamp_ns = now_ns;
  e.kind = kind;
  e.state = state_;
  e.reason = reason_;
  e.source = source;
  e.code = code;
  e.device_faults = device_.faults();
  if (!events_.push(e)) ++counters_.events_dropped;  // a full log drops, never blocks
}

void HapticLoop::transition(OperatingState to, StateReason why, std::int64_t now_ns) noexcept {
  state_ = to;
  reason_ = why;
  ++counters_.transitions;
  StateSample s;
  s.state = to;
  s.reason = why;
  s.device_faults = device_.faults();
  s.stamp_ns = now_ns;
  s.transitions = counters_.transitions;
  io_.post_state(s);
  emit(LoopEventKind::kStateChanged, now_ns);
}

void HapticLoop::fault(StateReason why, std::int64_t now_ns) noexcept {
  if (state_ == OperatingState::kFault) return;  // the first cause stays the reason
  fault_since_ns_ = now_ns;
  drives_off_ = false;
  transition(OperatingState::kFault, why, now_ns);
}

void HapticLoop::activate(std::int64_t now_ns) noexcept {
  hold_pretension();
  StateSample s;
  s.state = state_;
  s.reason = reason_;
  s.stamp_ns = now_ns;
  io_.post_state(s);
  if (device_.enable() != device::DeviceStatus::kOk) fault(StateReason::kDeviceFault, now_ns);
}

void HapticLoop::deactivate(std::int64_t now_ns) noexcept {
  hold_pretension();
  command_.stamp_ns = now_ns;
  (void)device_.write(command_);
  device_.disable();
  drives_off_ = true;
  if (state_ == OperatingState::kEnabled || state_ == OperatingState::kPaused) {
    transition(OperatingState::kDisabled, StateReason::kCommand, now_ns);
  }
}

void HapticLoop::handle_commands(std::int64_t now_ns) noexcept {
  StateCommand cmd;
  while (commands_.pop(cmd)) apply_command(cmd, now_ns);
  while (io_.pop_command(cmd)) apply_command(cmd, now_ns);
}

void HapticLoop::apply_command(const StateCommand& cmd, std::int64_t now_ns) noexcept {
  ++counters_.commands;
  bool refused = false;
  switch (cmd.kind) {
    case StateCommandKind::kEnable:
    case StateCommandKind::kResume: {
      if (state_ == OperatingState::kEnabled) break;
      const bool present = !config_.pause_on_presence_lost ||
                           (encoders_.buttons & device::kButtonPresence) != 0;
      if (state_ == OperatingState::kFault || !pose_valid_ || device_.faults() != 0 || !present ||
          (cmd.kind == StateCommandKind::kResume && state_ != OperatingState::kPaused)) {
        refused = true;
        break;
      }
      if (!device_.enabled() && device_.enable() != device::DeviceStatus::kOk) {
        refused = true;
        break;
      }
      drives_off_ = false;
      for (int i = 0; i < source_count_; ++i) sources_[i].status.weight = 0.0;  // soft start
      transition(OperatingState::kEnabled, StateReason::kCommand, now_ns);
      break;
    }
    case StateCommandKind::kPause:
      if (state_ == OperatingState::kEnabled) {
        transition(OperatingState::kPaused, StateReason::kCommand, now_ns);
      } else if (state_ != OperatingState::kPaused) {
        refused = true;
      }
      break;
    case StateCommandKind::kDisable:
      if (state_ == OperatingState::kEnabled || state_ == OperatingState::kPaused) {
        transition(OperatingState::kDisabled, StateReason::kCommand, now_ns);
      } else if (state_ == OperatingState::kFault) {
        refused = true;  // a fault is cleared, not disabled away
      }
      break;
    case StateCommandKind::kClearFault:
      if (state_ != OperatingState::kFault) break;
      if (device_.clear_faults() != 0 || !encoders_.valid) {
        refused = true;
        break;
      }
      if (!device_.enabled() && device_.enable() != device::DeviceStatus::kOk) {
        refused = true;
        break;
      }
      drives_off_ = false;
      transition(OperatingState::kDisabled, StateReason::kCommand, now_ns);
      break;
  }
  if (refused) {
    ++counters_.commands_refused;
    emit(LoopEventKind::kCommandRefused, now_ns, 0, static_cast<std::uint8_t>(cmd.kind));
  }
}

bool HapticLoop::measure(std::int64_t now_ns) noexcept {
  (void)device_.read(now_ns, encoders_);  // the sample's flags carry the cause
  constexpr std::uint32_t kDeviceFaults = device::kFaultDrive | device::kFaultBusOff |
                                          device::kFaultCommunication |
                                          device::kFaultCommandRejected;
  if ((encoders_.faults & kDeviceFaults) != 0) {
    ++counters_.device_faults;
    fault(StateReason::kDeviceFault, now_ns);
  }
  if (!encoders_.valid || !encoders_.q.allFinite()) {
    ++counters_.encoder_faults;
    fault(StateReason::kEncoderInvalid, now_ns);
    pose_valid_ = false;
    q_prev_valid_ = false;
    return false;
  }
  // Time since the previous reading (the nominal period for the first one or a late stamp).
  const double dt_reading = q_prev_valid_
      ? std::max(1e-9 * static_cast<double>(encoders_.stamp_ns - q_prev_ns_), period_s_)
      : period_s_;
  if (q_prev_valid_) {
    const double dt = dt_reading;
    const double step = (encoders_.q - q_prev_).cwiseAbs().maxCoeff();
    if (step > config_.max_cable_speed_mm_s * dt) {
      ++counters_.encoder_faults;
      fault(StateReason::kEncoderJump, now_ns);
      pose_valid_ = false;  // the next solve starts cold
    }
  }
  q_prev_ = encoders_.q;
  q_prev_ns_ = encoders_.stamp_ns;
  q_prev_valid_ = true;

  device::Status s;
  if (pose_valid_) {
    s = device::dpk(geometry_, encoders_.q, pose_, config_.dpk, dpk_);
  } else {
    ++counters_.dpk_cold;
    s = device::dpk_cold(geometry_, encoders_.q, config_.dpk, dpk_);
  }
  if (s != device::Status::kOk || !dpk_.converged || !(dpk_.residual <= config_.max_dpk_residual_mm) ||
      !dpk_.p.allFinite()) {
    ++counters_.dpk_failures;
    fault(StateReason::kDpkNotConverged, now_ns);
    pose_valid_ = false;
    return false;
  }

  const double dt = dt_reading;
  if (pose_valid_) {
    Vec7 raw;
    raw.head<3>() = (dpk_.p.head<3>() - pose_.head<3>()) / dt;
    const device::Mat3 r_now = device::rotation_from_vector(dpk_.p.segment<3>(3));
    const device::Mat3 r_prev = device::rotation_from_vector(pose_.segment<3>(3));
    raw.segment<3>(3) = device::vector_from_rotation(r_now * r_prev.transpose()) / dt;
    raw[6] = (dpk_.p[6] - pose_[6]) / dt;
    const double tau = 1.0 / (2.0 * kPi * config_.velocity_cutoff_hz);
    twist_ += (dt / (dt + tau)) * (raw - twist_);
  } else {
    twist_.setZero();
  }
  pose_ = dpk_.p;
  pose_valid_ = true;
  return true;
}

void HapticLoop::publish_pose(std::int64_t now_ns) noexcept {
  (void)now_ns;
  PoseSample p;
  p.stamp_ns = encoders_.stamp_ns;
  for (int i = 0; i < 3; ++i) {
    p.position[i] = pose_[i] / kMmPerM;
    p.rotation[i] = pose_[3 + i];
    p.velocity[i] = twist_[i] / kMmPerM;
    p.angular_velocity[i] = twist_[3 + i];
  }
  p.grasp = pose_[6];
  p.grasp_rate = twist_[6];
  p.buttons = encoders_.buttons;
  pose_seq_ = io_.post_pose(p);
  const std::size_t slot = pose_seq_ & (kStampRing - 1);
  pose_stamp_[slot] = p.stamp_ns;
  pose_stamp_seq_[slot] = pose_seq_;
  ++counters_.poses;
}

RejectCause HapticLoop::check(const Source& s, const ForceCommand& c) const noexcept {
  for (double v : c.wrench) {
    if (!std::isfinite(v)) return RejectCause::kNonFinite;
  }
  const auto norm3 = [&](int o) {
    return std::sqrt(c.wrench[o] * c.wrench[o] + c.wrench[o + 1] * c.wrench[o + 1] +
                     c.wrench[o + 2] * c.wrench[o + 2]);
  };
  if (norm3(0) > s.cfg.reject_force_n) return RejectCause::kForceRange;
  if (norm3(3) > s.cfg.reject_moment_nm) return RejectCause::kMomentRange;
  if (std::abs(c.wrench[6]) > s.cfg.reject_grasp_nm) return RejectCause::kGraspRange;
  return RejectCause{0};
}

void HapticLoop::update_sources(std::int64_t now_ns, double dt) noexcept {
  for (int i = 0; i < source_count_; ++i) {
    Source& s = sources_[i];
    const auto index = static_cast<std::uint8_t>(i);
    ForceCommand c;
    const bool fresh = io_.read_force(i, c);
    const SourceLink link = io_.link(i);  // after the read: a miss before the sample is older
    if (fresh) {
      const RejectCause cause = check(s, c);
      if (cause != RejectCause{0}) {
        ++s.status.rejected;
        if (!s.in_reject_burst) emit(LoopEventKind::kSampleRejected, now_ns, index, static_cast<std::uint8_t>(cause));
        s.in_reject_burst = true;
      } else {
        if (s.has_sample && c.seq > s.last.seq + 1) s.status.superseded += c.seq - s.last.seq - 1;
        s.last = c;
        s.has_sample = true;
        s.in_reject_burst = false;
        s.last_seen_ns = now_ns;
        s.misses_seen = link.deadline_misses;
        ++s.status.accepted;
        const std::size_t slot = c.echo_seq & (kStampRing - 1);
        if (c.rx_ns > 0 && c.echo_seq != 0 && pose_stamp_seq_[slot] == c.echo_seq) {
          s.status.last_rtt_ns = c.rx_ns - pose_stamp_[slot];
          s.rtt.add(s.status.last_rtt_ns);
        }
        Vec7 f = to_model(c.wrench) * s.cfg.gain;
        saturate(f, 0, s.cfg.max_force_n);
        saturate(f, 3, s.cfg.max_moment_nm * kMmPerM);
        f[6] = std::clamp(f[6], -s.cfg.max_grasp_nm * kMmPerM, s.cfg.max_grasp_nm * kMmPerM);
        s.contribution = f;
      }
    }
    const std::uint64_t misses = link.deadline_misses;
    s.status.deadline_misses = misses;
    const auto stale_ns = static_cast<std::int64_t>(s.cfg.stale_after_s * 1e9);
    const bool healthy = s.has_sample && link.alive &&
                         misses == s.misses_seen && (now_ns - s.last_seen_ns) <= stale_ns;
    if (healthy != s.status.healthy) {
      emit(healthy ? LoopEventKind::kSourceReturned : LoopEventKind::kSourceLost, now_ns, index);
      s.status.healthy = healthy;
    }
    double& w = s.status.weight;
    w = healthy ? std::min(1.0, w + dt / s.cfg.fade_in_s) : std::max(0.0, w - dt / s.cfg.fade_out_s);
  }
}

void HapticLoop::blend() noexcept {
  requested_.setZero();
  for (int i = 0; i < source_count_; ++i) {
    requested_ += sources_[i].status.weight * sources_[i].contribution;
  }
}

void HapticLoop::hold_pretension() noexcept {
  command_.tension.setConstant(geometry_.t_min());
  tensions_.t.setZero();
  tensions_.t.head<8>() = command_.tension;
  tensions_.scale = 0.0;
  tensions_.lambda = 0.0;
  tensions_.residual = 0.0;
  commanded_.setZero();
}

void HapticLoop::compute_tensions(std::int64_t now_ns) noexcept {
  // ENABLED: the blended wrench; DISABLED and PAUSED: zero wrench (pretension only).
  const Vec7 f = state_ == OperatingState::kEnabled ? requested_ : Vec7::Zero();
  device::Status s = device::statics(geometry_, pose_, config_.wrench, statics_);
  if (s == device::Status::kOk) {
    s = device::distribute(statics_.at, statics_.ns, f, geometry_.t_min(), geometry_.t_max(), tensions_);
  }
  if (s != device::Status::kOk) {
    ++counters_.distribution_failures;
    if (!distribution_burst_) emit(LoopEventKind::kDistributionFailed, now_ns, 0, static_cast<std::uint8_t>(s));
    distribution_burst_ = true;
    hold_pretension();
    return;
  }
  distribution_burst_ = false;
  bool in_bounds = tensions_.t.allFinite();
  for (int i = 0; i < 18 && in_bounds; ++i) {
    in_bounds = tensions_.t[i] >= geometry_.t_min() && tensions_.t[i] <= geometry_.t_max();
  }
  if (!in_bounds || !(tensions_.scale >= 0.0 && tensions_.scale <= 1.0)) {
    fault(StateReason::kTensionOutOfBounds, now_ns);
    hold_pretension();
    return;
  }
  if (tensions_.scale < 1.0 && state_ == OperatingState::kEnabled) ++counters_.scaled_cycles;
  commanded_ = tensions_.scale * f;
  command_.tension = tensions_.t.head<8>();
}

void HapticLoop::send(std::int64_t now_ns) noexcept {
  command_.stamp_ns = now_ns;
  if (drives_off_) return;
  const device::DeviceStatus r = device_.write(command_);
  if (r == device::DeviceStatus::kOk) return;
  ++counters_.device_write_errors;
  if (r == device::DeviceStatus::kRejected) {
    fault(StateReason::kDeviceWriteFailed, now_ns);
  } else if (r == device::DeviceStatus::kFault ||
             (r == device::DeviceStatus::kNotEnabled && state_ == OperatingState::kEnabled)) {
    fault(StateReason::kDeviceFault, now_ns);
  }
}

void HapticLoop::publish_status(std::int64_t now_ns) noexcept {
  StatusSnapshot& st = status_;
  st.seq = ++status_seq_;
  st.stamp_ns = now_ns;
  st.state = state_;
  st.reason = reason_;
  st.device_faults = device_.faults();
  for (int j = 0; j < 8; ++j) st.lengths[j] = encoders_.q[j] / kMmPerM;
  for (int j = 0; j < 18; ++j) st.tensions[j] = tensions_.t[j];
  st.force_scale = tensions_.scale;
  st.wrench = to_si(commanded_);
  st.requested = to_si(requested_);
  st.dpk_iterations = dpk_.iterations;
  st.dpk_residual = dpk_.residual / kMmPerM;
  st.source_count = source_count_;
  for (int i = 0; i < source_count_; ++i) st.sources[i] = sources_[i].status;
  st.timing = timing_;
  st.counters = counters_;
  io_.post_status(st);
}

OperatingState HapticLoop::step(std::int64_t now_ns) noexcept {
  const double dt = stepped_ ? std::clamp(1e-9 * static_cast<double>(now_ns - last_step_ns_), 0.0, 4.0 * period_s_)
                             : period_s_;
  stepped_ = true;
  last_step_ns_ = now_ns;

  if (measure(now_ns)) publish_pose(now_ns);
  handle_commands(now_ns);  // after the measurement: an enable needs a valid pose
  if (state_ == OperatingState::kEnabled && config_.pause_on_presence_lost &&
      (encoders_.buttons & device::kButtonPresence) == 0) {
    transition(OperatingState::kPaused, StateReason::kPresenceLost, now_ns);
  }
  update_sources(now_ns, dt);
  blend();
  if (state_ != OperatingState::kFault && pose_valid_) {
    compute_tensions(now_ns);
  } else {
    hold_pretension();
  }
  send(now_ns);

  if (state_ == OperatingState::kFault && !drives_off_ &&
      now_ns - fault_since_ns_ >= static_cast<std::int64_t>(config_.fault_hold_s * 1e9)) {
    device_.disable();
    drives_off_ = true;
    emit(LoopEventKind::kDrivesOff, now_ns);
  }
  ++counters_.cycles;
  if (static_cast<std::int64_t>(counters_.cycles % static_cast<std::uint64_t>(status_every_)) == 0) {
    publish_status(now_ns);
  }
  return state_;
}

}  // namespace cdhd::master
