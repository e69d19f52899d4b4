// The simulated robot (robot_sim.hpp): servo bandwidth against the analytic step responses,
// velocity / acceleration limits, plane and sphere contact forces against penetration and
// velocity, stick/slip friction, grasp effort against squeeze, config errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cdhd/common/config_error.hpp>
#include <cdhd/remote/mapper.hpp>
#include <cdhd/remote/robot_sim.hpp>
#include <cdhd/remote/robot_sim_node.hpp>
#include <cmath>
#include <numbers>

#include "alloc_trap.hpp"

namespace cdhd::test {
namespace {

namespace msg = common::msg;
using remote::RobotCommand;
using remote::RobotMeasurement;
using remote::SimRobot;
using remote::SimRobotConfig;
using remote::TissueConfig;
using remote::TissueContact;

constexpr double kPi = std::numbers::pi;
constexpr double kDt = 1e-3;

Eigen::Vector3d v3(const msg::Vec3& v) {
  return {v[0], v[1], v[2]};
}

SimRobotConfig free_space() {
  SimRobotConfig c;  // no tissue, no object
  c.grasp_object.enabled = false;
  c.initial_position = {0.0, 0.0, 0.0};
  c.max_velocity = 10.0;
  c.max_acceleration = 1000.0;
  return c;
}

TEST(SimRobot, FirstOrderStepReachesSixtyThreePercentAtOneTimeConstant) {
  SimRobotConfig c = free_space();
  c.dynamics = SimRobotConfig::Dynamics::kFirstOrder;
  c.bandwidth_hz = 5.0;
  SimRobot robot(c);
  RobotCommand cmd;
  cmd.position = {0.01, 0.0, 0.0};
  cmd.jaw = c.initial_jaw;
  RobotMeasurement m;
  const double tau = 1.0 / (2.0 * kPi * c.bandwidth_hz);
  for (int i = 1; i <= 200; ++i) {
    robot.update(kDt, &cmd, m);
    const double t = i * kDt;
    const double expected = 0.01 * (1.0 - std::exp(-t / tau));
    EXPECT_NEAR(m.position[0], expected, 0.01 * 0.02) << "t = " << t;
  }
}

TEST(SimRobot, SecondOrderStepMatchesTheCriticallyDampedResponse) {
  SimRobotConfig c = free_space();
  c.dynamics = SimRobotConfig::Dynamics::kSecondOrder;
  c.bandwidth_hz = 4.0;
  c.damping_ratio = 1.0;
  SimRobot robot(c);
  RobotCommand cmd;
  cmd.position = {0.0, -0.02, 0.0};
  cmd.jaw = c.initial_jaw;
  RobotMeasurement m;
  const double wn = 2.0 * kPi * c.bandwidth_hz;
  double max_overshoot = 0.0;
  for (int i = 1; i <= 500; ++i) {
    robot.update(kDt, &cmd, m);
    const double t = i * kDt;
    const double expected = -0.02 * (1.0 - (1.0 + wn * t) * std::exp(-wn * t));
    EXPECT_NEAR(m.position[1], expected, 0.02 * 0.02) << "t = " << t;
    max_overshoot = std::max(max_overshoot, -m.position[1] - 0.02);
  }
  EXPECT_LE(max_overshoot, 1e-6) << "critically damped: no overshoot";
}

TEST(SimRobot, VelocityAndAccelerationLimitsHold) {
  SimRobotConfig c = free_space();
  c.bandwidth_hz = 20.0;
  c.max_velocity = 0.05;
  c.max_acceleration = 1.0;
  SimRobot robot(c);
  RobotCommand cmd;
  cmd.position = {0.1, 0.05, -0.05};
  cmd.jaw = c.initial_jaw;
  RobotMeasurement m;
  Eigen::Vector3d p_prev = Eigen::Vector3d::Zero(), v_prev = Eigen::Vector3d::Zero();
  double v_max_seen = 0.0;
  for (int i = 0; i < 4000; ++i) {
    robot.update(kDt, &cmd, m);
    const Eigen::Vector3d p = v3(m.position);
    const Eigen::Vector3d v = (p - p_prev) / kDt;  // finite differences of the measurement
    EXPECT_LE(v.norm(), c.max_velocity * (1.0 + 1e-9)) << i;
    if (i > 0) {
      EXPECT_LE((v - v_prev).norm() / kDt, c.max_acceleration * 1.05) << i;
    }
    v_max_seen = std::max(v_max_seen, v.norm());
    p_prev = p;
    v_prev = v;
  }
  EXPECT_GT(v_max_seen, 0.99 * c.max_velocity) << "the limit is reached, not avoided";
  EXPECT_NEAR((v3(m.position) - v3(cmd.position)).norm(), 0.0, 1e-4) << "and it arrives";
}

TEST(SimRobot, RotationFollowsWithinItsAngularVelocityLimit) {
  SimRobotConfig c = free_space();
  c.max_angular_velocity = 1.0;
  SimRobot robot(c);
  RobotCommand cmd;
  const Eigen::Matrix3d target =
      Eigen::AngleAxisd(1.0, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
  cmd.orientation = remote::to_quat(target);
  cmd.jaw = c.initial_jaw;
  RobotMeasurement m;
  Eigen::Matrix3d prev = Eigen::Matrix3d::Identity();
  for (int i = 0; i < 3000; ++i) {
    robot.update(kDt, &cmd, m);
    const Eigen::Matrix3d r = remote::to_matrix(m.orientation);
    EXPECT_LE(Eigen::AngleAxisd(r * prev.transpose()).angle() / kDt, 1.0 * (1.0 + 1e-6)) << i;
    prev = r;
  }
  EXPECT_LE(Eigen::AngleAxisd(prev.transpose() * target).angle(), 1e-3);
}

TEST(SimRobot, HoldsWhereItIsWithoutACommand) {
  SimRobotConfig c = free_space();
  c.dynamics = SimRobotConfig::Dynamics::kFirstOrder;
  SimRobot robot(c);
  RobotCommand cmd;
  cmd.position = {0.05, 0.0, 0.0};
  cmd.jaw = c.initial_jaw;
  RobotMeasurement m;
  for (int i = 0; i < 20; ++i) robot.update(kDt, &cmd, m);
  const double x = m.position[0];
  ASSERT_GT(x, 0.001);
  for (int i = 0; i < 500; ++i) robot.update(kDt, nullptr, m);
  EXPECT_NEAR(m.position[0], x, 1e-3) << "stops near where the commands stopped";
  EXPECT_LT(v3(m.velocity).norm(), 1e-6);
}

TissueConfig plane_config() {
  TissueConfig t;
  t.shape = TissueConfig::Shape::kPlane;
  t.point = {0.0, 0.0, 0.0};
  t.normal = {0.0, 0.0, 1.0};
  t.stiffness = 400.0;
  t.damping = 3.0;
  t.tangential_stiffness = 500.0;
  t.tangential_damping = 0.0;
  t.static_friction = 0.5;
  t.kinetic_friction = 0.3;
  t.stick_velocity = 1e-3;
  return t;
}

TEST(TissueContact, PlaneNormalForceIsSpringPlusDamper) {
  TissueContact plane(plane_config());
  const Eigen::Vector3d zero = Eigen::Vector3d::Zero();
  EXPECT_FALSE(plane.update({0.0, 0.0, 0.001}, zero).in_contact) << "above the surface";
  for (double depth : {0.001, 0.004, 0.01}) {
    plane.reset();
    const auto r = plane.update({0.0, 0.0, -depth}, zero);
    ASSERT_TRUE(r.in_contact);
    EXPECT_NEAR(r.force.z(), 400.0 * depth, 1e-9) << depth;
    EXPECT_NEAR(r.force.head<2>().norm(), 0.0, 1e-12);
  }
  // Finite difference: dF/d(depth) = k.
  plane.reset();
  const double f1 = plane.update({0.0, 0.0, -0.005}, zero).force.z();
  plane.reset();
  const double f2 = plane.update({0.0, 0.0, -0.005 - 1e-6}, zero).force.z();
  EXPECT_NEAR((f2 - f1) / 1e-6, 400.0, 1e-3);
  // Pressing in at 0.1 m/s adds b v; pulling out faster than k d / b gives no pull.
  plane.reset();
  EXPECT_NEAR(plane.update({0.0, 0.0, -0.005}, {0.0, 0.0, -0.1}).force.z(), 2.0 + 0.3, 1e-9);
  plane.reset();
  EXPECT_EQ(plane.update({0.0, 0.0, -0.005}, {0.0, 0.0, 1.0}).force.z(), 0.0)
      << "tissue pushes, never pulls";
}

TEST(TissueContact, SphereForceIsRadialAndGrowsWithPenetration) {
  TissueConfig t = plane_config();
  t.shape = TissueConfig::Shape::kSphere;
  t.point = {0.1, 0.0, 0.0};
  t.radius = 0.02;
  TissueContact sphere(t);
  const Eigen::Vector3d dir = Eigen::Vector3d(-1.0, 0.5, 0.3).normalized();
  for (double depth : {0.0005, 0.002, 0.006}) {
    sphere.reset();
    const Eigen::Vector3d p = Eigen::Vector3d(0.1, 0.0, 0.0) + (0.02 - depth) * dir;
    const auto r = sphere.update(p, Eigen::Vector3d::Zero());
    ASSERT_TRUE(r.in_contact);
    EXPECT_NEAR(r.depth, depth, 1e-12);
    EXPECT_NEAR(r.force.norm(), 400.0 * depth, 1e-9);
    EXPECT_NEAR(r.force.normalized().dot(dir), 1.0, 1e-9) << "outward, along the radius";
  }
  sphere.reset();
  EXPECT_FALSE(sphere.update(Eigen::Vector3d(0.1, 0.0, 0.0) + 0.021 * dir, Eigen::Vector3d::Zero())
                   .in_contact);
}

TEST(TissueContact, FrictionSticksWithinTheStaticConeThenSlipsAtKinetic) {
  TissueContact plane(plane_config());
  const double depth = 0.005;
  const double fn = 400.0 * depth;  // 2 N
  const double speed = 0.002;       // m/s, slow: damping is off anyway
  const Eigen::Vector3d v(speed, 0.0, 0.0);
  bool slipped = false;
  double x_slip = 0.0;
  for (int i = 0; i <= 6000; ++i) {
    const double x = speed * kDt * i;
    const auto r = plane.update({x, 0.0, -depth}, i == 0 ? Eigen::Vector3d::Zero() : v);
    ASSERT_TRUE(r.in_contact);
    const double ft = r.tangential.norm();
    EXPECT_LE(ft, 0.5 * fn + 1e-9) << "never outside the static cone, x = " << x;
    EXPECT_LE(r.tangential.x(), 1e-12) << "friction opposes the motion";
    if (!r.slipping && !slipped) {
      EXPECT_NEAR(ft, 500.0 * x, 1e-9) << "stick: the tangential spring, x = " << x;
    }
    if (r.slipping && !slipped) {
      slipped = true;
      x_slip = x;
    }
    if (slipped && x > x_slip + 0.001) {
      EXPECT_NEAR(ft, 0.3 * fn, 1e-9) << "sliding at the kinetic friction, x = " << x;
    }
  }
  ASSERT_TRUE(slipped);
  EXPECT_NEAR(x_slip, 0.5 * fn / 500.0, 2.0 * speed * kDt) << "slips where k_t x = mu_s Fn";
  // Stopping: it sticks again, holding the kinetic force; a small move back unloads it.
  const double x_end = speed * kDt * 6000;
  auto r = plane.update({x_end, 0.0, -depth}, Eigen::Vector3d::Zero());
  EXPECT_FALSE(r.slipping);
  EXPECT_NEAR(r.tangential.norm(), 0.3 * fn, 1e-9);
  r = plane.update({x_end - 0.0005, 0.0, -depth}, Eigen::Vector3d::Zero());
  EXPECT_FALSE(r.slipping);
  EXPECT_NEAR(r.tangential.norm(), 0.3 * fn - 500.0 * 0.0005, 1e-9);
}

TEST(SimRobot, ContactWithThePlaneGivesTheMeasuredForce) {
  SimRobotConfig c = free_space();
  TissueConfig t = plane_config();
  t.point = {0.0, 0.0, -0.02};
  c.tissues = {t};
  SimRobot robot(c);
  RobotCommand cmd;
  cmd.position = {0.0, 0.0, -0.026};  // 6 mm into the plane
  cmd.jaw = c.initial_jaw;
  RobotMeasurement m;
  for (int i = 0; i < 3000; ++i) robot.update(kDt, &cmd, m);
  EXPECT_TRUE(m.in_contact);
  const double depth = -0.02 - m.position[2];
  EXPECT_NEAR(depth, 0.006, 1e-5);
  EXPECT_NEAR(m.force[2], 400.0 * depth, 1e-6);
}

TEST(SimRobot, GraspEffortFollowsTheSqueeze) {
  SimRobotConfig c = free_space();
  c.grasp_object.enabled = true;
  c.grasp_object.position = {0.0, 0.0, 0.0};
  c.grasp_object.stiffness_nm_per_rad = 0.3;
  c.jaw_servo_stiffness = 0.6;
  SimRobot robot(c);
  const double jc = robot.jaw_contact_angle();
  EXPECT_NEAR(jc, 2.0 * std::asin(c.grasp_object.width_m / (2.0 * c.grasp_object.jaw_length_m)),
              1e-12);
  RobotCommand cmd;
  RobotMeasurement m;
  auto settle = [&](double jaw_cmd) {
    cmd.jaw = jaw_cmd;
    for (int i = 0; i < 3000; ++i) robot.update(kDt, &cmd, m);
  };
  settle(jc + 0.2);
  EXPECT_FALSE(m.grasping);
  EXPECT_EQ(m.jaw_effort, 0.0) << "open jaws squeeze nothing";
  double prev_effort = 0.0, prev_squeeze = 0.0;
  for (double cmd_jaw : {jc - 0.1, jc - 0.2, jc - 0.3}) {
    settle(cmd_jaw);
    ASSERT_TRUE(m.grasping);
    const double squeeze = jc - m.jaw;
    // The jaw settles where the servo and the object balance.
    EXPECT_NEAR(0.6 * (m.jaw - cmd_jaw), 0.3 * squeeze, 1e-6);
    EXPECT_NEAR(m.jaw_effort, 0.3 * squeeze, 1e-6);
    if (prev_squeeze > 0.0) {
      EXPECT_NEAR((m.jaw_effort - prev_effort) / (squeeze - prev_squeeze), 0.3, 1e-4);
    }
    prev_effort = m.jaw_effort;
    prev_squeeze = squeeze;
  }
  // Away from the object, the same command squeezes nothing.
  cmd.position = {0.05, 0.0, 0.0};
  for (int i = 0; i < 3000; ++i) robot.update(kDt, &cmd, m);
  EXPECT_FALSE(m.grasping);
  EXPECT_EQ(m.jaw_effort, 0.0);
}

TEST(SimRobot, ConfigErrorsNameTheField) {
  auto expect_field = [](SimRobotConfig c, const std::string& field) {
    try {
      SimRobot robot(c);
      ADD_FAILURE() << "no error for " << field;
    } catch (const common::ConfigError& e) {
      EXPECT_EQ(e.field(), field) << e.what();
    }
  };
  SimRobotConfig c = SimRobotConfig::with_default_scene();
  c.tissues[1].kinetic_friction = 0.9;
  expect_field(c, "sim.tissues[1].kinetic_friction");
  c = SimRobotConfig::with_default_scene();
  c.bandwidth_hz = 0.0;
  expect_field(c, "sim.bandwidth_hz");
  c = SimRobotConfig::with_default_scene();
  c.tissues[0].normal = {0.0, 0.0, 0.0};
  expect_field(c, "sim.tissues[0].normal");
}

TEST(RobotNodeConfig, ShippedFileParsesAndErrorsNameTheField) {
  const auto cfg =
      remote::RobotNodeConfig::load(std::string(CDHD_SOURCE_DIR) + "/deploy/remote/robot_sim.yaml");
  EXPECT_EQ(cfg.robot, "psm1");
  EXPECT_EQ(cfg.sim.tissues.size(), 2u);
  try {
    (void)remote::RobotNodeConfig::parse("sim:\n  bandwidth_hz: 500\n", "t.yaml");
    ADD_FAILURE() << "no error";
  } catch (const common::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("sim.bandwidth_hz"), std::string::npos) << e.what();
  }
  try {
    (void)remote::RobotNodeConfig::parse(
        "sim:\n  tissues:\n    - shape: plane\n      static_friction: 0.1\n      "
        "kinetic_friction: 0.2\n",
        "t.yaml");
    ADD_FAILURE() << "no error";
  } catch (const common::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("sim.tissues[0].kinetic_friction"), std::string::npos)
        << e.what();
  }
}

TEST(SimRobot, UpdateDoesNotAllocate) {
  SimRobot robot(SimRobotConfig::with_default_scene());
  RobotCommand cmd;
  cmd.position = {0.0, -0.006, -0.05};  // at the grasp object, then into the plane
  cmd.jaw = 0.1;
  RobotMeasurement m;
  for (int i = 0; i < 10; ++i) robot.update(kDt, &cmd, m);
  std::size_t allocations = 0;
  {
    AllocationTrap trap;
    for (int i = 0; i < 2000; ++i) {
      cmd.position[2] = -0.05 - 0.02 * (i / 2000.0);
      robot.update(kDt, i % 100 == 99 ? nullptr : &cmd, m);
    }
    allocations = trap.count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_TRUE(m.in_contact);
}

// The shipped scene is what docs/remote.md says: free at the start, the plane 5 mm below, the
// sphere 6 mm along +x, the grasp object 6 mm along -y.
TEST(SimRobot, ShippedSceneIsWithinReachOfTheDefaultMapping) {
  const auto cfg =
      remote::RobotNodeConfig::load(std::string(CDHD_SOURCE_DIR) + "/deploy/remote/robot_sim.yaml");
  auto settle_at = [&](const msg::Vec3& p, double jaw) {
    SimRobot robot(cfg.sim);
    RobotCommand cmd;
    cmd.position = p;
    cmd.jaw = jaw;
    RobotMeasurement m;
    for (int i = 0; i < 3000; ++i) robot.update(kDt, &cmd, m);
    return m;
  };
  const msg::Vec3 start = cfg.sim.initial_position;
  RobotMeasurement m = settle_at(start, 0.5);
  EXPECT_FALSE(m.in_contact);
  EXPECT_FALSE(m.grasping);
  m = settle_at({start[0], start[1], start[2] - 0.007}, 0.5);  // 2 mm into the plane
  EXPECT_TRUE(m.in_contact);
  EXPECT_NEAR(m.force[2], cfg.sim.tissues[0].stiffness * 0.002, 1e-3);
  m = settle_at({start[0] + 0.008, start[1], start[2]}, 0.5);  // 2 mm into the sphere
  EXPECT_TRUE(m.in_contact);
  EXPECT_LT(m.force[0], -0.5) << "pushed back along -x";
  m = settle_at({start[0], start[1] - 0.006, start[2]}, 0.1);  // jaws closed on the object
  EXPECT_TRUE(m.grasping);
  EXPECT_GT(m.jaw_effort, 0.0);
  // At the default scale 0.5, 20 mm of master motion reaches each of them.
  EXPECT_LE(0.007 / remote::MapperConfig{}.translation_scale, 0.02);
}

}  // namespace
}  // namespace cdhd::test
