// The mapper's mathematics (mapper.hpp), without DDS: scaling, registration, clutch without
// a jump, alignment and its guiding torque, jaw catch-up, locks, workspace limits, presence,
// the force path (direction after registration, scale, filter, limit, fade) and the holds.
#include <gtest/gtest.h>

#include <cdhd/common/config_error.hpp>
#include <cdhd/remote/mapper.hpp>
#include <cdhd/remote/mapper_node.hpp>
#include <cmath>
#include <limits>
#include <numbers>

#include "alloc_trap.hpp"

namespace cdhd::test {
namespace {

namespace msg = common::msg;
using remote::Mapper;
using remote::MapperConfig;
using remote::MapperOutput;

constexpr double kPi = std::numbers::pi;
constexpr std::int64_t kMs = 1000000;

Eigen::Vector3d v3(const msg::Vec3& v) {
  return {v[0], v[1], v[2]};
}

Eigen::Matrix3d rot(double angle_deg, const Eigen::Vector3d& axis) {
  return Eigen::AngleAxisd(angle_deg * kPi / 180.0, axis.normalized()).toRotationMatrix();
}

double angle_between(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle();
}

/// A mapper fed every millisecond with the current master and robot samples.
struct Rig {
  explicit Rig(MapperConfig c = {}) : mapper(c) {
    master.buttons = msg::kButtonPresence;
    robot.position = {0.01, -0.02, -0.05};
  }
  void step(int n = 1, bool feed_master = true, bool feed_robot = true) {
    for (int i = 0; i < n; ++i) {
      t += kMs;
      if (feed_master) {
        EXPECT_TRUE(mapper.set_master(master, t));
      }
      if (feed_robot) {
        EXPECT_TRUE(mapper.set_robot_pose(robot, t));
        EXPECT_TRUE(mapper.set_robot_wrench(wrench, t));
      }
      mapper.step(t, out);
    }
  }
  /// The robot reaches what it is commanded (an ideal robot).
  void robot_follows() {
    robot.position = out.position;
    robot.orientation = out.orientation;
    robot.jaw = out.jaw;
  }
  void set_master_rotation(const Eigen::Matrix3d& r) { master.orientation = remote::to_quat(r); }

