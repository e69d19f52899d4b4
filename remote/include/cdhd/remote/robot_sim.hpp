#pragma once
// The robot side of teleoperation: the RobotBackend interface (where a real robot's driver
// plugs in) and SimRobot, the simulated surgical tool backend (`cdhd-robot-sim`).
//
// SimRobot: a tool tip with a jaw, position-servoed to servo_cp with a finite bandwidth
// (first- or second-order, per axis of translation and of the rotation vector) under norm
// limits of velocity and acceleration; a tissue made of compliant primitives (planes and
// spheres: spring-damper normal force, tangential stick/slip friction with a static and a
// kinetic coefficient); and a deformable object that the jaws can squeeze (jaw effort from
// the squeeze). The tool is stiff (a position-controlled robot): contacts do not move it,
// they load it; the measured wrench is the force the tissue exerts on the tool tip, in the
// robot base frame (torque about the tip: 0 for point contacts).
//
// Pure computation: no DDS, no threads; `update` is real-time safe (no heap, no lock).

#include <Eigen/Geometry>
#include <array>
#include <cdhd/common/messages.hpp>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace cdhd::common {
class YamlSchema;
}

namespace cdhd::remote {

/// A commanded tool pose (servo_cp), robot base frame.
struct RobotCommand {
  common::msg::Vec3 position{};
  common::msg::Quat orientation{1.0, 0.0, 0.0, 0.0};
  double jaw = 0.0;  // rad
};

/// What the robot measures (measured_cp, measured_cf).
struct RobotMeasurement {
  common::msg::Vec3 position{};
  common::msg::Quat orientation{1.0, 0.0, 0.0, 0.0};
  double jaw = 0.0;              // rad
  common::msg::Vec3 velocity{};  // m/s
  common::msg::Vec3 force{};     // N, on the tool, robot base frame
  common::msg::Vec3 torque{};    // N*m, about the tool tip
  double jaw_effort = 0.0;       // N*m, > 0: the jaws squeeze something
  bool in_contact = false;
  bool grasping = false;
  bool fault = false;  // the backend cannot follow (a real driver's fault)
};

/// Where a robot plugs in. The node (robot_sim_node.hpp) calls `update` once per loop cycle
/// on its loop thread; a real robot's driver implements it over its bus (send the command,
/// read the measurement) and must then be real-time safe like the simulator.
class RobotBackend {
 public:
  virtual ~RobotBackend() = default;
  /// "sim", or the driver's name.
  [[nodiscard]] virtual std::string_view name() const noexcept = 0;
  /// kRobotSim for a simulator, kRobot for hardware (NodeStatus::kind).
  [[nodiscard]] virtual common::msg::NodeKind kind() const noexcept = 0;
  /// Configure time: the measurement before the first cycle.
  virtual RobotMeasurement initial() const = 0;
  /// One period of `dt` s towards `command`; nullptr: no valid command, hold still.
  virtual void update(double dt, const RobotCommand* command, RobotMeasurement& out) noexcept = 0;
};

/// A compliant tissue primitive: a plane (point, outward normal) or a sphere (centre, radius).
struct TissueConfig {
  enum class Shape { kPlane, kSphere };
  Shape shape = Shape::kPlane;
  std::array<double, 3> point{0.0, 0.0, -0.1};  // plane point / sphere centre, m
  std::array<double, 3> normal{0.0, 0.0, 1.0};  // plane outward normal (normalised)
  double radius = 0.02;                         // sphere, m
  double stiffness = 300.0;                     // N/m normal
  double damping = 2.0;                         // N*s/m normal (only while pressing)
  double tangential_stiffness = 300.0;          // N/m of the stick spring
  double tangential_damping = 1.0;              // N*s/m while sticking
  double static_friction = 0.6;                 // mu_s
  double kinetic_friction = 0.4;                // mu_k <= mu_s
  double stick_velocity = 0.002;                // m/s: a slip below this sticks again
};

/// One tissue primitive's contact with the tool tip, with its friction state.
class TissueContact {
 public:
  explicit TissueContact(const TissueConfig& config);
  struct Result {
    bool in_contact = false;
    bool slipping = false;
    double depth = 0.0;         // m, > 0 inside
    double normal_force = 0.0;  // N
    Eigen::Vector3d normal = Eigen::Vector3d::Zero();
    Eigen::Vector3d force = Eigen::Vector3d::Zero();  // total, on the tip
    Eigen::Vector3d tangential = Eigen::Vector3d::Zero();
  };
  /// Tip at `p` with velocity `v`. Real-time safe.
  Result update(const Eigen::Vector3d& p, const Eigen::Vector3d& v) noexcept;
  void reset() noexcept {
    touching_ = false;
    slipping_ = false;
  }
  [[nodiscard]] const TissueConfig& config() const noexcept { return c_; }

