// Master -> slave-robot mapping (pure mathematics; mapper.hpp).
#include "cdhd/remote/mapper.hpp"

#include <algorithm>
#include <cdhd/common/config_error.hpp>
#include <cdhd/common/yaml_binding.hpp>
#include <cmath>
#include <numbers>
#include <span>

namespace cdhd::remote {

namespace msg = common::msg;
using common::ConfigError;

namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;
constexpr std::string_view kReasonFollowing = "following";
constexpr std::string_view kReasonNotPresent = "operator not present";
constexpr std::string_view kReasonClutched = "clutched: robot held, master free to reposition";
constexpr std::string_view kReasonAligning =
    "aligning: master and tool orientations differ by more than the tolerance";

bool finite3(const msg::Vec3& v) noexcept {
  return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
}

// A quaternion usable as an orientation: finite and not far from unit norm.
bool usable_quat(const msg::Quat& q) noexcept {
  const double n2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
  return std::isfinite(n2) && n2 > 0.81 && n2 < 1.21;
}

Eigen::Vector3d vec(const msg::Vec3& v) noexcept {
  return {v[0], v[1], v[2]};
}
msg::Vec3 arr(const Eigen::Vector3d& v) noexcept {
  return {v.x(), v.y(), v.z()};
}

// Limits the norm of v to max; true when it did.
bool limit_norm(Eigen::Vector3d& v, double max) noexcept {
  const double n = v.norm();
  if (n > max && n > 0.0) {
    v *= max / n;
    return true;
  }
  return false;
}

double approach(double value, double target, double max_step) noexcept {
  return value + std::clamp(target - value, -max_step, max_step);
}

// "mapping.<field>" or "mapping.<field>[i]", built by appending (GCC 12 warns, -Wrestrict,
// on literal + std::string here).
std::string field_name(const char* field, int index = -1) {
  std::string name = "mapping.";
  name += field;
  if (index >= 0) {
    name += '[';
    name += std::to_string(index);
    name += ']';
  }
  return name;
}

common::YamlNumber num(double lo, double hi, std::string unit, std::string doc) {
  return {.min = lo, .max = hi, .unit = std::move(unit), .optional = true, .doc = std::move(doc)};
}

}  // namespace

// ---------------------------------------------------------------------------------------
// Rotations