  Mapper mapper;
  std::int64_t t = 1000 * kMs;
  msg::PoseGrasp master{};
  msg::RobotPose robot{};
  msg::RobotWrench wrench{};
  MapperOutput out{};
};

TEST(Mapper, WaitsForTheRobotThenHoldsItsFirstPose) {
  Rig rig;
  rig.step(3, true, false);
  EXPECT_EQ(rig.out.state, msg::NodeState::kWaiting);
  EXPECT_FALSE(rig.out.command_robot) << "no robot pose known: nothing to command";
  rig.step(1);
  EXPECT_TRUE(rig.out.command_robot);
  EXPECT_EQ(rig.out.state, msg::NodeState::kActive);
  EXPECT_NEAR((v3(rig.out.position) - v3(rig.robot.position)).norm(), 0.0, 1e-12)
      << "following starts where the robot is";
}

TEST(Mapper, TranslationIsScaledAndRotatedByTheRegistration) {
  MapperConfig c;
  c.translation_scale = 0.25;
  c.registration_rpy_deg = {0.0, 0.0, 90.0};  // device x -> robot y, device y -> robot -x
  c.align = false;
  Rig rig(c);
  rig.step(2);
  const Eigen::Vector3d p0 = v3(rig.out.position);
  const Eigen::Vector3d dm(0.04, 0.02, -0.01);
  rig.master.position = {dm.x(), dm.y(), dm.z()};
  rig.step(1);
  const Eigen::Vector3d dr = v3(rig.out.position) - p0;
  // Rz(90°): (x, y, z) -> (-y, x, z), times the scale.
  EXPECT_NEAR(dr.x(), -0.25 * dm.y(), 1e-12);
  EXPECT_NEAR(dr.y(), 0.25 * dm.x(), 1e-12);
  EXPECT_NEAR(dr.z(), 0.25 * dm.z(), 1e-12);
  EXPECT_NEAR(dr.norm(), 0.25 * dm.norm(), 1e-12) << "a registration rotation keeps lengths";
}

TEST(Mapper, OrientationFollowsAbsoluteOnceAlignedAndScalesRotation) {
  MapperConfig c;
  c.registration_rpy_deg = {0.0, 0.0, 90.0};
  c.tool_rpy_deg = {180.0, 0.0, 0.0};
  Rig rig(c);
  // The tool starts where the registered master orientation is: aligned.
  const Eigen::Matrix3d r_bd = rot(90, Eigen::Vector3d::UnitZ());
  const Eigen::Matrix3d r_ht = rot(180, Eigen::Vector3d::UnitX());
  rig.robot.orientation = remote::to_quat(r_bd * r_ht);
  rig.step(2);
  ASSERT_TRUE(rig.mapper.following());
  const Eigen::Matrix3d r_dh = rot(30, Eigen::Vector3d(1, 2, 0.5));
  rig.set_master_rotation(r_dh);
  rig.step(1);
  EXPECT_NEAR(angle_between(remote::to_matrix(rig.out.orientation), r_bd * r_dh * r_ht), 0.0, 1e-9);

  MapperConfig half = c;
  half.rotation_scale = 0.5;
  Rig h(half);
  h.robot.orientation = remote::to_quat(r_bd * r_ht);
  h.step(2);
  const Eigen::Matrix3d r0 = remote::to_matrix(h.out.orientation);
  h.set_master_rotation(rot(40, Eigen::Vector3d::UnitY()));
  h.step(1);
  const Eigen::Matrix3d r1 = remote::to_matrix(h.out.orientation);
  EXPECT_NEAR(angle_between(r0, r1) * 180.0 / kPi, 20.0, 1e-9) << "half the master's rotation";
  // About the registered axis: device y -> robot -x under Rz(90°).
  const Eigen::AngleAxisd delta(r1 * r0.transpose());
  EXPECT_NEAR(std::abs(delta.axis().dot(Eigen::Vector3d(-1, 0, 0))), 1.0, 1e-9);
}

TEST(Mapper, ClutchRepositionsTheMasterWithoutMovingOrJumpingTheRobot) {
  MapperConfig c;
  c.translation_scale = 0.5;
  Rig rig(c);
  rig.step(2);
  rig.master.position = {0.02, 0.0, 0.0};
  rig.step(1);
  const Eigen::Vector3d before = v3(rig.out.position);
  rig.master.buttons |= msg::kButtonClutch;
  rig.step(1);
  EXPECT_TRUE(rig.out.flags & msg::kNodeClutched);
  EXPECT_FALSE(rig.out.flags & msg::kNodeFollowing);
  for (int i = 0; i < 50; ++i) {  // the operator moves the master far while clutched
    rig.master.position = {0.02 - 0.002 * i, 0.001 * i, 0.0};
    rig.step(1);
    EXPECT_NEAR((v3(rig.out.position) - before).norm(), 0.0, 1e-12) << "robot held at " << i;
  }
  rig.master.buttons &= ~msg::kButtonClutch;
  rig.step(1);
  EXPECT_TRUE(rig.out.flags & msg::kNodeFollowing);
  EXPECT_NEAR((v3(rig.out.position) - before).norm(), 0.0, 1e-12) << "no jump on re-engage";
  const Eigen::Vector3d m_engage = v3(rig.master.position);
  rig.master.position = {m_engage.x() + 0.01, m_engage.y(), m_engage.z()};
  rig.step(1);
  EXPECT_NEAR((v3(rig.out.position) - before).x(), 0.5 * 0.01, 1e-12)
      << "motion relative to the re-captured offset";
  EXPECT_EQ(rig.mapper.counters().clutches, 1u);
  EXPECT_EQ(rig.mapper.counters().engagements, 2u);
}

TEST(Mapper, AlignmentHoldsTheRobotAndTheGuidingTorqueConvergesIt) {
  MapperConfig c;
  c.align_tolerance_deg = 5.0;
  c.guide_stiffness_nm_per_rad = 0.5;
  c.guide_max_torque_nm = 0.1;
  c.fade_s = 0.05;
  Rig rig(c);
  const Eigen::Matrix3d tool = rot(60, Eigen::Vector3d(0.3, -1, 0.2));
  rig.robot.orientation = remote::to_quat(tool);
  rig.step(1);
  EXPECT_TRUE(rig.out.flags & msg::kNodeAligning);
  EXPECT_EQ(rig.out.state, msg::NodeState::kWaiting);
  const Eigen::Vector3d p_hold = v3(rig.out.position);
  // The handle turns under the torque like a damped body: w = torque / b.
  const double b = 0.02;  // N*m*s/rad
  Eigen::Matrix3d r_dh = Eigen::Matrix3d::Identity();
  double previous = angle_between(r_dh, tool);
  int steps = 0;
  while (!rig.mapper.following() && steps < 5000) {
    const Eigen::Vector3d tau = v3(rig.out.torque);
    EXPECT_LE(tau.norm(), c.guide_max_torque_nm + 1e-12);
    r_dh = remote::rotation_exp(tau / b * 1e-3) * r_dh;
    rig.set_master_rotation(r_dh);
    rig.master.position = {0.001 * std::sin(steps * 0.01), 0.0, 0.0};  // the hand wobbles
    rig.step(1);
    EXPECT_NEAR((v3(rig.out.position) - p_hold).norm(), 0.0, 1e-12) << "held while aligning";
    const double now = angle_between(r_dh, tool);
    if (steps > 60) {
      EXPECT_LE(now, previous + 1e-9) << "the error never grows under the torque";
    }
    previous = now;
    ++steps;
  }
  ASSERT_TRUE(rig.mapper.following()) << "aligned within 5 s of guiding";
  EXPECT_LE(rig.out.alignment_error_rad, 5.0 * kPi / 180.0 + 1e-9);
  EXPECT_EQ(rig.mapper.counters().alignments, 1u);
  // The guide fades out (no torque step) once following.
  const double tau0 = v3(rig.out.torque).norm();
  rig.step(1);
  EXPECT_LE(v3(rig.out.torque).norm(), tau0 + 1e-12);
}

TEST(Mapper, JawCatchesUpAtItsRateThenFollows) {
  MapperConfig c;
  c.jaw_gain = 2.0;
  c.jaw_offset = 0.1;
  c.jaw_catchup_rate = 0.5;
  c.jaw_rate = 4.0;
  Rig rig(c);
  rig.robot.jaw = 0.2;
  rig.master.grasp = 0.45;  // target 0.1 + 2 * 0.45 = 1.0
  rig.step(1);
  ASSERT_TRUE(rig.mapper.following());
  double last = 0.2;
  int steps = 1;
  EXPECT_NEAR(rig.out.jaw, 0.2 + 0.5e-3, 1e-12) << "starts at the robot's jaw, no jump";
  last = rig.out.jaw;
  while (std::abs(rig.out.jaw - 1.0) > 1e-12 && steps < 5000) {
    rig.step(1);
    EXPECT_LE(rig.out.jaw - last, 0.5e-3 + 1e-12) << "catch-up rate";
    EXPECT_GE(rig.out.jaw, last);
    last = rig.out.jaw;
    ++steps;
  }
  EXPECT_NEAR(steps, 1600, 2) << "0.8 rad at 0.5 rad/s";
  rig.master.grasp = 0.0;  // target 0.1 (clamped to min 0): now at the following rate
  rig.step(1);
  EXPECT_NEAR(last - rig.out.jaw, 4.0e-3, 1e-12);
  rig.master.grasp = 10.0;  // beyond jaw_max
  rig.step(2000);
  EXPECT_NEAR(rig.out.jaw, c.jaw_max, 1e-12);
}

TEST(Mapper, LocksKeepTranslationOrRotation) {
  MapperConfig c;
  c.lock_translation = true;
  Rig rig(c);
  rig.step(2);
  const Eigen::Vector3d p0 = v3(rig.out.position);
  rig.master.position = {0.05, 0.05, 0.05};
  rig.set_master_rotation(rot(10, Eigen::Vector3d::UnitZ()));
  rig.step(1);
  EXPECT_NEAR((v3(rig.out.position) - p0).norm(), 0.0, 1e-12);
  EXPECT_NEAR(angle_between(remote::to_matrix(rig.out.orientation), Eigen::Matrix3d::Identity()) *
                  180.0 / kPi,
              10.0, 1e-9);

  MapperConfig r = MapperConfig{};
  r.lock_rotation = true;
  Rig rr(r);
  rr.step(2);
  rr.master.position = {0.01, 0.0, 0.0};
  rr.set_master_rotation(rot(10, Eigen::Vector3d::UnitZ()));
  rr.step(1);
  EXPECT_NEAR(angle_between(remote::to_matrix(rr.out.orientation), Eigen::Matrix3d::Identity()),
              0.0, 1e-12);
  EXPECT_GT(rr.out.position[0], rr.robot.position[0]);
}

TEST(Mapper, GoalStaysInsideTheWorkspaceAndFollowsBackWithoutDrift) {
  MapperConfig c;
  c.translation_scale = 1.0;
  c.workspace_min_m = {-0.05, -0.05, -0.1};
  c.workspace_max_m = {0.05, 0.05, 0.0};
  Rig rig(c);
  rig.robot.position = {0.0, 0.0, -0.05};
  rig.step(2);
  for (int i = 0; i <= 100; ++i) {
    rig.master.position = {0.002 * i, -0.001 * i, 0.0};
    rig.step(1);
    for (int k = 0; k < 3; ++k) {
      EXPECT_GE(rig.out.position[k], c.workspace_min_m[k] - 1e-12);
      EXPECT_LE(rig.out.position[k], c.workspace_max_m[k] + 1e-12);
    }
  }
  EXPECT_TRUE(rig.out.clamped);
  EXPECT_NEAR(rig.out.position[0], 0.05, 1e-12);
  rig.master.position = {0.01, -0.01, 0.0};  // back inside: the mapping is unchanged
  rig.step(1);
  EXPECT_FALSE(rig.out.clamped);
  EXPECT_NEAR(rig.out.position[0], 0.01, 1e-12);
  EXPECT_NEAR(rig.out.position[1], -0.01, 1e-12);
}

TEST(Mapper, WithoutPresenceTheRobotHoldsAndNoForceIsCommanded) {
  MapperConfig c;
  c.fade_s = 0.01;
  Rig rig(c);
  rig.wrench.force = {0.0, 0.0, 2.0};
  rig.step(50);
  EXPECT_GT(v3(rig.out.force).norm(), 1.0);
  const Eigen::Vector3d held = v3(rig.out.position);
  rig.master.buttons = 0;  // hand off the handle
  rig.master.position = {0.05, 0.0, 0.0};
  rig.step(20);
  EXPECT_EQ(rig.out.state, msg::NodeState::kWaiting);
  EXPECT_FALSE(rig.mapper.following());
  EXPECT_NEAR((v3(rig.out.position) - held).norm(), 0.0, 1e-12);
  EXPECT_EQ(v3(rig.out.force).norm(), 0.0) << "faded out within fade_s";
  EXPECT_EQ(rig.mapper.counters().presence_losses, 1u);
  MapperConfig off = c;
  off.require_presence = false;
  Rig free(off);
  free.master.buttons = 0;
  free.step(2);
  EXPECT_TRUE(free.mapper.following()) << "presence gating can be switched off";
}

TEST(Mapper, ForceComesBackRotatedScaledFilteredAndLimited) {
  MapperConfig c;
  c.registration_rpy_deg = {0.0, 0.0, 90.0};
  c.force_scale = 0.5;
  c.grasp_scale = 2.0;
  c.force_cutoff_hz = 20.0;
  c.max_force_n = 3.0;
  c.max_grasp_nm = 0.08;
  c.fade_s = 0.001;  // full weight after one step: the filter alone shapes the response
  c.align = false;
  Rig rig(c);
  rig.step(5);
  ASSERT_TRUE(rig.mapper.following());
  // A robot force along robot +x is, with R_BD = Rz(90°), along device -y: R_BD^T (1,0,0).
  rig.wrench.force = {2.0, 0.0, 0.0};
  rig.wrench.jaw_effort = 0.01;
  const double alpha = 1.0 - std::exp(-2.0 * kPi * 20.0 * 1e-3);
  for (int n = 1; n <= 30; ++n) {
    rig.step(1);
    const double expected = 0.5 * 2.0 * (1.0 - std::pow(1.0 - alpha, n));
    EXPECT_NEAR(rig.out.force[1], -expected, 1e-9) << n;
    EXPECT_NEAR(rig.out.force[0], 0.0, 1e-12);
    EXPECT_NEAR(rig.out.grasp_moment, 0.02 * (1.0 - std::pow(1.0 - alpha, n)), 1e-9);
  }
  rig.step(500);
  EXPECT_NEAR(rig.out.force[1], -1.0, 1e-6) << "steady state: scale * R^T f";
  // The force power the master sees matches the robot's: R^T f . R^T v = f . v.
  rig.wrench.force = {30.0, -40.0, 0.0};  // 50 N -> 25 N scaled -> limited to 3 N
  rig.wrench.jaw_effort = 1.0;
  rig.step(1000);
  EXPECT_NEAR(v3(rig.out.force).norm(), 3.0, 1e-9);
  const Eigen::Vector3d dir = rot(90, Eigen::Vector3d::UnitZ()).transpose() *
                              Eigen::Vector3d(30.0, -40.0, 0.0).normalized();
  EXPECT_NEAR(v3(rig.out.force).normalized().dot(dir), 1.0, 1e-9) << "limited along its direction";
  EXPECT_NEAR(rig.out.grasp_moment, 0.08, 1e-12);
  EXPECT_GT(rig.mapper.counters().limited_force_cycles, 0u);
}

TEST(Mapper, RobotDeadlineHoldsTheRobotAndFadesTheForceOut) {
  MapperConfig c;
  c.robot_hold_s = 0.02;
  c.fade_s = 0.1;
  Rig rig(c);
  rig.wrench.force = {0.0, 0.0, 2.0};
  rig.step(400);
  ASSERT_NEAR(rig.out.force[2], 2.0, 1e-6);
  // The robot stream stops; the master keeps moving.
  double previous = rig.out.force[2];
  int holding_at = -1;
  Eigen::Vector3d held = Eigen::Vector3d::Zero();
  msg::Quat held_q{};
  for (int i = 0; i < 300; ++i) {
    rig.master.position = {0.01 + 1e-4 * i, 0.0, 0.0};
    const Eigen::Vector3d last_goal = v3(rig.out.position);
    const msg::Quat last_q = rig.out.orientation;
    rig.step(1, true, false);
    if (rig.out.state == msg::NodeState::kHolding && holding_at < 0) {
      holding_at = i;
      held = last_goal;  // the last pose commanded before the hold
      held_q = last_q;
    }
    const double f = rig.out.force[2];
    EXPECT_LE(previous - f, 2.0 * 1e-3 / c.fade_s + 1e-9) << "a fade, not a step, at " << i;
    previous = f;
    if (holding_at >= 0) {
      EXPECT_TRUE(rig.out.flags & msg::kNodePeerLost);
      EXPECT_TRUE(rig.out.command_robot) << "the robot is held, still commanded";
      EXPECT_NEAR((v3(rig.out.position) - held).norm(), 0.0, 1e-12);
      EXPECT_EQ(rig.out.orientation, held_q);
    }
  }
  EXPECT_NEAR(holding_at, 20, 1) << "holds once the robot is silent beyond robot_hold_s";
  EXPECT_EQ(rig.out.force[2], 0.0);
  EXPECT_NE(rig.out.reason.find("deadline"), std::string_view::npos) << rig.out.reason;
  EXPECT_EQ(rig.mapper.counters().robot_losses, 1u);
  // The robot returns (here: still where it was at the start, as a restarted robot may be):
  // following restarts from where the robot is, not from the stale held pose.
  rig.step(1);
  EXPECT_TRUE(rig.mapper.following());
  EXPECT_NEAR((v3(rig.out.position) - v3(rig.robot.position)).norm(), 0.0, 1e-12);
  EXPECT_GT((held - v3(rig.robot.position)).norm(), 1e-3) << "the test distinguishes the two";
}

TEST(Mapper, MasterLossHoldsTheRobot) {
  MapperConfig c;
  c.master_hold_s = 0.03;
  Rig rig(c);
  rig.step(10);
  const Eigen::Vector3d held = v3(rig.out.position);
  rig.step(40, false, true);
  EXPECT_EQ(rig.out.state, msg::NodeState::kHolding);
  EXPECT_TRUE(rig.out.flags & msg::kNodeMasterLost);
  EXPECT_NEAR((v3(rig.out.position) - held).norm(), 0.0, 1e-12);
  EXPECT_EQ(rig.mapper.counters().master_losses, 1u);
}

TEST(Mapper, MalformedSamplesAreRefusedAndCounted) {
  Rig rig;
  msg::PoseGrasp bad = rig.master;
  bad.position[1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(rig.mapper.set_master(bad, 1));
  bad = rig.master;
  bad.orientation = {0.1, 0.0, 0.0, 0.0};  // far from a unit quaternion
  EXPECT_FALSE(rig.mapper.set_master(bad, 1));
  msg::RobotWrench w;
  w.jaw_effort = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(rig.mapper.set_robot_wrench(w, 1));
  EXPECT_EQ(rig.mapper.counters().rejected, 3u);
}

TEST(Mapper, ConfigErrorsNameTheField) {
  auto expect_field = [](MapperConfig c, const std::string& field) {
    try {
      c.validate();
      ADD_FAILURE() << "no error for " << field;
    } catch (const common::ConfigError& e) {
      EXPECT_EQ(e.field(), field) << e.what();
    }
  };
  MapperConfig c;
  c.translation_scale = 0.0;
  expect_field(c, "mapping.translation_scale");
  c = {};
  c.jaw_min = 1.0;
  c.jaw_max = 0.5;
  expect_field(c, "mapping.jaw.max_rad");
  c = {};
  c.workspace_min_m[2] = 0.1;
  expect_field(c, "mapping.workspace.max_m[2]");
  c = {};
  c.force_cutoff_hz = std::numeric_limits<double>::quiet_NaN();
  expect_field(c, "mapping.force.cutoff_hz");
}

TEST(Mapper, StepDoesNotAllocate) {
  MapperConfig c;
  c.guide_stiffness_nm_per_rad = 0.5;
  Rig rig(c);
  rig.wrench.force = {1.0, 2.0, 3.0};
  rig.wrench.jaw_effort = 0.05;
  rig.step(10);
  std::size_t allocations = 0;
  {
    AllocationTrap trap;
    for (int i = 0; i < 3000; ++i) {
      rig.master.position = {0.001 * (i % 50), 0.0, 0.0};
      rig.master.buttons = msg::kButtonPresence | ((i / 500) % 2 ? msg::kButtonClutch : 0u);
      rig.set_master_rotation(rot(i % 700 < 350 ? 0.0 : 40.0, Eigen::Vector3d::UnitX()));
      rig.step(1, true, i % 400 < 300);  // following, clutched, aligning, robot lost
    }
    allocations = trap.count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_GT(rig.mapper.counters().clutches, 0u);
  EXPECT_GT(rig.mapper.counters().robot_losses, 0u);
}

TEST(MapperNodeConfig, ShippedFileParsesAndErrorsNameTheField) {
  const auto cfg =
      remote::MapperNodeConfig::load(std::string(CDHD_SOURCE_DIR) + "/deploy/remote/mapper.yaml");
  EXPECT_EQ(cfg.device, "cdhd");
  EXPECT_EQ(cfg.robot, "psm1");
  EXPECT_EQ(cfg.name, "mapper");
  EXPECT_EQ(cfg.source_id, 2u);
  EXPECT_EQ(cfg.mapping.translation_scale, MapperConfig{}.translation_scale);
  auto error_of = [](const std::string& text) {
    try {
      (void)remote::MapperNodeConfig::parse(text, "m.yaml");
    } catch (const common::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(error_of("mapping:\n  translation_scale: 20\n").find("mapping.translation_scale"),
            std::string::npos);
  EXPECT_NE(
      error_of("mapping:\n  jaw:\n    min_rad: 1\n    max_rad: 0.5\n").find("mapping.jaw.max_rad"),
      std::string::npos);
  EXPECT_NE(error_of("mapping:\n  force:\n    cutof_hz: 5\n").find("cutof_hz"), std::string::npos)
      << "unknown keys are errors";
  EXPECT_NE(error_of("robot: 'a b'\n").find("robot"), std::string::npos);
}

}  // namespace
}  // namespace cdhd::test
