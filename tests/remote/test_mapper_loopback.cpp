// Mapper + simulated robot over real Fast DDS loopback participants, with a plain test writer
// of the master's PoseGrasp: the robot follows the scaled pose, touching the tissue brings a
// force back on servo_cf with the mapper's source id, answering the master's poses; the
// nodes' cycles allocate nothing.
#include <gtest/gtest.h>

#include <atomic>
#include <cdhd/common/clock.hpp>
#include <cdhd/common/loop_thread.hpp>
#include <cdhd/common/topics.hpp>
#include <cdhd/remote/mapper_node.hpp>
#include <cdhd/remote/robot_sim_node.hpp>
#include <thread>

#include "alloc_trap.hpp"
#include "dds_test_support.hpp"

namespace cdhd::test {
namespace {

namespace msg = common::msg;
namespace topics = common::topics;
using namespace std::chrono_literals;

common::RealtimeOptions plain_thread() {
  common::RealtimeOptions o;
  o.priority = 0;
  o.lock_memory = false;
  o.spin_us = 0;
  return o;
}

/// The robot sim of these tests: a plane 1 cm below the tool, no graspable object.
remote::RobotNodeConfig robot_config(const std::string& robot) {
  remote::RobotNodeConfig c;
  c.robot = robot;
  c.command_hold_s = 0.5;  // generous: the machine may be loaded
  c.realtime = plain_thread();
  c.sim = remote::SimRobotConfig{};
  c.sim.initial_position = {0.0, 0.0, -0.05};
  c.sim.grasp_object.enabled = false;
  remote::TissueConfig plane;
  plane.point = {0.0, 0.0, -0.06};
  plane.normal = {0.0, 0.0, 1.0};
  plane.stiffness = 200.0;
  c.sim.tissues = {plane};
  return c;
}

remote::MapperNodeConfig mapper_config(const std::string& dev, const std::string& robot,
                                       const std::string& name) {
  remote::MapperNodeConfig c;
  c.device = dev;
  c.robot = robot;
  c.name = name;
  c.realtime = plain_thread();
  c.mapping.translation_scale = 0.5;
  c.mapping.master_hold_s = 0.5;
  c.mapping.robot_hold_s = 0.5;
  c.mapping.fade_s = 0.05;
  return c;
}

/// The master's side: writes a PoseGrasp every millisecond from its own thread.
struct FakeMaster {
  FakeMaster(common::Participant& p, const std::string& dev)
      : writer(p, topics::topic_name(dev, topics::kMeasuredCp), topics::kMeasuredCp.writer_profile),
        device_id(msg::device_id_for(dev)) {}
  ~FakeMaster() { stop(); }
  void start() {
    thread = std::thread([this] {
      msg::PoseGrasp pose;
      pose.device_id = device_id;
      while (!done.load()) {
        pose.header = {};
        pose.position = {x.load(), 0.0, z.load()};
        pose.buttons = msg::kButtonPresence;
        (void)writer.write(pose);
        std::this_thread::sleep_for(1ms);
      }
    });
  }
  void stop() {
    done = true;
    if (thread.joinable()) thread.join();
  }
  common::Writer<cdhd::PoseGrasp> writer;
  std::uint32_t device_id;
  std::atomic<double> x{0.0}, z{0.0};
  std::atomic<bool> done{false};
  std::thread thread;
};

TEST(MapperRobotLoopback, RobotFollowsTheScaledPoseAndTheForceComesBack) {
  const std::string dev = unique_prefix();
  const std::string robot = unique_prefix();
  const std::string name = unique_prefix();
  common::Participant pm(loopback_options(dev + "-master"));
  common::Participant pmap(loopback_options(dev + "-mapper"));
  common::Participant prob(loopback_options(dev + "-robot"));

  const remote::RobotNodeConfig rc = robot_config(robot);
  remote::RobotNode robot_node(prob, rc, remote::make_robot_backend(rc));
  remote::MapperNode mapper_node(pmap, mapper_config(dev, robot, name));
  FakeMaster master(pm, dev);
  common::Reader<cdhd::ForceCommand> forces(pm, topics::topic_name(dev, topics::kServoCf),
                                            topics::kServoCf.reader_profile);
  common::Reader<cdhd::RobotPose> robot_pose(pm,
                                             topics::topic_name(robot, topics::kRobotMeasuredCp),
                                             topics::kRobotMeasuredCp.reader_profile);
  common::Reader<cdhd::NodeStatus> status(pm, topics::topic_name(name, topics::kNodeStatus),
                                          topics::kNodeStatus.reader_profile);

  common::LoopThread robot_loop(robot_node, rc.rate_hz, rc.realtime);
  common::LoopThread mapper_loop(mapper_node, 1000.0, plain_thread());
  robot_loop.start();
  mapper_loop.start();
  ASSERT_TRUE(mapper_node.wait_for_peers(10s)) << "discovery";
  ASSERT_TRUE(robot_node.wait_for_peers(10s));
  ASSERT_TRUE(master.writer.wait_for_matched(1, 10s));
  master.start();
  ASSERT_TRUE(eventually([&] { return mapper_node.stats().state == msg::NodeState::kActive; }, 20s))
      << "following: mapper " << msg::to_string(mapper_node.stats().state);

  // 1. The master moves 4 cm along x: the robot moves 2 cm (scale 0.5), nothing else.
  master.x = 0.04;
  msg::RobotPose rp;
  const bool followed = eventually(
      [&] {
        (void)robot_pose.read(rp);
        return std::abs(rp.position[0] - 0.02) < 5e-4 && std::abs(rp.position[2] + 0.05) < 5e-4;
      },
      20s);
  EXPECT_TRUE(followed) << "robot at " << rp.position[0] << ", " << rp.position[1] << ", "
                        << rp.position[2] << "; mapper state "
                        << msg::to_string(mapper_node.stats().state);
  EXPECT_NEAR(rp.position[1], 0.0, 1e-6);

  // 2. The master goes 4 cm down: the tool goes 2 cm down, 1 cm into the plane (200 N/m):
  //    2 N up on the tool, back to the master as +z on servo_cf, source id 2.
  master.z = -0.04;
  msg::ForceCommand f;
  bool force_back = eventually(
      [&] {
        const int slot = forces.find_slot(2);
        if (slot < 0) return false;
        (void)forces.read(static_cast<std::size_t>(slot), f);
        return std::abs(f.force[2] - 2.0) < 0.1;
      },
      20s);
  EXPECT_TRUE(force_back) << "servo_cf force z " << f.force[2];
  EXPECT_EQ(f.source_id, 2u);
  EXPECT_GT(f.pose_seq, 0u) << "answers a master pose";
  EXPECT_LE(f.pose_seq, master.writer.last_seq());
  EXPECT_GT(f.pose_stamp_ns, 0u);
  // End to end through the robot: the robot state names the servo_cp it applied, the answer
  // the master pose behind that servo_cp (no newer than the pose it answers).
  EXPECT_GT(f.origin_stamp_ns, 0u) << "the robot chain names its origin pose";
  EXPECT_LE(f.origin_stamp_ns, f.pose_stamp_ns);
  ASSERT_TRUE(robot_pose.read(rp) || rp.header.seq > 0);
  EXPECT_GT(rp.command_seq, 0u);
  EXPECT_LE(rp.command_seq, mapper_node.stats().commands);  // posted or written on receipt
  EXPECT_GT(rp.command_stamp_ns, 0u);
  EXPECT_LE(rp.command_stamp_ns, rp.header.stamp_ns) << "applied before it was measured";
  EXPECT_NEAR(f.force[0], 0.0, 0.05);
  EXPECT_NEAR(f.force[1], 0.0, 0.05);
  EXPECT_EQ(forces.find_slot(1), -1) << "only the mapper's key";

  msg::NodeStatus st;
  const bool active =
      eventually([&] { return status.read(st) && st.state == msg::NodeState::kActive; }, 10s);
  EXPECT_TRUE(active);
  EXPECT_EQ(st.kind, msg::NodeKind::kMapper);
  EXPECT_TRUE(st.flags & msg::kNodeFollowing);
  EXPECT_GT(st.received, 0u);
  EXPECT_TRUE(robot_node.stats().flags & msg::kNodeInContact);

  // 3. The robot stops: the mapper holds and says so; the force fades out.
  robot_loop.request_stop();
  robot_loop.join();
  const bool holding =
      eventually([&] { return mapper_node.stats().state == msg::NodeState::kHolding; }, 10s);
  EXPECT_TRUE(holding);
  EXPECT_TRUE(mapper_node.stats().flags & msg::kNodePeerLost);
  const bool faded = eventually(
      [&] {
        const int slot = forces.find_slot(2);
        return slot >= 0 && forces.read(static_cast<std::size_t>(slot), f) &&
               std::abs(f.force[2]) < 1e-9;
      },
      10s);
  EXPECT_TRUE(faded) << "force " << f.force[2];

  master.stop();
  mapper_loop.request_stop();
  mapper_loop.join();
  EXPECT_GE(mapper_node.stats().robot_losses, 1u);
  // answer_on_receipt and wake_on_pose (the defaults): the master's poses and the robot's
  // wrenches started cycles at once, on the receiving DDS thread or by waking the loop.
  const common::LoopThreadStats& t = mapper_loop.stats();
  EXPECT_GT(t.here + t.woken, 0u);
  EXPECT_LE(t.here + t.woken, mapper_node.stats().cycles);
}

// robot_answer_wait_s: by default a pose's servo_cf waits for the robot state answering the
// servo_cp sent for that pose, so some answers carry their own pose as origin
// (origin_stamp_ns == pose_stamp_ns); with 0 the answer goes out in the pose's own cycle,
// before the robot can have answered it, so none can. No origin is ever newer than the pose.
TEST(MapperRobotLoopback, AnswersWaitForTheRobotStateOfTheirPose) {
  for (const double wait_s : {0.001, 0.0}) {
    const std::string dev = unique_prefix();
    const std::string robot = unique_prefix();
    common::Participant pm(loopback_options(dev + "-master"));
    common::Participant pmap(loopback_options(dev + "-mapper"));
    common::Participant prob(loopback_options(dev + "-robot"));
    const remote::RobotNodeConfig rc = robot_config(robot);
    remote::RobotNode robot_node(prob, rc, remote::make_robot_backend(rc));
    remote::MapperNodeConfig mc = mapper_config(dev, robot, unique_prefix());
    mc.robot_answer_wait_s = wait_s;
    remote::MapperNode mapper_node(pmap, mc);
    FakeMaster master(pm, dev);
    std::atomic<std::uint64_t> answers{0}, own_origin{0}, newer_origin{0};
    common::ReaderOptions<cdhd::ForceCommand> fopt;
    fopt.on_sample = [&](const msg::ForceCommand& f, std::size_t) {
      if (f.origin_stamp_ns == 0) return;  // the robot chain not yet known
      answers.fetch_add(1);
      if (f.origin_stamp_ns == f.pose_stamp_ns) own_origin.fetch_add(1);
      if (f.origin_stamp_ns > f.pose_stamp_ns) newer_origin.fetch_add(1);
    };
    common::Reader<cdhd::ForceCommand> forces(pm, topics::topic_name(dev, topics::kServoCf),
                                              topics::kServoCf.reader_profile, std::move(fopt));
    common::LoopThread robot_loop(robot_node, rc.rate_hz, rc.realtime);
    common::LoopThread mapper_loop(mapper_node, 1000.0, plain_thread());
    robot_loop.start();
    mapper_loop.start();
    ASSERT_TRUE(mapper_node.wait_for_peers(10s)) << "discovery";
    ASSERT_TRUE(robot_node.wait_for_peers(10s));
    ASSERT_TRUE(master.writer.wait_for_matched(1, 10s));
    ASSERT_TRUE(forces.wait_for_matched(1, 10s));
    master.start();
    if (wait_s > 0.0) {
      EXPECT_TRUE(eventually([&] { return own_origin.load() >= 1; }, 20s))
          << answers.load() << " answers, none waited for its own robot state";
    } else {
      EXPECT_TRUE(eventually([&] { return answers.load() >= 200; }, 20s));
      EXPECT_EQ(own_origin.load(), 0u) << "an answer in the pose's own cycle named the pose";
    }
    master.stop();
    mapper_loop.request_stop();
    mapper_loop.join();
    robot_loop.request_stop();
    robot_loop.join();
    EXPECT_EQ(newer_origin.load(), 0u);
    EXPECT_GE(mapper_loop.stats().here, 1u) << "answer_on_receipt (the default) ran no cycle";
    EXPECT_GE(robot_loop.stats().here, 1u) << "step_on_command (the default) ran no cycle";
  }
}

// The cycles of both nodes, with samples flowing, allocate nothing.
TEST(MapperRobotLoopback, NodeCyclesDoNotAllocate) {
  const std::string dev = unique_prefix();
  const std::string robot = unique_prefix();
  common::Participant pm(loopback_options(dev + "-master"));
  common::Participant pmap(loopback_options(dev + "-mapper"));
  common::Participant prob(loopback_options(dev + "-robot"));
  const remote::RobotNodeConfig rc = robot_config(robot);
  remote::RobotNode robot_node(prob, rc, remote::make_robot_backend(rc));
  remote::MapperNode mapper_node(pmap, mapper_config(dev, robot, unique_prefix()));
  FakeMaster master(pm, dev);
  common::Reader<cdhd::ForceCommand> forces(pm, topics::topic_name(dev, topics::kServoCf),
                                            topics::kServoCf.reader_profile);
  ASSERT_TRUE(mapper_node.wait_for_peers(10s));
  master.start();
  const msg::LoopTiming timing{};
  auto run = [&](int n) {
    for (int i = 0; i < n; ++i) {
      robot_node.cycle(common::monotonic_ns(), timing);
      mapper_node.cycle(common::monotonic_ns(), timing);
      std::this_thread::sleep_for(500us);
    }
  };
  ASSERT_TRUE(eventually(
      [&] {
        run(10);
        return mapper_node.stats().state == msg::NodeState::kActive;
      },
      20s));
  master.z = -0.04;  // into the plane: the contact path too
  // Warm up until the robot is in contact and the mapper answers.
  const bool warm = eventually(
      [&] {
        run(10);
        return mapper_node.stats().state == msg::NodeState::kActive &&
               (robot_node.stats().flags & msg::kNodeInContact) != 0 &&
               mapper_node.stats().answers > 0;
      },
      20s);
  ASSERT_TRUE(warm) << "mapper " << msg::to_string(mapper_node.stats().state);
  const auto answers = mapper_node.stats().answers;
  const auto commands = robot_node.stats().commands;
  std::size_t allocations = 0;
  {
    AllocationTrap trap;
    run(300);
    allocations = trap.count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_GT(mapper_node.stats().answers, answers) << "the trapped cycles did answer poses";
  EXPECT_GT(robot_node.stats().commands, commands) << "and applied commands";

  // The mapper stops: the robot holds where it is once servo_cp is silent beyond its hold.
  const bool holding = eventually(
      [&] {
        for (int i = 0; i < 10; ++i) {
          robot_node.cycle(common::monotonic_ns(), timing);
          std::this_thread::sleep_for(1ms);
        }
        return robot_node.stats().state == msg::NodeState::kHolding;
      },
      20s);
  EXPECT_TRUE(holding);
  EXPECT_TRUE(robot_node.stats().flags & msg::kNodePeerLost);
  EXPECT_EQ(robot_node.stats().command_losses, 1u);
  const msg::Vec3 p0 = robot_node.last_measurement().position;
  for (int i = 0; i < 100; ++i) robot_node.cycle(common::monotonic_ns(), timing);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(robot_node.last_measurement().position[k], p0[k], 1e-4) << "held still";
  }
  master.stop();
}

}  // namespace
}  // namespace cdhd::test