Eigen::Matrix3d rotation_from_rpy_deg(const std::array<double, 3>& rpy) noexcept {
  return (Eigen::AngleAxisd(rpy[2] * kDegToRad, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(rpy[1] * kDegToRad, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rpy[0] * kDegToRad, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Eigen::Vector3d rotation_log(const Eigen::Matrix3d& r) noexcept {
  const Eigen::AngleAxisd aa(r);
  return aa.axis() * aa.angle();
}

Eigen::Matrix3d rotation_exp(const Eigen::Vector3d& w) noexcept {
  const double angle = w.norm();
  if (angle < 1e-12) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
}

Eigen::Matrix3d to_matrix(const msg::Quat& q) noexcept {
  return Eigen::Quaterniond(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix();
}

msg::Quat to_quat(const Eigen::Matrix3d& r) noexcept {
  Eigen::Quaterniond q(r);
  q.normalize();
  if (q.w() < 0.0) q.coeffs() *= -1.0;  // one of the two signs, for readable logs
  return {q.w(), q.x(), q.y(), q.z()};
}

// ---------------------------------------------------------------------------------------
// Config

void MapperConfig::validate() const {
  common::require_range(field_name("translation_scale"), translation_scale, 1e-3, 10.0);
  common::require_range(field_name("rotation_scale"), rotation_scale, 0.0, 2.0);
  for (int i = 0; i < 3; ++i) {
    common::require_range(field_name("registration.rotation_rpy_deg", i), registration_rpy_deg[i],
                          -360.0, 360.0);
    common::require_range(field_name("registration.translation_m", i),
                          registration_translation_m[i], -10.0, 10.0);
    common::require_range(field_name("registration.tool_rpy_deg", i), tool_rpy_deg[i], -360.0,
                          360.0);
    common::require_range(field_name("workspace.min_m", i), workspace_min_m[i], -5.0, 5.0);
    common::require_range(field_name("workspace.max_m", i), workspace_max_m[i], -5.0, 5.0);
    if (!(workspace_min_m[i] < workspace_max_m[i])) {
      throw ConfigError(field_name("workspace.max_m", i), "must be greater than workspace.min_m");
    }
  }
  common::require_range(field_name("alignment.tolerance_deg"), align_tolerance_deg, 0.1, 180.0);
  common::require_range(field_name("alignment.guide_stiffness_nm_per_rad"),
                        guide_stiffness_nm_per_rad, 0.0, 5.0);
  common::require_range(field_name("alignment.guide_max_torque_nm"), guide_max_torque_nm, 0.0, 1.0);
  common::require_range(field_name("jaw.gain"), jaw_gain, -10.0, 10.0);
  common::require_range(field_name("jaw.offset_rad"), jaw_offset, -3.2, 3.2);
  common::require_range(field_name("jaw.min_rad"), jaw_min, -3.2, 3.2);
  common::require_range(field_name("jaw.max_rad"), jaw_max, -3.2, 3.2);
  if (!(jaw_min < jaw_max))
    throw ConfigError("mapping.jaw.max_rad", "must be greater than min_rad");
  common::require_range(field_name("jaw.rate_rad_s"), jaw_rate, 0.01, 100.0);
  common::require_range(field_name("jaw.catchup_rate_rad_s"), jaw_catchup_rate, 0.01, 100.0);
  common::require_range(field_name("force.force_scale"), force_scale, 0.0, 10.0);
  common::require_range(field_name("force.torque_scale"), torque_scale, 0.0, 10.0);
  common::require_range(field_name("force.grasp_scale"), grasp_scale, 0.0, 10.0);
  common::require_range(field_name("force.cutoff_hz"), force_cutoff_hz, 0.1, 500.0);
  common::require_range(field_name("force.max_force_n"), max_force_n, 0.0, 50.0);
  common::require_range(field_name("force.max_torque_nm"), max_torque_nm, 0.0, 5.0);
  common::require_range(field_name("force.max_grasp_nm"), max_grasp_nm, 0.0, 1.0);
  common::require_range(field_name("force.fade_s"), fade_s, 0.001, 10.0);
  common::require_range(field_name("master_hold_s"), master_hold_s, 0.002, 1.0);
  common::require_range(field_name("robot_hold_s"), robot_hold_s, 0.002, 1.0);
}

void MapperConfig::bind(common::YamlSchema& s, MapperConfig& c) {
  s.number("translation_scale", &c.translation_scale,
           num(1e-3, 10.0, "", "robot metres per master metre"));
  s.number("rotation_scale", &c.rotation_scale,
           num(0.0, 2.0, "", "fraction of the master's rotation applied to the tool (0: none)"));
  s.section("registration",
            [&](common::YamlSchema& r) {
              r.numbers("rotation_rpy_deg", std::span<double>(c.registration_rpy_deg),
                        num(-360, 360, "deg", "R_BD, device base -> robot base: roll, pitch, yaw"));
              r.numbers(
                  "translation_m", std::span<double>(c.registration_translation_m),
                  num(-10, 10, "m", "t_BD (cancels in the clutch-indexed mapping; frame record)"));
              r.numbers("tool_rpy_deg", std::span<double>(c.tool_rpy_deg),
                        num(-360, 360, "deg", "R_HT, handle axes -> tool axes: roll, pitch, yaw"));
            },
            {.optional = true, .doc = "fixed registration"});
  s.section("alignment",
            [&](common::YamlSchema& a) {
              a.boolean("required", &c.align,
                        {.optional = true, .doc = "follow only once the orientations agree"});
              a.number("tolerance_deg", &c.align_tolerance_deg,
                       num(0.1, 180, "deg", "orientation error below which following starts"));
              a.number(
                  "guide_stiffness_nm_per_rad", &c.guide_stiffness_nm_per_rad,
                  num(0, 5, "N·m/rad", "guiding torque on the handle while aligning (0: off)"));
              a.number("guide_max_torque_nm", &c.guide_max_torque_nm,
                       num(0, 1, "N·m", "limit of the guiding torque"));
            },
            {.optional = true, .doc = "orientation alignment before following"});
  s.section("jaw",
            [&](common::YamlSchema& j) {
              j.number("gain", &c.jaw_gain, num(-10, 10, "rad/rad", "jaw angle per grasp angle"));
              j.number("offset_rad", &c.jaw_offset, num(-3.2, 3.2, "rad", "jaw angle at grasp 0"));
              j.number("min_rad", &c.jaw_min, num(-3.2, 3.2, "rad", "jaw command lower limit"));
              j.number("max_rad", &c.jaw_max, num(-3.2, 3.2, "rad", "jaw command upper limit"));
              j.number("rate_rad_s", &c.jaw_rate,
                       num(0.01, 100, "rad/s", "jaw rate limit when following"));
              j.number("catchup_rate_rad_s", &c.jaw_catchup_rate,
                       num(0.01, 100, "rad/s", "jaw rate until it meets the grasp after engaging"));
            },
            {.optional = true, .doc = "grasp -> jaw map"});
  s.section("workspace",
            [&](common::YamlSchema& w) {
              w.numbers("min_m", std::span<double>(c.workspace_min_m),
                        num(-5, 5, "m", "robot goal box, lower corner in the robot base frame"));
              w.numbers("max_m", std::span<double>(c.workspace_max_m),
                        num(-5, 5, "m", "robot goal box, upper corner"));
              w.boolean("lock_translation", &c.lock_translation,
                        {.optional = true, .doc = "the tool keeps its position"});
              w.boolean("lock_rotation", &c.lock_rotation,
                        {.optional = true, .doc = "the tool keeps its orientation"});
            },
            {.optional = true, .doc = "robot workspace limits and locks"});
  s.boolean("require_presence", &c.require_presence,
            {.optional = true, .doc = "follow only with the presence button set"});
  s.section("force",
            [&](common::YamlSchema& f) {
              f.number("force_scale", &c.force_scale, num(0, 10, "", "master N per robot N"));
              f.number("torque_scale", &c.torque_scale, num(0, 10, "", "master N·m per robot N·m"));
              f.number("grasp_scale", &c.grasp_scale,
                       num(0, 10, "", "master grasp N·m per robot jaw N·m"));
              f.number("cutoff_hz", &c.force_cutoff_hz,
                       num(0.1, 500, "Hz", "first-order low-pass"));
              f.number("max_force_n", &c.max_force_n, num(0, 50, "N", "|F| limit"));
              f.number("max_torque_nm", &c.max_torque_nm, num(0, 5, "N·m", "|M| limit"));
              f.number("max_grasp_nm", &c.max_grasp_nm, num(0, 1, "N·m", "|τρ| limit"));
              f.number("fade_s", &c.fade_s, num(0.001, 10, "s", "force fade in / out time"));
            },
            {.optional = true, .doc = "force path back to the master"});
  s.number("master_hold_s", &c.master_hold_s,
           num(0.002, 1, "s", "master pose silent longer: master lost, robot held"));
  s.number("robot_hold_s", &c.robot_hold_s,
           num(0.002, 1, "s", "robot stream silent longer: robot held, force faded out"));
}

// ---------------------------------------------------------------------------------------
// Mapper

Mapper::Mapper(MapperConfig config, std::string device_name, std::string robot_name)
    : config_(config) {
  config_.validate();
  r_bd_ = rotation_from_rpy_deg(config_.registration_rpy_deg);
  r_ht_ = rotation_from_rpy_deg(config_.tool_rpy_deg);
  t_bd_ = Eigen::Vector3d(config_.registration_translation_m.data());
  ws_min_ = Eigen::Vector3d(config_.workspace_min_m.data());
  ws_max_ = Eigen::Vector3d(config_.workspace_max_m.data());
  align_tol_rad_ = config_.align_tolerance_deg * kDegToRad;
  master_hold_ns_ = static_cast<std::int64_t>(config_.master_hold_s * 1e9);
  robot_hold_ns_ = static_cast<std::int64_t>(config_.robot_hold_s * 1e9);
  reason_no_robot_ = "waiting for ";
  reason_no_robot_ += robot_name + "/measured_cp and measured_cf";
  reason_no_master_ = "waiting for ";
  reason_no_master_ += device_name + "/measured_cp";
  reason_robot_lost_ = robot_name + " stream missed its deadline (silent > " +
                       std::to_string(static_cast<int>(config_.robot_hold_s * 1000.0)) +
                       " ms): robot held, force faded out";
  reason_master_lost_ = device_name + "/measured_cp lost (silent > " +
                        std::to_string(static_cast<int>(config_.master_hold_s * 1000.0)) +
                        " ms): robot held, no force";
}

bool Mapper::set_master(const msg::PoseGrasp& pose, std::int64_t rx_ns) noexcept {
  if (!finite3(pose.position) || !usable_quat(pose.orientation) || !std::isfinite(pose.grasp)) {
    ++counters_.rejected;
    return false;
  }
  master_ = pose;
  master_rx_ns_ = rx_ns;
  return true;
}

bool Mapper::set_robot_pose(const msg::RobotPose& pose, std::int64_t rx_ns) noexcept {
  if (!finite3(pose.position) || !usable_quat(pose.orientation) || !std::isfinite(pose.jaw)) {
    ++counters_.rejected;
    return false;
  }
  robot_ = pose;
  robot_rx_ns_ = rx_ns;
  return true;
}

bool Mapper::set_robot_wrench(const msg::RobotWrench& wrench, std::int64_t rx_ns) noexcept {
  if (!finite3(wrench.force) || !finite3(wrench.torque) || !std::isfinite(wrench.jaw_effort)) {
    ++counters_.rejected;
    return false;
  }
  wrench_ = wrench;
  wrench_rx_ns_ = rx_ns;
  return true;
}

void Mapper::engage(const Eigen::Vector3d& pm, const Eigen::Matrix3d& rm) noexcept {
  pm0_ = pm;
  rm0_ = rm;
  pr0_ = hold_p_;  // the pose being commanded: the first goal equals it (no jump)
  rr0_ = hold_r_;
  jaw_catching_up_ = true;  // from the jaw being commanded, at the catch-up rate
  following_ = true;
  aligning_ = false;
  ++counters_.engagements;
}

Mapper::Links Mapper::track_links(std::int64_t now_ns) noexcept {
  Links l;
  l.have_robot = robot_rx_ns_ != 0 && wrench_rx_ns_ != 0;
  l.robot_fresh = l.have_robot && now_ns - robot_rx_ns_ <= robot_hold_ns_ &&
                  now_ns - wrench_rx_ns_ <= robot_hold_ns_;
  l.have_master = master_rx_ns_ != 0;
  l.master_fresh = l.have_master && now_ns - master_rx_ns_ <= master_hold_ns_;

  if (!have_hold_ && robot_rx_ns_ != 0) {  // first robot pose: hold it until told otherwise
    hold_at_robot();
    have_hold_ = true;
  }
  if (l.have_robot) {
    if (!l.robot_fresh && !robot_lost_) ++counters_.robot_losses;
    // Back after a loss (a cut stream, or a restarted robot that may be elsewhere): hold
    // where the robot is, not where it was last told to be.
    if (l.robot_fresh && robot_lost_) hold_at_robot();
    robot_lost_ = !l.robot_fresh;
  }
  if (l.have_master) {
    if (!l.master_fresh && !master_lost_) ++counters_.master_losses;
    master_lost_ = !l.master_fresh;
  }
  return l;
}

void Mapper::hold_at_robot() noexcept {
  hold_p_ = vec(robot_.position);
  hold_r_ = to_matrix(robot_.orientation);
  hold_jaw_ = robot_.jaw;
}

void Mapper::step(std::int64_t now_ns, MapperOutput& out) noexcept {
  ++counters_.steps;
  double dt = last_step_ns_ == 0 ? 1e-3 : 1e-9 * static_cast<double>(now_ns - last_step_ns_);
  dt = std::clamp(dt, 0.0, 0.05);
  last_step_ns_ = now_ns;
  const Links l = track_links(now_ns);

  const Eigen::Vector3d pm = vec(master_.position);
  const Eigen::Matrix3d r_dh = to_matrix(master_.orientation);
  const Eigen::Matrix3d rm = registered(r_dh);
  const Eigen::Matrix3d rt = to_matrix(robot_.orientation);
  // Tool orientation relative to the registered master orientation, in B.
  const Eigen::Vector3d err_b = rotation_log(rt * rm.transpose());
  out.alignment_error_rad = (l.have_master && l.have_robot) ? err_b.norm() : 0.0;

  Cycle c;
  out.clamped = false;
  if (!l.have_robot) {
    following_ = aligning_ = false;
    out.state = msg::NodeState::kWaiting;
    out.reason = reason_no_robot_;
  } else if (!l.robot_fresh) {
    following_ = aligning_ = false;
    c.flags |= msg::kNodePeerLost;
    out.state = msg::NodeState::kHolding;
    out.reason = reason_robot_lost_;
  } else if (!l.have_master) {
    out.state = msg::NodeState::kWaiting;
    out.reason = reason_no_master_;
  } else if (!l.master_fresh) {
    following_ = aligning_ = false;
    c.flags |= msg::kNodeMasterLost;
    out.state = msg::NodeState::kHolding;
    out.reason = reason_master_lost_;
  } else {
    operate(pm, rm, err_b, dt, c, out);
  }

  out.command_robot = have_hold_;
  out.position = arr(hold_p_);
  out.orientation = to_quat(hold_r_);
  out.jaw = hold_jaw_;
  out.flags = c.flags;
  compute_force(dt, c.deliver, c.guide, c.guide_torque, out);
}

void Mapper::operate(const Eigen::Vector3d& pm, const Eigen::Matrix3d& rm,
                     const Eigen::Vector3d& err_b, double dt, Cycle& c,
                     MapperOutput& out) noexcept {
  const bool present = !config_.require_presence || (master_.buttons & msg::kButtonPresence) != 0;
  const bool clutch = (master_.buttons & msg::kButtonClutch) != 0;
  if (!present) {
    if (following_) ++counters_.presence_losses;
    following_ = aligning_ = false;
    out.state = msg::NodeState::kWaiting;
    out.reason = kReasonNotPresent;
    return;
  }
  if (clutch) {
    if (following_) ++counters_.clutches;
    following_ = aligning_ = false;
    c.flags |= msg::kNodeClutched;
    out.state = msg::NodeState::kWaiting;
    out.reason = kReasonClutched;
    return;
  }
  if (!following_) {
    if (config_.align && out.alignment_error_rad > align_tol_rad_) {
      if (!aligning_) ++counters_.alignments;
      aligning_ = true;
      c.flags |= msg::kNodeAligning;
      out.state = msg::NodeState::kWaiting;
      out.reason = kReasonAligning;
      if (config_.guide_stiffness_nm_per_rad > 0.0) {
        // Turning the handle by w_D = R_BD^T err_B brings the registered master
        // orientation onto the tool's: the torque pushes along it.
        c.guide = true;
        c.guide_torque = config_.guide_stiffness_nm_per_rad * (r_bd_.transpose() * err_b);
        limit_norm(c.guide_torque, config_.guide_max_torque_nm);
      }
    } else {
      engage(pm, rm);
    }
  }
  if (following_) follow(pm, rm, dt, c, out);
}

void Mapper::follow(const Eigen::Vector3d& pm, const Eigen::Matrix3d& rm, double dt, Cycle& c,
                    MapperOutput& out) noexcept {
  Eigen::Vector3d p = pr0_;
  if (!config_.lock_translation) {
    p += config_.translation_scale * (r_bd_ * (pm - pm0_));
  }
  const Eigen::Vector3d clamped = p.cwiseMax(ws_min_).cwiseMin(ws_max_);
  if (clamped != p) {
    out.clamped = true;
    ++counters_.clamped_cycles;
  }
  hold_p_ = clamped;
  if (!config_.lock_rotation) {
    hold_r_ = rotation_exp(config_.rotation_scale * rotation_log(rm * rm0_.transpose())) * rr0_;
  } else {
    hold_r_ = rr0_;
  }
  const double jaw_target = std::clamp(config_.jaw_offset + config_.jaw_gain * master_.grasp,
                                       config_.jaw_min, config_.jaw_max);
  const double rate = jaw_catching_up_ ? config_.jaw_catchup_rate : config_.jaw_rate;
  hold_jaw_ = approach(hold_jaw_, jaw_target, rate * dt);
  if (std::abs(jaw_target - hold_jaw_) <= 1e-9) jaw_catching_up_ = false;  // met
  c.flags |= msg::kNodeFollowing;
  out.state = msg::NodeState::kActive;
  out.reason = kReasonFollowing;
  c.deliver = true;
}

void Mapper::compute_force(double dt, bool deliver, bool guide, const Eigen::Vector3d& guide_torque,
                           MapperOutput& out) noexcept {
  const Eigen::Vector3d f_in = config_.force_scale * (r_bd_.transpose() * vec(wrench_.force));
  const Eigen::Vector3d m_in = config_.torque_scale * (r_bd_.transpose() * vec(wrench_.torque));
  const double g_in = config_.grasp_scale * wrench_.jaw_effort;
  if (deliver) {
    if (force_weight_ <= 0.0) {  // fading in from nothing: start the filter at the input
      f_filt_ = f_in;
      m_filt_ = m_in;
      g_filt_ = g_in;
    } else {
      const double alpha = 1.0 - std::exp(-2.0 * std::numbers::pi * config_.force_cutoff_hz * dt);
      f_filt_ += alpha * (f_in - f_filt_);
      m_filt_ += alpha * (m_in - m_filt_);
      g_filt_ += alpha * (g_in - g_filt_);
    }
  }  // else: the last filtered value is what fades out
  const double ramp = dt / config_.fade_s;
  force_weight_ = approach(force_weight_, deliver ? 1.0 : 0.0, ramp);
  if (guide) guide_torque_ = guide_torque;  // else: the last one fades out
  guide_weight_ = approach(guide_weight_, guide ? 1.0 : 0.0, ramp);

  Eigen::Vector3d f = f_filt_;
  Eigen::Vector3d m = m_filt_;
  bool limited = limit_norm(f, config_.max_force_n);
  limited = limit_norm(m, config_.max_torque_nm) || limited;
  const double g = std::clamp(g_filt_, -config_.max_grasp_nm, config_.max_grasp_nm);
  if ((limited || g != g_filt_) && force_weight_ > 0.0) ++counters_.limited_force_cycles;
  out.force = arr(force_weight_ * f);
  out.torque = arr(force_weight_ * m + guide_weight_ * guide_torque_);
  out.grasp_moment = force_weight_ * g;
  out.force_weight = force_weight_;
}

}  // namespace cdhd::remote
