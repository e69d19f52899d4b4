// The haptic loop: one cycle per `step`, real-time safe after construction.
#include "cdhd/master/haptic_loop.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "cdhd/common/clock.hpp"
#include "cdhd/common/config_error.hpp"
#include "cdhd/common/units.hpp"

namespace cdhd::master {

using common::ConfigError;
using device::Vec7;
using Kind = msg::OperatingStateKind;
using Reason = msg::StateReason;

namespace {
using common::units::mm_to_m;
using common::units::nmm_to_nm;

/// Model units (N, N*mm) -> SI wrench (N, N*m).
msg::Wrench7 to_si(const Vec7& f) noexcept {
  msg::Wrench7 w{};
  for (int i = 0; i < 3; ++i) w[i] = f[i];
  for (int i = 3; i < 7; ++i) w[i] = nmm_to_nm(f[i]);
  return w;
}

device::EstimatorConfig estimator_config(const LoopConfig& c) {
  device::EstimatorConfig e = c.estimator;
  e.rate_hz = c.rate_hz;
  return e;
}

SupervisorConfig supervisor_config(const LoopConfig& c) {
  validate(c);
  SupervisorConfig s;
  s.fault_hold_s = c.fault_hold_s;
  s.pause_on_presence_lost = c.pause_on_presence_lost;
  return s;
}
}  // namespace

void validate(const LoopConfig& c) {
  common::require_range("loop.rate_hz", c.rate_hz, 100.0, 10000.0);
  if (!(c.status_rate_hz > 0.0 && c.status_rate_hz <= c.rate_hz)) {
    throw ConfigError("loop.status_rate_hz", "must be in (0, rate_hz]");
  }
  common::require_non_negative("loop.fault_hold_s", c.fault_hold_s);
  if (c.stall_periods < 2) throw ConfigError("loop.stall_periods", "must be >= 2");
  device::validate(
      estimator_config(c));  // rate, speeds, residual, cut-off, DPK and cold-start budgets
  validate(c.sources);
}

HapticLoop::HapticLoop(const LoopConfig& config, device::Device& device, LoopIo& io)
    : config_(config),
      device_(device),
      io_(io),
      geometry_(device.geometry()),
      arbiter_(config.sources, events_),
      supervisor_(supervisor_config(config), device, io, events_, counters_),
      estimator_(device.geometry(), estimator_config(config)) {
  period_s_ = 1.0 / config_.rate_hz;
  status_every_ = std::max<std::int64_t>(1, std::llround(config_.rate_hz / config_.status_rate_hz));
  stall_ns_ =
      static_cast<std::int64_t>(std::llround(config_.stall_periods * 1e9 / config_.rate_hz));
  hold_pretension();
}

void HapticLoop::activate(std::int64_t now_ns) noexcept {
  hold_pretension();
  supervisor_.activate(now_ns);
}

void HapticLoop::deactivate(std::int64_t now_ns) noexcept {
  hold_pretension();
  command_.stamp_ns = now_ns;
  if (!supervisor_.drives_off()) (void)device_.write(command_);
  supervisor_.deactivate(now_ns, Reason::kDurationElapsed);
}

void HapticLoop::handle_commands(std::int64_t now_ns) noexcept {
  const MeasurementState m{estimator_.valid(), encoders_.valid, encoders_.buttons};
  msg::OperatingStateCommand cmd;
  const auto apply = [&] {
    if (supervisor_.apply(cmd, m, now_ns)) arbiter_.restart();  // soft start
  };
  while (commands_.pop(cmd)) apply();
  while (io_.pop_command(cmd)) apply();
}

bool HapticLoop::measure(std::int64_t now_ns) noexcept {
  const device::DeviceResult read = device_.read(now_ns, encoders_);
  if (read == device::DeviceResult::kNotHomed) {  // not calibrated yet: no pose, no fault
    estimator_.reset();
    return false;
  }
  // Every other fault bit but the self-clearing frame loss (that one shows as an invalid
  // reading).
  constexpr std::uint32_t kDeviceFaults = device::kFaultDrive | device::kFaultBusOff |
                                          device::kFaultCommunication |
                                          device::kFaultCommandRejected | device::kFaultHoming;
  if ((encoders_.faults & device::kFaultEncoderJump) != 0) {  // the backend's own jump check
    ++counters_.encoder_faults;
    supervisor_.fault(Reason::kEncoderJump, now_ns);
  }
  if ((encoders_.faults & kDeviceFaults) != 0) {
    ++counters_.device_faults;
    supervisor_.fault(Reason::kDeviceFault, now_ns);
  }
  if (hold_reading_gap(now_ns)) return false;
  const device::EstimateStatus e = estimator_.update(encoders_);
  counters_.dpk_cold = estimator_.counters().cold_starts;
  switch (e) {
    case device::EstimateStatus::kOk:
      return true;
    case device::EstimateStatus::kColdStarting:  // bounded work per cycle: no pose yet
      return false;
    case device::EstimateStatus::kEncoderInvalid:
      ++counters_.encoder_faults;
      supervisor_.fault(Reason::kEncoderInvalid, now_ns);
      return false;
    case device::EstimateStatus::kEncoderJump:
      ++counters_.encoder_faults;
      supervisor_.fault(Reason::kEncoderJump, now_ns);
      return false;
    case device::EstimateStatus::kNotConverged:
      ++counters_.dpk_failures;
      supervisor_.fault(Reason::kDpkNotConverged, now_ns);
      return false;
  }
  return false;
}

bool HapticLoop::hold_reading_gap(std::int64_t now_ns) noexcept {
  // Only lost frames (no other bit): the device says for how long that is not yet a fault.
  if (!encoders_.valid && encoders_.faults == device::kFaultEncoderFrameLost) {
    if (!in_reading_gap_) {
      in_reading_gap_ = true;
      reading_gap_first_ns_ = now_ns;
      reading_gap_cycles_ = 0;
      estimator_.reset();  // no pose: the tensions are t_min (step())
    }
    ++reading_gap_cycles_;
    return now_ns - reading_gap_first_ns_ < device_.spec().reading_gap_ns;  // else FAULT
  }
  if (in_reading_gap_) {
    in_reading_gap_ = false;
    if (encoders_.valid && !supervisor_.in_fault()) {
      ++reading_gaps_;
      fade_in_again();
      LoopEvent e;
      e.stamp_ns = now_ns;
      e.kind = LoopEventKind::kReadingGap;
      e.state = supervisor_.state();
      e.code = static_cast<std::uint8_t>(std::min<std::uint64_t>(reading_gap_cycles_, 255));
      events_.emit(e);
    }
  }
  return false;
}

void HapticLoop::fade_in_again() noexcept {
  arbiter_.restart();
  estimator_.reset();  // the handle moved meanwhile: a (bounded) cold start, not a far warm one
}

void HapticLoop::publish_pose() noexcept {
  const Vec7& pose = estimator_.pose();
  const Vec7& twist = estimator_.twist();
  msg::PoseGrasp& p = pose_msg_;
  p.header.stamp_ns = 0;  // the writer stamps it with the wire clock
  for (int i = 0; i < 3; ++i) {
    p.position[i] = mm_to_m(pose[i]);
    p.linear_velocity[i] = mm_to_m(twist[i]);
    p.angular_velocity[i] = twist[3 + i];
  }
  const Eigen::Vector3d rv = pose.segment<3>(3);
  const double angle = rv.norm();
  const Eigen::Quaterniond q = angle > 1e-12
                                   ? Eigen::Quaterniond(Eigen::AngleAxisd(angle, rv / angle))
                                   : Eigen::Quaterniond::Identity();
  p.orientation = {q.w(), q.x(), q.y(), q.z()};
  p.grasp = pose[6];
  p.grasp_rate = twist[6];
  p.buttons = encoders_.buttons;
  pose_seq_ = io_.post_pose(p);
  arbiter_.pose_sent(pose_seq_, encoders_.stamp_ns);
  ++counters_.poses;
}

void HapticLoop::hold_pretension() noexcept {
  command_.tension.setConstant(geometry_.t_min());
  tensions_.t.head<8>() = command_.tension;
  // The passive cables carry what the motor cables at t_min give at this pose (the platform's
  // internal equilibrium, t_p = -A22^-1 A21 t_a); without a solved pose (the estimator's cold
  // start after a stall, a DPK that did not converge) they are not known: NaN in the status,
  // never 0 N, which reads as ten slack cables.
  if (estimator_.valid() && estimator_.statics_valid()) {
    tensions_.t.tail<10>().noalias() = -estimator_.statics().ns.x * command_.tension;
  } else {
    tensions_.t.tail<10>().setConstant(std::numeric_limits<double>::quiet_NaN());
  }
  tensions_.scale = 0.0;
  tensions_.lambda = 0.0;
  tensions_.residual = 0.0;
  commanded_.setZero();
}

bool HapticLoop::compute_tensions(std::int64_t now_ns) noexcept {
  // ENABLED: the blended wrench; DISABLED and PAUSED: zero wrench (pretension only).
  const Vec7 f = supervisor_.renders_force() ? requested_ : Vec7::Zero();
  // The estimator's statics at the pose it solved (its last iterate): no second evaluation.
  const device::StaticsData* st = &estimator_.statics();
  device::Status s = device::Status::kOk;
  if (!estimator_.statics_valid()) {
    s = device::statics(geometry_, estimator_.pose(), config_.estimator.wrench, statics_);
    st = &statics_;
  }
  if (s == device::Status::kOk) {
    s = device::distribute(st->at, st->ns, f, geometry_.t_min(), geometry_.t_max(), tensions_);
  }
  if (s != device::Status::kOk) {
    ++counters_.distribution_failures;
    if (!distribution_burst_) {
      LoopEvent e;
      e.stamp_ns = now_ns;
      e.kind = LoopEventKind::kDistributionFailed;
      e.code = static_cast<std::uint8_t>(s);
      events_.emit(e);
    }
    distribution_burst_ = true;
    hold_pretension();
    return false;
  }
  distribution_burst_ = false;
  bool in_bounds = tensions_.t.allFinite();
  for (int i = 0; i < 18 && in_bounds; ++i) {
    in_bounds = tensions_.t[i] >= geometry_.t_min() && tensions_.t[i] <= geometry_.t_max();
  }
  if (!in_bounds || !(tensions_.scale >= 0.0 && tensions_.scale <= 1.0)) {
    supervisor_.fault(Reason::kTensionOutOfBounds, now_ns);
    hold_pretension();
    return false;
  }
  if (tensions_.scale < 1.0 && supervisor_.renders_force()) ++counters_.scaled_cycles;
  commanded_ = tensions_.scale * f;
  command_.tension = tensions_.t.head<8>();
  return true;
}

void HapticLoop::track_extremes(bool distributed) noexcept {
  Extremes& x = extremes_;
  const double mmin = command_.tension.minCoeff();
  const double mmax = command_.tension.maxCoeff();
  const double force = commanded_.head<3>().norm();
  if (!extremes_started_) {
    x.motor_min_n = mmin;
    x.motor_max_n = mmax;
    x.all_min_n = mmin;
    x.all_max_n = mmax;
    x.t_min_n = geometry_.t_min();
    x.t_max_n = geometry_.t_max();
    last_commanded_ = commanded_;
    extremes_started_ = true;
  }
  x.motor_min_n = std::min(x.motor_min_n, mmin);
  x.motor_max_n = std::max(x.motor_max_n, mmax);
  if (distributed) {
    x.all_min_n = std::min(x.all_min_n, tensions_.t.minCoeff());
    x.all_max_n = std::max(x.all_max_n, tensions_.t.maxCoeff());
    ++x.distributed_cycles;
  }
  if (supervisor_.state() == Kind::kEnabled) ++x.enabled_cycles;
  if (distributed && supervisor_.renders_force()) {
    const double moment = nmm_to_nm(commanded_.segment<3>(3).norm());
    const double grasp = nmm_to_nm(commanded_[6]);
    const auto add = [first = x.rendered_cycles == 0](Range& r, double v) {
      r.min = first ? v : std::min(r.min, v);
      r.max = first ? v : std::max(r.max, v);
      r.sum += v;
    };
    add(x.force_n, force);
    add(x.moment_nm, moment);
    add(x.grasp_nm, grasp);
    ++x.rendered_cycles;
  }
  x.max_force_n = std::max(x.max_force_n, force);
  x.max_force_step_n =
      std::max(x.max_force_step_n, (commanded_.head<3>() - last_commanded_.head<3>()).norm());
  last_commanded_ = commanded_;
}

void HapticLoop::send(std::int64_t now_ns) noexcept {
  command_.stamp_ns = now_ns;
  if (supervisor_.drives_off()) return;
  supervisor_.on_write(device_.write(command_), now_ns);
}

void HapticLoop::publish_status(std::int64_t now_ns) noexcept {
  msg::DeviceStatus& st = status_;
  (void)now_ns;
  st.header.stamp_ns = 0;
  st.state = supervisor_.state();
  st.reason = supervisor_.reason();
  st.device_faults = device_.faults();
  for (int j = 0; j < 8; ++j) st.cable_lengths[j] = mm_to_m(encoders_.q[j]);
  for (int j = 0; j < 18; ++j) st.tensions[j] = tensions_.t[j];
  st.force_scale = tensions_.scale;
  st.wrench = to_si(commanded_);
  st.requested = to_si(requested_);
  st.dpk_iterations = static_cast<std::uint32_t>(std::max(0, estimator_.dpk().iterations));
  st.dpk_residual = mm_to_m(estimator_.dpk().residual);
  st.source_count = static_cast<std::uint32_t>(arbiter_.count());
  for (int i = 0; i < arbiter_.count(); ++i) st.sources[i] = arbiter_.state(i);
  st.timing = timing_;
  counters_.rejected_samples = arbiter_.rejected_total();
  counters_.deadline_misses = arbiter_.deadline_misses_total();
  counters_.events_dropped = events_.dropped();
  st.counters = counters_;
  io_.post_status(st);
}

void HapticLoop::cycle(std::int64_t now_ns, const msg::LoopTiming& timing) noexcept {
  timing_ = timing;
  (void)step(now_ns);
}

msg::OperatingStateKind HapticLoop::step(std::int64_t now_ns) noexcept {
  if (stepped_ && now_ns - last_step_ns_ > stall_ns_) {
    // The process was frozen or starved: no resumption at full force.
    ++counters_.stalls;
    fade_in_again();
    LoopEvent e;
    e.stamp_ns = now_ns;
    e.kind = LoopEventKind::kLoopStalled;
    e.state = supervisor_.state();
    events_.emit(e);
  }
  const double dt = stepped_ ? std::clamp(1e-9 * static_cast<double>(now_ns - last_step_ns_), 0.0,
                                          4.0 * period_s_)
                             : period_s_;
  stepped_ = true;
  last_step_ns_ = now_ns;

  if (measure(now_ns)) publish_pose();
  if (supervisor_.poll_device(now_ns)) arbiter_.restart();  // an enable completed: soft start
  handle_commands(now_ns);  // after the measurement: an enable needs a valid pose
  supervisor_.check_foreign_master(now_ns);
  supervisor_.check_presence(encoders_.buttons, now_ns);
  arbiter_.update(io_, now_ns, common::wire_clock_ns(), dt);
  requested_ = arbiter_.blended();
  bool distributed = false;
  if (!supervisor_.in_fault() && estimator_.valid()) {
    distributed = compute_tensions(now_ns);
  } else {
    hold_pretension();
  }
  send(now_ns);
  track_extremes(distributed);
  supervisor_.tick(now_ns);

  ++counters_.cycles;
  if (static_cast<std::int64_t>(counters_.cycles % static_cast<std::uint64_t>(status_every_)) ==
      0) {
    publish_status(now_ns);
  }
  return supervisor_.state();
}

}  // namespace cdhd::master
