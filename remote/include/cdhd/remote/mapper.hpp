#pragma once
// Master -> slave-robot mapping (teleoperation), pure mathematics: no DDS, no threads, no
// heap in the cycle. MapperNode (mapper_node.hpp) feeds it from DDS on the loop thread.
//
// Frames. Device base D (the master's measured_cp), robot base B (the robot's servo_cp and
// measured_cp / measured_cf), handle frame H (the master's orientation R_DH), tool frame T
// (the robot's orientation R_BT). The registration is fixed: p_B = R_BD p_D + t_BD; the tool
// offset R_HT maps the handle's axes onto the tool's (the tool orientation that corresponds to
// the handle orientation R_DH is R_BD R_DH R_HT, "the registered master orientation").
//
// Mapping (relative, like the dVRK's teleoperation component). When following starts (first
// engage, after a clutch, after the operator returns, after a lost stream) the mapper
// captures the master pose (p_m0, R_m0 registered) and the robot pose it is commanding
// (p_r0, R_r0). Then, each cycle:
//   p_goal = clamp_box(p_r0 + s_t R_BD (p_m - p_m0))
//   R_goal = exp(s_r log(R_m R_m0^T)) R_r0          (R_m: registered master orientation)
// so nothing jumps when following starts: the first goal is the pose already commanded.
// With s_r = 1 and the orientations aligned at the start, R_goal = R_m: absolute orientation.
//
// Alignment. With `align` on, following starts only once the angle between the registered
// master orientation and the tool's measured orientation is below `align_tolerance_deg`;
// meanwhile the robot holds and, with `guide_stiffness` > 0, a torque on the handle (limited
// to guide_max_torque_nm, faded in and out) turns it towards the tool's orientation.
//
// Jaw. target = clamp(jaw_offset + jaw_gain * grasp, jaw_min, jaw_max). When following
// starts the commanded jaw starts at the robot's measured jaw and moves towards the target at
// most `jaw_catchup_rate` rad/s until it meets it; then it follows at most `jaw_rate` rad/s.
//
// Force back. The robot's measured wrench (on the tool, in B) and jaw effort:
//   F_D = force_scale R_BD^T F_B, M_D = torque_scale R_BD^T M_B, tau_rho = grasp_scale * jaw
// each first-order low-pass filtered (force_cutoff_hz), limited in norm (max_*), then faded
// by a weight that ramps (fade_s, linear) to 1 while following with a fresh robot stream and
// to 0 otherwise: no force step on engage, clutch, loss or return.
//
// Degrading. Robot stream silent for longer than robot_hold_s: HOLDING, the robot is commanded
// its last pose, the force fades to zero. Master stream silent for longer than master_hold_s:
// HOLDING, the robot holds, no force is answered (there is no pose to answer).

#include <Eigen/Geometry>
#include <array>
#include <cdhd/common/messages.hpp>
#include <cstdint>
#include <string>
#include <string_view>

namespace cdhd::common {
class YamlSchema;
}

namespace cdhd::remote {

struct MapperConfig {
  // Scaling.
  double translation_scale = 0.5;  // robot m per master m
  double rotation_scale = 1.0;     // fraction of the master's rotation (0: none)
  // Registration device base -> robot base (p_B = R_BD p_D + t_BD); R_BD from roll, pitch,
  // yaw (fixed x, y, z axes: R = Rz(yaw) Ry(pitch) Rx(roll)).
  std::array<double, 3> registration_rpy_deg{0.0, 0.0, 0.0};
  std::array<double, 3> registration_translation_m{0.0, 0.0, 0.0};
  std::array<double, 3> tool_rpy_deg{0.0, 0.0, 0.0};  // R_HT, handle -> tool axes
  // Alignment before following.
  bool align = true;
  double align_tolerance_deg = 15.0;
  double guide_stiffness_nm_per_rad = 0.0;  // 0: no guiding torque
  double guide_max_torque_nm = 0.05;
  // Grasp -> jaw.
  double jaw_gain = 1.0;          // rad of jaw per rad of grasp
  double jaw_offset = 0.0;        // rad
  double jaw_min = 0.0;           // rad
  double jaw_max = 1.2;           // rad
  double jaw_rate = 6.0;          // rad/s while following
  double jaw_catchup_rate = 1.0;  // rad/s until the jaw meets the grasp target
  // Robot workspace (box in B) and locks.
  std::array<double, 3> workspace_min_m{-0.15, -0.15, -0.25};
  std::array<double, 3> workspace_max_m{0.15, 0.15, 0.05};
  bool lock_translation = false;
  bool lock_rotation = false;
  bool require_presence = true;
  // Force path.
  double force_scale = 1.0;   // master N per robot N
  double torque_scale = 0.0;  // master N*m per robot N*m
  double grasp_scale = 1.0;   // master grasp N*m per robot jaw N*m
  double force_cutoff_hz = 40.0;
  double max_force_n = 5.0;
  double max_torque_nm = 0.2;
  double max_grasp_nm = 0.1;
  double fade_s = 0.2;
  // Stream holds.
  double master_hold_s = 0.05;
  double robot_hold_s = 0.05;