 private:
  TissueConfig c_;
  Eigen::Vector3d p0_, n_;
  bool touching_ = false;
  bool slipping_ = false;
  Eigen::Vector3d anchor_ = Eigen::Vector3d::Zero();  // stick point on the surface
};

/// A deformable object the jaws can squeeze (a ball of `width_m` held at `position`).
struct GraspObjectConfig {
  bool enabled = true;
  std::array<double, 3> position{0.0, -0.006, -0.05};  // m, robot base frame
  double reach_m = 0.003;      // the tip within this distance: the object is between the jaws
  double width_m = 0.006;      // object width between the jaws at first touch
  double jaw_length_m = 0.01;  // jaw length: jaws touch it at 2 asin(width / 2 length)
  double stiffness_nm_per_rad = 0.2;  // object stiffness against the jaw angle
  double damping_nms_per_rad = 0.002;
};

struct SimRobotConfig {
  enum class Dynamics { kFirstOrder, kSecondOrder };
  Dynamics dynamics = Dynamics::kSecondOrder;
  double bandwidth_hz = 8.0;                // first order: corner; second order: natural frequency
  double damping_ratio = 1.0;               // second order
  double max_velocity = 0.5;                // m/s
  double max_acceleration = 10.0;           // m/s^2
  double max_angular_velocity = 6.0;        // rad/s
  double max_angular_acceleration = 100.0;  // rad/s^2
  double jaw_bandwidth_hz = 10.0;           // first order
  double max_jaw_rate = 6.0;                // rad/s
  double jaw_servo_stiffness = 1.0;         // N*m/rad: the jaw servo against an object
  double jaw_min = 0.0, jaw_max = 1.5;      // rad
  std::array<double, 3> initial_position{0.0, 0.0, -0.05};
  std::array<double, 3> initial_rpy_deg{0.0, 0.0, 0.0};
  double initial_jaw = 0.5;
  std::vector<TissueConfig> tissues;  // at most kMaxTissues
  GraspObjectConfig grasp_object;

  static constexpr std::size_t kMaxTissues = 8;
  /// The shipped scene, within reach of a small master at the default scale 0.5 (a 43 mm
  /// master workspace is about +-10 mm of tool motion): a plane 5 mm below the tool's start,
  /// a sphere whose surface is 6 mm beside it, the grasp object 6 mm to its side.
  static SimRobotConfig with_default_scene();
  /// Throws common::ConfigError naming the field ("sim.tissues[1].stiffness").
  void validate() const;
  static void bind(common::YamlSchema& s, SimRobotConfig& c);
};

/// The simulated surgical tool backend.
class SimRobot final : public RobotBackend {
 public:
  explicit SimRobot(SimRobotConfig config);
  [[nodiscard]] std::string_view name() const noexcept override { return "sim"; }
  [[nodiscard]] common::msg::NodeKind kind() const noexcept override {
    return common::msg::NodeKind::kRobotSim;
  }
  RobotMeasurement initial() const override;
  void update(double dt, const RobotCommand* command, RobotMeasurement& out) noexcept override;

  [[nodiscard]] const SimRobotConfig& config() const noexcept { return config_; }
  [[nodiscard]] const Eigen::Vector3d& position() const noexcept { return p_; }
  [[nodiscard]] const Eigen::Vector3d& velocity() const noexcept { return v_; }
  [[nodiscard]] const Eigen::Matrix3d& rotation() const noexcept { return r_; }
  [[nodiscard]] const Eigen::Vector3d& angular_velocity() const noexcept { return w_; }
  [[nodiscard]] double jaw() const noexcept { return jaw_; }
  /// Jaw angle at which the jaws touch the grasp object.
  [[nodiscard]] double jaw_contact_angle() const noexcept { return jaw_contact_; }

 private:
  void fill(RobotMeasurement& out) const noexcept;

  SimRobotConfig config_;
  Eigen::Vector3d p_, v_, w_;
  Eigen::Matrix3d r_;
  double jaw_ = 0.0, jaw_rate_ = 0.0, jaw_contact_ = 0.0;
  bool holding_ = false;  // no command: hold where the tool was when it stopped
  Eigen::Vector3d hold_p_;
  Eigen::Matrix3d hold_r_;
  double hold_jaw_ = 0.0;
  std::vector<TissueContact> contacts_;  // sized at construction
  Eigen::Vector3d force_ = Eigen::Vector3d::Zero();
  double jaw_effort_ = 0.0;
  bool in_contact_ = false, grasping_ = false;
};

}  // namespace cdhd::remote
