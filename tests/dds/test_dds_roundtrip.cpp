// Typed round trips over real Fast DDS participants on loopback.
#include <gtest/gtest.h>

#include <atomic>
#include <cdhd/common/topics.hpp>
#include <cmath>
#include <thread>

#include "dds_test_support.hpp"

namespace cdhd::test {
namespace {

using common::Participant;
using common::Reader;
using common::Writer;
namespace msg = common::msg;
namespace topics = common::topics;

msg::PoseGrasp distinct_pose(double base) {
  msg::PoseGrasp p;
  p.device_id = 3;
  p.position = {base + 0.1, base + 0.2, base + 0.3};
  const double n = std::sqrt(1.0 + 0.04 + 0.09 + 0.16);
  p.orientation = {1.0 / n, 0.2 / n, 0.3 / n, 0.4 / n};
  p.linear_velocity = {base + 1.1, base + 1.2, base + 1.3};
  p.angular_velocity = {base + 2.1, base + 2.2, base + 2.3};
  p.grasp = base + 0.5;
  p.grasp_rate = base - 0.5;
  p.buttons = msg::kButtonClutch | msg::kButtonPresence;
  return p;
}

TEST(DdsRoundTrip, PoseArrivesFieldForFieldWithSeqAndStamp) {
  Link<cdhd::PoseGrasp> link(topics::kMeasuredCp);
  ASSERT_TRUE(link.matched());
  auto [writer, reader] = std::tie(link.writer, link.reader);

  const msg::PoseGrasp sent = distinct_pose(7.0);
  const std::uint64_t before = common::wire_clock_ns();
  ASSERT_TRUE(writer.write(sent));
  msg::PoseGrasp got;
  ASSERT_TRUE(eventually([&] { return reader.read(got); }));
  EXPECT_EQ(got.header.seq, 1u);
  EXPECT_GE(got.header.stamp_ns, before);
  EXPECT_LE(got.header.stamp_ns, common::wire_clock_ns());
  EXPECT_EQ(got.device_id, sent.device_id);
  EXPECT_EQ(got.position, sent.position);
  EXPECT_EQ(got.orientation, sent.orientation);
  EXPECT_EQ(got.linear_velocity, sent.linear_velocity);
  EXPECT_EQ(got.angular_velocity, sent.angular_velocity);
  EXPECT_EQ(got.grasp, sent.grasp);
  EXPECT_EQ(got.grasp_rate, sent.grasp_rate);
  EXPECT_EQ(got.buttons, sent.buttons);
  EXPECT_FALSE(reader.read(got)) << "a value is read once";
  EXPECT_EQ(writer.stats().sent, 1u);
  EXPECT_EQ(reader.stats().received, 1u);
}

TEST(DdsRoundTrip, PoseOverTheUdpOnlyProfile) {
  Link<cdhd::PoseGrasp> link(topics::kMeasuredCp, {}, {}, true);
  ASSERT_TRUE(link.matched());
  auto [writer, reader] = std::tie(link.writer, link.reader);
  const msg::PoseGrasp sent = distinct_pose(-3.0);
  ASSERT_TRUE(writer.write(sent));
  msg::PoseGrasp got;
  ASSERT_TRUE(eventually([&] { return reader.read(got); }));
  EXPECT_EQ(got.position, sent.position);
  EXPECT_EQ(got.buttons, sent.buttons);
}

TEST(DdsRoundTrip, ForceCommandArrivesInTheSlotOfItsSource) {
  Link<cdhd::ForceCommand> link(topics::kServoCf);
  ASSERT_TRUE(link.matched());
  auto [writer, reader] = std::tie(link.writer, link.reader);
  msg::ForceCommand cmd;
  cmd.source_id = 42;
  cmd.pose_seq = 1234;
  cmd.pose_stamp_ns = 5678;
  cmd.origin_stamp_ns = 4321;
  cmd.force = {1.5, -2.5, 3.5};
  cmd.torque = {0.25, -0.125, 0.0625};
  cmd.grasp_moment = -0.03125;
  ASSERT_TRUE(writer.write(cmd));
  ASSERT_TRUE(eventually([&] { return reader.find_slot(42) >= 0; }));
  const auto slot = static_cast<std::size_t>(reader.find_slot(42));
  msg::ForceCommand got;
  ASSERT_TRUE(reader.read(slot, got));
  EXPECT_EQ(got.source_id, 42u);
  EXPECT_EQ(got.header.seq, 1u);
  EXPECT_EQ(got.pose_seq, 1234u);
  EXPECT_EQ(got.pose_stamp_ns, 5678u);
  EXPECT_EQ(got.origin_stamp_ns, 4321u);
  EXPECT_EQ(got.force, cmd.force);
  EXPECT_EQ(got.torque, cmd.torque);
  EXPECT_EQ(got.grasp_moment, cmd.grasp_moment);
  EXPECT_EQ(reader.slot_status(slot).source_id, 42u);
  EXPECT_FALSE(reader.read(reader.slot_count(), got)) << "out-of-range slot";
}

TEST(DdsRoundTrip, StatusIsReliableAcrossABurst) {
  std::atomic<std::uint64_t> seq_sum{0};
  common::ReaderOptions<cdhd::DeviceStatus> ropt;
  ropt.on_sample = [&](const msg::DeviceStatus& s, std::size_t) {
    seq_sum.fetch_add(s.header.seq);
  };
  Link<cdhd::DeviceStatus> link(topics::kStatus, {}, ropt);
  ASSERT_TRUE(link.matched());
  auto [writer, reader] = std::tie(link.writer, link.reader);
  msg::DeviceStatus st;
  for (std::size_t i = 0; i < msg::kAllCables; ++i) st.tensions[i] = 10.0 + static_cast<double>(i);
  constexpr std::uint64_t kCount = 50;
  for (std::uint64_t i = 0; i < kCount; ++i) {
    ASSERT_TRUE(writer.write(st));
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ASSERT_TRUE(eventually([&] { return reader.stats().received == kCount; }));
  EXPECT_EQ(seq_sum.load(), kCount * (kCount + 1) / 2) << "every status once";
  EXPECT_EQ(reader.stats().lost, 0u);
  msg::DeviceStatus got;
  ASSERT_TRUE(reader.read(got));
  EXPECT_EQ(got.tensions, st.tensions);
}

TEST(DdsRoundTrip, LateJoinerGetsTheCurrentOperatingState) {
  const std::string name = topics::topic_name(unique_prefix(), topics::kOperatingState);
  Participant a(loopback_options("state-writer"));
  Writer<cdhd::OperatingState> writer(a, name, topics::kOperatingState.writer_profile);
  msg::OperatingState st;
  st.state = msg::OperatingStateKind::kEnabled;
  ASSERT_TRUE(writer.write(st));
  st.state = msg::OperatingStateKind::kFault;
  st.homed = true;
  st.set_reason("encoder jump on cable 3");
  ASSERT_TRUE(writer.write(st));
  // The reader appears after both writes: transient local, keep last 1 -> the FAULT only.
  Participant b(loopback_options("state-reader"));
  Reader<cdhd::OperatingState> reader(b, name, topics::kOperatingState.reader_profile);
  msg::OperatingState got;
  ASSERT_TRUE(eventually([&] { return reader.read(got); }, std::chrono::seconds(5)));
  EXPECT_EQ(got.state, msg::OperatingStateKind::kFault);
  EXPECT_TRUE(got.homed);
  EXPECT_EQ(got.reason_view(), "encoder jump on cable 3");
  EXPECT_EQ(got.header.seq, 2u);
  EXPECT_EQ(reader.stats().received, 1u);
}

TEST(DdsRoundTrip, NodeStatusArrivesFieldForField) {
  Link<cdhd::NodeStatus> link(topics::kNodeStatus);
  ASSERT_TRUE(link.matched());
  msg::NodeStatus st;
  st.node_id = 7;
  st.kind = msg::NodeKind::kMapper;
  st.state = msg::NodeState::kHolding;
  st.flags = msg::kNodeClutched | msg::kNodePeerLost;
  st.cycles = 11;
  st.overruns = 12;
  st.received = 13;
  st.lost = 14;
  st.rejected = 15;
  st.deadline_missed = 16;
  st.round_trip_p50_us = 17.5;
  st.round_trip_p99_us = 18.5;
  st.force = {0.1, -0.2, 0.3};
  st.grasp_moment = -0.04;
  st.set_reason(std::string(200, 'r'));  // truncated to the bound, never past it
  ASSERT_TRUE(link.writer.write(st));
  msg::NodeStatus got;
  ASSERT_TRUE(eventually([&] { return link.reader.read(got); }));
  EXPECT_EQ(got.node_id, 7u);
  EXPECT_EQ(got.kind, msg::NodeKind::kMapper);
  EXPECT_EQ(got.state, msg::NodeState::kHolding);
  EXPECT_EQ(got.flags, st.flags);
  EXPECT_EQ(got.cycles, 11u);
  EXPECT_EQ(got.overruns, 12u);
  EXPECT_EQ(got.received, 13u);
  EXPECT_EQ(got.lost, 14u);
  EXPECT_EQ(got.rejected, 15u);
  EXPECT_EQ(got.deadline_missed, 16u);
  EXPECT_EQ(got.round_trip_p50_us, 17.5);
  EXPECT_EQ(got.round_trip_p99_us, 18.5);
  EXPECT_EQ(got.force, st.force);
  EXPECT_EQ(got.grasp_moment, -0.04);
  EXPECT_EQ(got.reason_view(), std::string(msg::kReasonLength, 'r'));
  EXPECT_EQ(msg::to_string(got.state), "HOLDING");
  EXPECT_EQ(msg::to_string(got.kind), "mapper");
}

}  // namespace
}  // namespace cdhd::test
