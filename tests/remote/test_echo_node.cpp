// The echo force source: its wrench law (against the spring-damper formula and its
// invariants) and its answers over DDS.
#include <gtest/gtest.h>

#include <cdhd/common/errors.hpp>
#include <cdhd/common/topics.hpp>
#include <cdhd/remote/echo_node.hpp>
#include <cmath>
#include <limits>

#include "dds_test_support.hpp"

namespace cdhd::test {
namespace {

namespace msg = common::msg;
namespace topics = common::topics;
using remote::EchoConfig;
using namespace std::chrono_literals;

double norm(const msg::Vec3& v) {
  return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

TEST(EchoNode, SpringDamperPullsTowardsTheAnchor) {
  EchoConfig c;
  c.anchor = {0.01, -0.02, 0.03};
  c.stiffness = 200.0;
  c.damping = 5.0;
  c.force_offset = {0.0, 0.0, 1.0};
  c.torque = {0.1, 0.2, 0.3};
  c.grasp_moment = 0.05;
  c.max_force = 1e9;
  c.source_id = 3;
  msg::PoseGrasp pose;
  pose.header = {999, 17};
  pose.position = {0.05, 0.0, -0.01};
  pose.linear_velocity = {0.1, -0.2, 0.0};
  msg::ForceCommand f;
  remote::echo_wrench(c, pose, f);
  for (std::size_t i = 0; i < 3; ++i) {
    const double expected = c.force_offset[i] - c.stiffness * (pose.position[i] - c.anchor[i]) -
                            c.damping * pose.linear_velocity[i];
    EXPECT_NEAR(f.force[i], expected, 1e-12) << i;
  }
  EXPECT_EQ(f.source_id, 3u);
  EXPECT_EQ(f.pose_seq, 17u);
  EXPECT_EQ(f.pose_stamp_ns, 999u);
  EXPECT_EQ(f.torque, c.torque);
  EXPECT_EQ(f.grasp_moment, c.grasp_moment);
  // The spring does negative work on a displacement away from the anchor.
  c.damping = 0.0;
  c.force_offset = {};
  remote::echo_wrench(c, pose, f);
  double dot = 0.0;
  for (std::size_t i = 0; i < 3; ++i) dot += f.force[i] * (pose.position[i] - c.anchor[i]);
  EXPECT_LT(dot, 0.0);
}

TEST(EchoNode, ForceIsSaturatedInNormKeepingItsDirection) {
  EchoConfig c;
  c.stiffness = 1000.0;
  c.max_force = 2.0;
  msg::PoseGrasp pose;
  pose.position = {0.1, 0.2, -0.2};  // 300 N unsaturated
  msg::ForceCommand f;
  remote::echo_wrench(c, pose, f);
  EXPECT_NEAR(norm(f.force), 2.0, 1e-12);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_NEAR(f.force[i] / 2.0, -pose.position[i] / norm(pose.position), 1e-12);
  }
  pose.position[1] = std::numeric_limits<double>::quiet_NaN();
  remote::echo_wrench(c, pose, f);
  EXPECT_EQ(f.force, (msg::Vec3{0.0, 0.0, 0.0})) << "a non-finite pose gets no force";
}

TEST(EchoNode, ConfigErrorsNameTheField) {
  auto expect_error = [](EchoConfig c, const char* field) {
    try {
      c.validate();
      ADD_FAILURE() << "no error for " << field;
    } catch (const common::ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  EchoConfig c;
  EXPECT_NO_THROW(c.validate());
  c.stiffness = -1.0;
  expect_error(c, "stiffness");
  c = {};
  c.max_force = 0.0;
  expect_error(c, "max_force");
  c = {};
  c.anchor[2] = std::numeric_limits<double>::infinity();
  expect_error(c, "anchor");
  c = {};
  c.device.clear();
  expect_error(c, "device");
}

TEST(EchoNode, AnswersEveryPoseWithItsSeqOverDds) {
  EchoConfig c;
  c.device = unique_prefix();
  c.source_id = 5;
  c.stiffness = 100.0;
  common::Participant echo_side(loopback_options("echo"));
  remote::EchoNode node(echo_side, c);
  common::Participant master_side(loopback_options("echo-master"));
  common::Writer<cdhd::PoseGrasp> poses(master_side,
                                        topics::topic_name(c.device, topics::kMeasuredCp),
                                        topics::kMeasuredCp.writer_profile);
  common::Reader<cdhd::ForceCommand> forces(
      master_side, topics::topic_name(c.device, topics::kServoCf), topics::kServoCf.reader_profile);
  ASSERT_TRUE(node.wait_for_peer(5s));
  ASSERT_TRUE(poses.wait_for_matched(1, 5s));
  ASSERT_TRUE(forces.wait_for_matched(1, 5s));
  msg::PoseGrasp pose;
  pose.device_id = msg::device_id_for(c.device);  // the device the echo serves
  msg::ForceCommand got;
  for (int i = 1; i <= 20; ++i) {
    pose.position = {0.001 * i, 0.0, 0.0};
    ASSERT_TRUE(poses.write(pose));
    ASSERT_TRUE(eventually([&] {
      const int slot = forces.find_slot(5);
      return slot >= 0 && forces.read(static_cast<std::size_t>(slot), got) &&
             got.pose_seq == static_cast<std::uint64_t>(i);
    })) << "answer to pose "
        << i;
    EXPECT_NEAR(got.force[0], -100.0 * 0.001 * i, 1e-12);
    EXPECT_GT(got.header.stamp_ns, 0u);
    EXPECT_GE(got.header.stamp_ns, got.pose_stamp_ns) << "answer stamped after the pose";
  }
  EXPECT_EQ(node.stats().poses, 20u);
  EXPECT_EQ(node.stats().answered, 20u);
  EXPECT_EQ(node.stats().failed, 0u);
  // A pose of another device id on the same topic (a second master) is not answered.
  pose.device_id = msg::device_id_for(c.device) + 1;
  ASSERT_TRUE(poses.write(pose));
  ASSERT_TRUE(eventually([&] { return node.stats().foreign_poses == 1; }));
  std::this_thread::sleep_for(50ms);
  EXPECT_EQ(node.stats().answered, 20u);
}

}  // namespace
}  // namespace cdhd::test