  /// Throws common::ConfigError naming the field and the reason.
  void validate() const;
  /// Registers every key with its range on `s` (the `mapping` section of the YAML).
  static void bind(common::YamlSchema& s, MapperConfig& c);
};

/// Rotation from roll, pitch, yaw in degrees: Rz(yaw) Ry(pitch) Rx(roll).
Eigen::Matrix3d rotation_from_rpy_deg(const std::array<double, 3>& rpy_deg) noexcept;
/// Rotation vector (axis * angle, angle in [0, pi]) of a rotation matrix. Real-time safe.
Eigen::Vector3d rotation_log(const Eigen::Matrix3d& r) noexcept;
/// Rotation of a rotation vector. Real-time safe.
Eigen::Matrix3d rotation_exp(const Eigen::Vector3d& w) noexcept;
/// Plain quaternion (w, x, y, z) <-> rotation matrix; the quaternion is normalised.
Eigen::Matrix3d to_matrix(const common::msg::Quat& q) noexcept;
common::msg::Quat to_quat(const Eigen::Matrix3d& r) noexcept;

/// Mapper counters (totals since construction).
struct MapperCounters {
  std::uint64_t steps = 0;
  std::uint64_t engagements = 0;           // following started (incl. after a clutch)
  std::uint64_t clutches = 0;              // clutch presses while following
  std::uint64_t alignments = 0;            // times the mapper started waiting for alignment
  std::uint64_t presence_losses = 0;       // operator left while following
  std::uint64_t master_losses = 0;         // master stream went silent beyond master_hold_s
  std::uint64_t robot_losses = 0;          // robot stream went silent beyond robot_hold_s
  std::uint64_t rejected = 0;              // non-finite or malformed samples refused
  std::uint64_t clamped_cycles = 0;        // cycles whose goal was clamped to the workspace
  std::uint64_t limited_force_cycles = 0;  // cycles whose delivered force was limited
};

/// What one step commands.
struct MapperOutput {
  bool command_robot = false;    // servo_cp is valid (a robot pose is known)
  common::msg::Vec3 position{};  // servo_cp, m in B
  common::msg::Quat orientation{1.0, 0.0, 0.0, 0.0};
  double jaw = 0.0;            // rad
  common::msg::Vec3 force{};   // servo_cf, N in D
  common::msg::Vec3 torque{};  // N*m in D
  double grasp_moment = 0.0;   // N*m
  common::msg::NodeState state = common::msg::NodeState::kStarting;
  std::uint32_t flags = 0;           // common::msg::kNode* bits
  std::string_view reason;           // static text (valid while the Mapper lives)
  double alignment_error_rad = 0.0;  // registered master vs measured tool orientation
  double force_weight = 0.0;         // fade weight of the force path in [0, 1]
  bool clamped = false;              // the goal was clamped to the workspace box
};

class Mapper {
 public:
  /// Validates (throws common::ConfigError). `robot_name` / `device_name` are for reasons.
  explicit Mapper(MapperConfig config, std::string device_name = "cdhd",
                  std::string robot_name = "psm1");

  // Inputs, real-time safe. `rx_ns`: receive time (CLOCK_MONOTONIC). A sample with a
  // non-finite value or a quaternion far from unit norm is refused (false, counted).
  bool set_master(const common::msg::PoseGrasp& pose, std::int64_t rx_ns) noexcept;
  bool set_robot_pose(const common::msg::RobotPose& pose, std::int64_t rx_ns) noexcept;
  bool set_robot_wrench(const common::msg::RobotWrench& wrench, std::int64_t rx_ns) noexcept;

