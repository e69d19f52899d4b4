// Simulated surgical tool backend (robot_sim.hpp).
#include "cdhd/remote/robot_sim.hpp"

#include <algorithm>
#include <cdhd/common/config_error.hpp>
#include <cdhd/common/yaml_binding.hpp>
#include <cmath>
#include <numbers>
#include <span>

#include "cdhd/remote/mapper.hpp"  // rotation helpers

namespace cdhd::remote {

namespace msg = common::msg;
using common::ConfigError;

namespace {

Eigen::Vector3d vec(const std::array<double, 3>& v) noexcept {
  return {v[0], v[1], v[2]};
}

void limit_norm(Eigen::Vector3d& v, double max) noexcept {
  const double n = v.norm();
  if (n > max && n > 0.0) v *= max / n;
}

common::YamlNumber num(double lo, double hi, std::string unit, std::string doc) {
  return {.min = lo, .max = hi, .unit = std::move(unit), .optional = true, .doc = std::move(doc)};
}

// One servo axis group (translation, or the rotation vector): the acceleration towards the
// error `e` for the configured dynamics, limited in norm; then the velocity limited in norm.
void servo(const SimRobotConfig& c, const Eigen::Vector3d& e, double h, double max_v, double max_a,
           Eigen::Vector3d& v) noexcept {
  const double wn = 2.0 * std::numbers::pi * c.bandwidth_hz;
  Eigen::Vector3d a;
  if (c.dynamics == SimRobotConfig::Dynamics::kSecondOrder) {
    a = wn * wn * e - 2.0 * c.damping_ratio * wn * v;
  } else {
    a = (wn * e - v) / h;  // velocity wn * e, reached within a substep unless limited
  }
  limit_norm(a, max_a);
  v += a * h;
  limit_norm(v, max_v);
}

}  // namespace

// ---------------------------------------------------------------------------------------
// Tissue contact

TissueContact::TissueContact(const TissueConfig& config)
    : c_(config), p0_(vec(config.point)), n_(vec(config.normal).normalized()) {}

TissueContact::Result TissueContact::update(const Eigen::Vector3d& p,
                                            const Eigen::Vector3d& v) noexcept {
  Result r;
  Eigen::Vector3d n;
  double d = 0.0;
  if (c_.shape == TissueConfig::Shape::kPlane) {
    n = n_;
    d = n.dot(p - p0_);
  } else {
    const Eigen::Vector3d q = p - p0_;
    const double dist = q.norm();
    n = dist > 1e-12 ? Eigen::Vector3d(q / dist) : Eigen::Vector3d::UnitZ();
    d = dist - c_.radius;
  }
  if (d >= 0.0) {
    touching_ = slipping_ = false;
    return r;
  }
  r.in_contact = true;
  r.depth = -d;
  r.normal = n;
  const Eigen::Vector3d s = p + r.depth * n;  // the tip's projection on the surface
  const double vn = n.dot(v);
  const double fn = std::max(0.0, c_.stiffness * r.depth - c_.damping * vn);
  r.normal_force = fn;
  if (!touching_) {
    anchor_ = s;
    touching_ = true;
    slipping_ = false;
  }
  const Eigen::Vector3d vt = v - vn * n;
  auto tangential_offset = [&] {
    Eigen::Vector3d off = s - anchor_;
    return Eigen::Vector3d(off - n.dot(off) * n);
  };
  Eigen::Vector3d off = tangential_offset();
  const double spring = c_.tangential_stiffness * off.norm();
  const double kinetic = c_.kinetic_friction * fn;
  auto drag_anchor = [&] {  // the anchor follows at the kinetic friction distance
    const double reach = kinetic / c_.tangential_stiffness;
    const double len = off.norm();
    anchor_ = len > 1e-15 ? Eigen::Vector3d(s - off * (reach / len)) : s;
    off = tangential_offset();
  };
  // Slow enough and inside the static cone: sticks again (the anchor stays where it is).
  if (slipping_ && vt.norm() < c_.stick_velocity && spring <= c_.static_friction * fn) {
    slipping_ = false;
  }
  if (slipping_) {
    if (spring > kinetic) drag_anchor();
  } else if (spring > c_.static_friction * fn) {
    slipping_ = true;
    drag_anchor();
  }
  Eigen::Vector3d ft = -c_.tangential_stiffness * off;
  if (!slipping_) {
    ft -= c_.tangential_damping * vt;
    limit_norm(ft, c_.static_friction * fn);
  } else {
    limit_norm(ft, kinetic);
  }
  r.slipping = slipping_;
  r.tangential = ft;
  r.force = fn * n + ft;
  return r;
}

// ---------------------------------------------------------------------------------------
// Config

SimRobotConfig SimRobotConfig::with_default_scene() {
  SimRobotConfig c;
  TissueConfig plane;
  plane.shape = TissueConfig::Shape::kPlane;
  plane.point = {0.0, 0.0, -0.055};  // 5 mm below the tool's start
  plane.normal = {0.0, 0.0, 1.0};
  plane.stiffness = 500.0;
  plane.tangential_stiffness = 500.0;
  TissueConfig sphere;
  sphere.shape = TissueConfig::Shape::kSphere;
  sphere.point = {0.012, 0.0, -0.05};  // surface 6 mm beside the tool's start
  sphere.radius = 0.006;
  sphere.stiffness = 500.0;
  sphere.tangential_stiffness = 500.0;
  sphere.static_friction = 0.3;
  sphere.kinetic_friction = 0.2;
  c.tissues = {plane, sphere};
  return c;
}

void SimRobotConfig::validate() const {
  auto in = [](const std::string& field, double v, double lo, double hi) {
    common::require_range("sim." + field, v, lo, hi);
  };
  in("bandwidth_hz", bandwidth_hz, 0.1, 100.0);
  in("damping_ratio", damping_ratio, 0.05, 5.0);
  in("max_velocity", max_velocity, 1e-3, 10.0);
  in("max_acceleration", max_acceleration, 1e-2, 1000.0);
  in("max_angular_velocity", max_angular_velocity, 1e-2, 100.0);
  in("max_angular_acceleration", max_angular_acceleration, 1e-1, 10000.0);
  in("jaw_bandwidth_hz", jaw_bandwidth_hz, 0.1, 100.0);
  in("max_jaw_rate", max_jaw_rate, 1e-2, 100.0);
  in("jaw_servo_stiffness", jaw_servo_stiffness, 1e-3, 100.0);
  in("jaw_min", jaw_min, -3.2, 3.2);
  in("jaw_max", jaw_max, -3.2, 3.2);
  if (!(jaw_min < jaw_max)) throw ConfigError("sim.jaw_max", "must be greater than jaw_min");
  in("initial_jaw", initial_jaw, jaw_min, jaw_max);
  for (int i = 0; i < 3; ++i) {
    in("initial_position[" + std::to_string(i) + "]", initial_position[i], -5.0, 5.0);
    in("initial_rpy_deg[" + std::to_string(i) + "]", initial_rpy_deg[i], -360.0, 360.0);
  }
  if (tissues.size() > kMaxTissues) {
    throw ConfigError("sim.tissues", "at most " + std::to_string(kMaxTissues) + " entries");
  }
  for (std::size_t k = 0; k < tissues.size(); ++k) {
    const TissueConfig& t = tissues[k];
    const std::string f = "tissues[" + std::to_string(k) + "].";
    for (int i = 0; i < 3; ++i) {
      in(f + "point[" + std::to_string(i) + "]", t.point[i], -5.0, 5.0);
      in(f + "normal[" + std::to_string(i) + "]", t.normal[i], -1.0, 1.0);
    }
    if (t.shape == TissueConfig::Shape::kPlane && vec(t.normal).norm() < 0.5) {
      throw ConfigError("sim." + f + "normal", "must be a unit vector (norm >= 0.5, normalised)");
    }
    in(f + "radius", t.radius, 1e-4, 1.0);
    in(f + "stiffness", t.stiffness, 0.0, 1e5);
    in(f + "damping", t.damping, 0.0, 1e3);
    in(f + "tangential_stiffness", t.tangential_stiffness, 1.0, 1e5);
    in(f + "tangential_damping", t.tangential_damping, 0.0, 1e3);
    in(f + "static_friction", t.static_friction, 0.0, 5.0);
    in(f + "kinetic_friction", t.kinetic_friction, 0.0, 5.0);
    if (t.kinetic_friction > t.static_friction) {
      throw ConfigError("sim." + f + "kinetic_friction", "must not exceed static_friction");
    }
    in(f + "stick_velocity", t.stick_velocity, 0.0, 1.0);
  }
  const GraspObjectConfig& g = grasp_object;
  for (int i = 0; i < 3; ++i) {
    in("grasp_object.position[" + std::to_string(i) + "]", g.position[i], -5.0, 5.0);
  }
  in("grasp_object.reach_m", g.reach_m, 1e-4, 0.1);
  in("grasp_object.width_m", g.width_m, 1e-4, 0.1);
  in("grasp_object.jaw_length_m", g.jaw_length_m, 1e-3, 0.1);
  if (g.width_m >= 2.0 * g.jaw_length_m) {
    throw ConfigError("sim.grasp_object.width_m", "must be less than twice jaw_length_m");
  }
  in("grasp_object.stiffness_nm_per_rad", g.stiffness_nm_per_rad, 0.0, 100.0);
  in("grasp_object.damping_nms_per_rad", g.damping_nms_per_rad, 0.0, 10.0);
}

void SimRobotConfig::bind(common::YamlSchema& s, SimRobotConfig& c) {
  s.choice("dynamics", &c.dynamics,
           {{"second-order", Dynamics::kSecondOrder}, {"first-order", Dynamics::kFirstOrder}},
           {.optional = true, .doc = "servo dynamics of each axis"});
  s.number("bandwidth_hz", &c.bandwidth_hz,
           num(0.1, 100, "Hz", "first order: corner; second order: natural frequency"));
  s.number("damping_ratio", &c.damping_ratio, num(0.05, 5, "", "second order"));
  s.number("max_velocity", &c.max_velocity, num(1e-3, 10, "m/s", "|v| limit"));
  s.number("max_acceleration", &c.max_acceleration, num(1e-2, 1000, "m/s²", "|a| limit"));
  s.number("max_angular_velocity", &c.max_angular_velocity, num(1e-2, 100, "rad/s", "|ω| limit"));
  s.number("max_angular_acceleration", &c.max_angular_acceleration,
           num(0.1, 10000, "rad/s²", "|ω̇| limit"));
  s.number("jaw_bandwidth_hz", &c.jaw_bandwidth_hz, num(0.1, 100, "Hz", "jaw servo, first order"));
  s.number("max_jaw_rate", &c.max_jaw_rate, num(1e-2, 100, "rad/s", "jaw rate limit"));
  s.number("jaw_servo_stiffness", &c.jaw_servo_stiffness,
           num(1e-3, 100, "N·m/rad", "jaw servo stiffness against a grasped object"));
  s.number("jaw_min", &c.jaw_min, num(-3.2, 3.2, "rad", "jaw lower stop"));
  s.number("jaw_max", &c.jaw_max, num(-3.2, 3.2, "rad", "jaw upper stop"));
  s.numbers("initial_position", std::span<double>(c.initial_position),
            num(-5, 5, "m", "tool tip at start, robot base frame"));
  s.numbers("initial_rpy_deg", std::span<double>(c.initial_rpy_deg),
            num(-360, 360, "deg", "tool orientation at start: roll, pitch, yaw"));
  s.number("initial_jaw", &c.initial_jaw, num(-3.2, 3.2, "rad", "jaw at start"));
  s.list("tissues", &c.tissues,
         [](common::YamlSchema& t, TissueConfig& e) {
           t.choice(
               "shape", &e.shape,
               {{"plane", TissueConfig::Shape::kPlane}, {"sphere", TissueConfig::Shape::kSphere}},
               {.doc = "plane or sphere"});
           t.numbers("point", std::span<double>(e.point),
                     num(-5, 5, "m", "plane point / sphere centre"));
           t.numbers("normal", std::span<double>(e.normal),
                     num(-1, 1, "", "plane outward normal (normalised)"));
           t.number("radius", &e.radius, num(1e-4, 1, "m", "sphere radius"));
           t.number("stiffness", &e.stiffness, num(0, 1e5, "N/m", "normal stiffness"));
           t.number("damping", &e.damping, num(0, 1e3, "N·s/m", "normal damping"));
           t.number("tangential_stiffness", &e.tangential_stiffness,
                    num(1, 1e5, "N/m", "stick spring"));
           t.number("tangential_damping", &e.tangential_damping,
                    num(0, 1e3, "N·s/m", "damping while sticking"));
           t.number("static_friction", &e.static_friction, num(0, 5, "", "μs"));
           t.number("kinetic_friction", &e.kinetic_friction, num(0, 5, "", "μk (≤ μs)"));
           t.number("stick_velocity", &e.stick_velocity,
                    num(0, 1, "m/s", "a slip slower than this sticks again"));
         },
         {.min_size = 0, .max_size = kMaxTissues, .optional = true, .doc = "tissue primitives"});
  s.section(
      "grasp_object",
      [&](common::YamlSchema& g) {
        GraspObjectConfig& o = c.grasp_object;
        g.boolean("enabled", &o.enabled, {.optional = true, .doc = "a graspable object exists"});
        g.numbers("position", std::span<double>(o.position), num(-5, 5, "m", "object centre"));
        g.number("reach_m", &o.reach_m, num(1e-4, 0.1, "m", "tip this close: between the jaws"));
        g.number("width_m", &o.width_m, num(1e-4, 0.1, "m", "width between the jaws"));
        g.number("jaw_length_m", &o.jaw_length_m, num(1e-3, 0.1, "m", "jaw length"));
        g.number("stiffness_nm_per_rad", &o.stiffness_nm_per_rad,
                 num(0, 100, "N·m/rad", "squeeze stiffness"));
        g.number("damping_nms_per_rad", &o.damping_nms_per_rad,
                 num(0, 10, "N·m·s/rad", "squeeze damping"));
      },
      {.optional = true, .doc = "deformable object graspable between the jaws"});
}

// ---------------------------------------------------------------------------------------
// SimRobot

SimRobot::SimRobot(SimRobotConfig config) : config_(std::move(config)) {
  config_.validate();
  p_ = vec(config_.initial_position);
  v_ = w_ = Eigen::Vector3d::Zero();
  r_ = rotation_from_rpy_deg(config_.initial_rpy_deg);
  jaw_ = config_.initial_jaw;
  hold_p_ = p_;
  hold_r_ = r_;
  hold_jaw_ = jaw_;
  const GraspObjectConfig& g = config_.grasp_object;
  jaw_contact_ = 2.0 * std::asin(std::min(1.0, g.width_m / (2.0 * g.jaw_length_m)));
  contacts_.reserve(config_.tissues.size());
  for (const TissueConfig& t : config_.tissues) contacts_.emplace_back(t);
}

RobotMeasurement SimRobot::initial() const {
  RobotMeasurement m;
  fill(m);
  return m;
}

void SimRobot::fill(RobotMeasurement& out) const noexcept {
  out.position = {p_.x(), p_.y(), p_.z()};
  out.orientation = to_quat(r_);
  out.jaw = jaw_;
  out.velocity = {v_.x(), v_.y(), v_.z()};
  out.force = {force_.x(), force_.y(), force_.z()};
  out.torque = {0.0, 0.0, 0.0};
  out.jaw_effort = jaw_effort_;
  out.in_contact = in_contact_;
  out.grasping = grasping_;
  out.fault = false;
}

void SimRobot::update(double dt, const RobotCommand* command, RobotMeasurement& out) noexcept {
  dt = std::clamp(dt, 0.0, 0.05);
  Eigen::Vector3d tp = hold_p_;
  Eigen::Matrix3d tr = hold_r_;
  double tj = hold_jaw_;
  if (command != nullptr) {
    holding_ = false;
    tp = Eigen::Vector3d(command->position[0], command->position[1], command->position[2]);
    tr = to_matrix(command->orientation);
    tj = command->jaw;
  } else if (!holding_) {  // hold where the tool is now
    holding_ = true;
    hold_p_ = p_;
    hold_r_ = r_;
    hold_jaw_ = jaw_;
    tp = hold_p_;
    tr = hold_r_;
    tj = hold_jaw_;
  }
  tj = std::clamp(tj, config_.jaw_min, config_.jaw_max);

  const GraspObjectConfig& g = config_.grasp_object;
  const double wn =
      2.0 * std::numbers::pi * std::max(config_.bandwidth_hz, config_.jaw_bandwidth_hz);
  const int substeps =
      dt > 0.0 ? std::clamp(static_cast<int>(std::ceil(wn * dt / 0.05)), 1, 32) : 0;
  const double h = substeps > 0 ? dt / substeps : 0.0;
  const double wj = 2.0 * std::numbers::pi * config_.jaw_bandwidth_hz;
  const double ks = config_.jaw_servo_stiffness;
  const double ko = g.stiffness_nm_per_rad;
  for (int i = 0; i < substeps; ++i) {
    servo(config_, tp - p_, h, config_.max_velocity, config_.max_acceleration, v_);
    p_ += v_ * h;
    servo(config_, rotation_log(tr * r_.transpose()), h, config_.max_angular_velocity,
          config_.max_angular_acceleration, w_);
    r_ = rotation_exp(w_ * h) * r_;
    // Jaw: a first-order servo; an object between the jaws resists closing below the
    // contact angle, the jaw settling where the servo and the object balance.
    const bool between = g.enabled && (p_ - vec(g.position)).norm() <= g.reach_m;
    double jaw_eq = tj;
    if (between && tj < jaw_contact_) jaw_eq = (ks * tj + ko * jaw_contact_) / (ks + ko);
    jaw_rate_ = std::clamp(wj * (jaw_eq - jaw_), -config_.max_jaw_rate, config_.max_jaw_rate);
    jaw_ = std::clamp(jaw_ + jaw_rate_ * h, config_.jaw_min, config_.jaw_max);
  }
  r_ = to_matrix(to_quat(r_));  // keep it orthonormal

  const bool between = g.enabled && (p_ - vec(g.position)).norm() <= g.reach_m;
  grasping_ = between && jaw_ < jaw_contact_;
  jaw_effort_ = grasping_
                    ? std::max(0.0, ko * (jaw_contact_ - jaw_) - g.damping_nms_per_rad * jaw_rate_)
                    : 0.0;
  force_.setZero();
  in_contact_ = false;
  for (TissueContact& c : contacts_) {
    const TissueContact::Result r = c.update(p_, v_);
    if (r.in_contact) {
      in_contact_ = true;
      force_ += r.force;
    }
  }
  fill(out);
}

}  // namespace cdhd::remote
