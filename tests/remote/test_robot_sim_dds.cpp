// The simulated robot's node over real Fast DDS loopback participants: a servo_cp with a
// non-finite position, orientation or jaw (or an orientation far from unit norm) is
// rejected and counted, in the node's stats and in <robot>/status, and the robot neither
// applies it nor moves: its state and what it publishes on measured_cp stay finite and where
// the last valid servo_cp put it.
#include <gtest/gtest.h>

#include <cdhd/common/clock.hpp>
#include <cdhd/common/topics.hpp>
#include <cdhd/remote/robot_sim_node.hpp>
#include <cmath>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include "dds_test_support.hpp"

namespace cdhd::test {
namespace {

namespace msg = common::msg;
namespace topics = common::topics;
using namespace std::chrono_literals;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

/// Free space (no tissue, no object), a plain thread, light stream QoS (the test writes
/// servo_cp only now and then: no deadline, no liveliness to lose).
remote::RobotNodeConfig robot_config(const std::string& robot) {
  remote::RobotNodeConfig c;
  c.robot = robot;
  c.light_qos = true;
  c.command_hold_s = 1.0;
  c.realtime.priority = 0;
  c.realtime.lock_memory = false;
  c.realtime.spin_us = 0;
  c.sim = remote::SimRobotConfig{};
  c.sim.grasp_object.enabled = false;
  c.sim.tissues.clear();
  return c;
}

bool finite(const remote::RobotMeasurement& m) {
  for (double v : m.position) {
    if (!std::isfinite(v)) return false;
  }
  for (double v : m.orientation) {
    if (!std::isfinite(v)) return false;
  }
  return std::isfinite(m.jaw) && std::isfinite(m.force[0]) && std::isfinite(m.force[1]) &&
         std::isfinite(m.force[2]);
}

struct RobotUnderTest {
  explicit RobotUnderTest(const std::string& robot)
      : config(robot_config(robot)),
        commander(loopback_options(robot + "-commander")),
        host(loopback_options(robot + "-robot")),
        node(host, config, remote::make_robot_backend(config)),
        servo_cp(commander, topics::topic_name(robot, topics::kRobotServoCp),
                 topics::kLightStreamWriterProfile),
        measured_cp(commander, topics::topic_name(robot, topics::kRobotMeasuredCp),
                    topics::kLightStreamReaderProfile),
        status(commander, topics::topic_name(robot, topics::kNodeStatus),
               topics::kNodeStatus.reader_profile) {}

  void cycles(int n) {
    for (int i = 0; i < n; ++i) {
      node.cycle(common::monotonic_ns(), msg::LoopTiming{});
      std::this_thread::sleep_for(1ms);
    }
  }

  /// Writes `pose` until the node's reader has it (best-effort stream: a sample may be
  /// lost), then runs one cycle: the node reads exactly this newest sample once.
  bool deliver(const msg::RobotPose& pose) {
    const std::uint64_t before = node.command_reader_stats().received;
    for (int attempt = 0; attempt < 20; ++attempt) {
      (void)servo_cp.write(pose);
      if (eventually([&] { return node.command_reader_stats().received > before; }, 1s)) {
        cycles(1);
        return true;
      }
    }
    return false;
  }

  remote::RobotNodeConfig config;
  common::Participant commander, host;
  remote::RobotNode node;
  common::Writer<cdhd::RobotPose> servo_cp;
  common::Reader<cdhd::RobotPose> measured_cp;
  common::Reader<cdhd::NodeStatus> status;
};

TEST(RobotNodeDds, NonFiniteServoCpIsRejectedCountedAndTheRobotStaysPut) {
  RobotUnderTest t(unique_prefix());
  ASSERT_TRUE(t.servo_cp.wait_for_matched(1, 10s));
  ASSERT_TRUE(t.status.wait_for_matched(1, 10s));

  // A valid servo_cp where the tool is: applied, and the tool stays there.
  const remote::RobotMeasurement start = t.node.last_measurement();
  ASSERT_TRUE(finite(start));
  msg::RobotPose good;
  good.robot_id = msg::device_id_for(t.config.robot);
  good.position = start.position;
  good.orientation = start.orientation;
  good.jaw = start.jaw;
  ASSERT_TRUE(t.deliver(good));
  EXPECT_EQ(t.node.stats().commands, 1u);
  EXPECT_EQ(t.node.stats().rejected, 0u);
  t.cycles(20);
  const remote::RobotMeasurement held = t.node.last_measurement();
  ASSERT_TRUE(finite(held));
  for (int k = 0; k < 3; ++k) ASSERT_NEAR(held.position[k], start.position[k], 1e-9);

  // Each malformed servo_cp, one at a time: rejected and counted once, never applied.
  struct Bad {
    const char* what;
    msg::RobotPose pose;
  };
  std::vector<Bad> bad;
  auto add = [&](const char* what, auto edit) {
    msg::RobotPose p = good;
    edit(p);
    bad.push_back({what, p});
  };
  add("NaN position", [](msg::RobotPose& p) { p.position[0] = kNaN; });
  add("+Inf position", [](msg::RobotPose& p) { p.position[1] = kInf; });
  add("-Inf position", [](msg::RobotPose& p) { p.position[2] = -kInf; });
  add("NaN orientation", [](msg::RobotPose& p) { p.orientation[2] = kNaN; });
  add("Inf orientation", [](msg::RobotPose& p) { p.orientation[0] = kInf; });
  add("zero quaternion", [](msg::RobotPose& p) { p.orientation = {0.0, 0.0, 0.0, 0.0}; });
  add("NaN jaw", [](msg::RobotPose& p) { p.jaw = kNaN; });
  add("-Inf jaw", [](msg::RobotPose& p) { p.jaw = -kInf; });

  std::uint64_t rejected = 0;
  for (const Bad& b : bad) {
    SCOPED_TRACE(b.what);
    ASSERT_TRUE(t.deliver(b.pose));
    ++rejected;
    EXPECT_EQ(t.node.stats().rejected, rejected);
    EXPECT_EQ(t.node.stats().commands, 1u) << "not applied";
    t.cycles(20);
    const remote::RobotMeasurement m = t.node.last_measurement();
    ASSERT_TRUE(finite(m));
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(m.position[k], held.position[k], 1e-9) << k;
    for (int k = 0; k < 4; ++k) EXPECT_NEAR(m.orientation[k], held.orientation[k], 1e-9) << k;
    EXPECT_NEAR(m.jaw, held.jaw, 1e-9);
  }
  EXPECT_EQ(t.node.stats().foreign, 0u);

  // The count reaches <robot>/status (every 20th cycle), and measured_cp carries the pose
  // the robot holds (finite, where the valid servo_cp put it).
  msg::NodeStatus st;
  const bool counted = eventually(
      [&] {
        t.cycles(20);
        return t.status.read(st) && st.rejected == rejected;
      },
      10s);
  EXPECT_TRUE(counted) << "status rejected " << st.rejected << ", expected " << rejected;
  EXPECT_EQ(st.received, t.node.command_reader_stats().received);
  msg::RobotPose out;
  const bool published = eventually(
      [&] {
        t.cycles(5);
        return t.measured_cp.read(out);
      },
      10s);
  ASSERT_TRUE(published);
  for (int k = 0; k < 3; ++k) {
    ASSERT_TRUE(std::isfinite(out.position[k]));
    EXPECT_NEAR(out.position[k], held.position[k], 1e-9) << k;
  }
  EXPECT_TRUE(std::isfinite(out.jaw));
}

}  // namespace
}  // namespace cdhd::test