  /// One cycle at `now_ns` (CLOCK_MONOTONIC). Real-time safe: no heap, no lock, no log.
  void step(std::int64_t now_ns, MapperOutput& out) noexcept;

  [[nodiscard]] const MapperConfig& config() const noexcept { return config_; }
  [[nodiscard]] const MapperCounters& counters() const noexcept { return counters_; }
  [[nodiscard]] bool following() const noexcept { return following_; }
  /// Registered master orientation R_BD R_DH R_HT of a handle orientation.
  [[nodiscard]] Eigen::Matrix3d registered(const Eigen::Matrix3d& r_dh) const noexcept {
    return r_bd_ * r_dh * r_ht_;
  }

 private:
  /// Which inputs exist and are fresh (silent no longer than their hold time).
  struct Links {
    bool have_robot = false, robot_fresh = false;
    bool have_master = false, master_fresh = false;
  };
  /// What one cycle decided besides the robot goal: the status flags, whether the robot's
  /// force is delivered, and the alignment guide torque.
  struct Cycle {
    std::uint32_t flags = 0;
    bool deliver = false;
    bool guide = false;
    Eigen::Vector3d guide_torque = Eigen::Vector3d::Zero();
  };
  /// The inputs' freshness at `now_ns`; counts the losses and holds the robot where it is on
  /// its first pose and on its return after a loss.
  Links track_links(std::int64_t now_ns) noexcept;
  void hold_at_robot() noexcept;
  /// Both streams fresh: presence, clutch, alignment, then following.
  void operate(const Eigen::Vector3d& pm, const Eigen::Matrix3d& rm, const Eigen::Vector3d& err_b,
               double dt, Cycle& c, MapperOutput& out) noexcept;
  /// The robot goal from the master's motion since engaging (scaled, clamped, jaw rate-limited).
  void follow(const Eigen::Vector3d& pm, const Eigen::Matrix3d& rm, double dt, Cycle& c,
              MapperOutput& out) noexcept;
  void engage(const Eigen::Vector3d& pm, const Eigen::Matrix3d& rm) noexcept;
  void compute_force(double dt, bool deliver, bool guide, const Eigen::Vector3d& guide_torque,
                     MapperOutput& out) noexcept;

  MapperConfig config_;
  Eigen::Matrix3d r_bd_, r_ht_;
  Eigen::Vector3d t_bd_, ws_min_, ws_max_;
  double align_tol_rad_ = 0.0;
  std::int64_t master_hold_ns_ = 0, robot_hold_ns_ = 0;

  // Inputs.
  common::msg::PoseGrasp master_{};
  std::int64_t master_rx_ns_ = 0;  // 0: none yet
  bool master_present_ = false;
  common::msg::RobotPose robot_{};
  std::int64_t robot_rx_ns_ = 0;
  common::msg::RobotWrench wrench_{};
  std::int64_t wrench_rx_ns_ = 0;

  // State.
  std::int64_t last_step_ns_ = 0;
  bool have_hold_ = false;  // a pose to command exists (the first robot pose, then goals)
  Eigen::Vector3d hold_p_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d hold_r_ = Eigen::Matrix3d::Identity();
  double hold_jaw_ = 0.0;
  bool following_ = false;
  bool aligning_ = false;
  bool was_clutched_ = false;
  bool master_lost_ = false, robot_lost_ = false;
  bool jaw_catching_up_ = false;
  Eigen::Vector3d pm0_ = Eigen::Vector3d::Zero(), pr0_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d rm0_ = Eigen::Matrix3d::Identity(), rr0_ = Eigen::Matrix3d::Identity();
  // Force path: filter states (F, M, tau_rho) and fade weights.
  Eigen::Vector3d f_filt_ = Eigen::Vector3d::Zero(), m_filt_ = Eigen::Vector3d::Zero();
  double g_filt_ = 0.0;
  double force_weight_ = 0.0, guide_weight_ = 0.0;
  Eigen::Vector3d guide_torque_ = Eigen::Vector3d::Zero();
  MapperCounters counters_;

  // Reasons, built at construction (the cycle only points at them).
  std::string reason_no_robot_, reason_no_master_, reason_robot_lost_, reason_master_lost_;
};

}  // namespace cdhd::remote
