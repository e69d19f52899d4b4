// Plain <-> wire mapping of every DDS type: each field lands in the wire field of the same
// name and comes back unchanged (distinct values per field, so a swapped field fails).
#include <gtest/gtest.h>

#include <array>
#include <cdhd/common/dds_types.hpp>

namespace cdhd::test {
namespace {

using common::WireTraits;
namespace msg = common::msg;

// Distinct, exactly representable values: 1.5, 2.5, 3.5, ...
struct Counter {
  double next = 0.5;
  double operator()() { return next += 1.0; }
};

template <std::size_t N>
void fill(std::array<double, N>& a, Counter& c) {
  for (double& x : a) x = c();
}

template <typename Wire>
typename WireTraits<Wire>::Plain round_trip(const typename WireTraits<Wire>::Plain& in,
                                            Wire& wire) {
  WireTraits<Wire>::to_wire(in, wire);
  typename WireTraits<Wire>::Plain out{};
  WireTraits<Wire>::from_wire(wire, out);
  return out;
}

TEST(DdsTypes, PoseGraspMapsEveryField) {
  Counter c;
  msg::PoseGrasp p;
  p.header = {123456789, 42};
  p.device_id = 9;
  fill(p.position, c);
  fill(p.orientation, c);
  fill(p.linear_velocity, c);
  fill(p.angular_velocity, c);
  p.grasp = c();
  p.grasp_rate = c();
  p.buttons = msg::kButtonPresence | msg::kButtonUser2;
  cdhd::PoseGrasp wire;
  const msg::PoseGrasp q = round_trip(p, wire);
  EXPECT_EQ(wire.header().seq(), 42u);
  EXPECT_EQ(wire.header().stamp_ns(), 123456789u);
  EXPECT_EQ(wire.position()[2], p.position[2]);
  EXPECT_EQ(wire.orientation()[0], p.orientation[0]);
  EXPECT_EQ(wire.angular_velocity()[1], p.angular_velocity[1]);
  EXPECT_EQ(wire.grasp_rate(), p.grasp_rate);
  EXPECT_EQ(wire.buttons(), cdhd::BUTTON_PRESENCE | cdhd::BUTTON_USER_2);
  EXPECT_EQ(q.header.seq, p.header.seq);
  EXPECT_EQ(q.header.stamp_ns, p.header.stamp_ns);
  EXPECT_EQ(q.device_id, p.device_id);
  EXPECT_EQ(q.position, p.position);
  EXPECT_EQ(q.orientation, p.orientation);
  EXPECT_EQ(q.linear_velocity, p.linear_velocity);
  EXPECT_EQ(q.angular_velocity, p.angular_velocity);
  EXPECT_EQ(q.grasp, p.grasp);
  EXPECT_EQ(q.grasp_rate, p.grasp_rate);
  EXPECT_EQ(q.buttons, p.buttons);
}

TEST(DdsTypes, ForceCommandMapsEveryFieldAndKey) {
  Counter c;
  msg::ForceCommand f;
  f.source_id = 5;
  f.header = {77, 78};
  f.pose_seq = 79;
  f.pose_stamp_ns = 80;
  f.origin_stamp_ns = 81;
  fill(f.force, c);
  fill(f.torque, c);
  f.grasp_moment = c();
  cdhd::ForceCommand wire;
  const msg::ForceCommand g = round_trip(f, wire);
  EXPECT_EQ(wire.source_id(), 5u);
  EXPECT_EQ(wire.torque()[0], f.torque[0]);
  EXPECT_EQ(g.source_id, f.source_id);
  EXPECT_EQ(g.header.stamp_ns, 77u);
  EXPECT_EQ(g.header.seq, 78u);
  EXPECT_EQ(g.pose_seq, 79u);
  EXPECT_EQ(g.pose_stamp_ns, 80u);
  EXPECT_EQ(wire.origin_stamp_ns(), 81u);
  EXPECT_EQ(g.origin_stamp_ns, 81u);
  EXPECT_EQ(g.force, f.force);
  EXPECT_EQ(g.torque, f.torque);
  EXPECT_EQ(g.grasp_moment, f.grasp_moment);
  EXPECT_TRUE(cdhd::ForceCommand::isKeyDefined());
  EXPECT_FALSE(cdhd::PoseGrasp::isKeyDefined());
}

TEST(DdsTypes, ContactSetKeepsCountAndClearsTheRest) {
  Counter c;
  msg::ContactSet s;
  s.header = {1, 2};
  s.source_id = 4;
  s.count = 3;
  for (std::size_t i = 0; i < s.count; ++i) {
    s.contacts[i].object_id = static_cast<std::uint32_t>(100 + i);
    fill(s.contacts[i].point, c);
    fill(s.contacts[i].normal, c);
    s.contacts[i].depth = c();
    fill(s.contacts[i].force, c);
  }
  cdhd::ContactSet wire;
  msg::ContactSet back;
  back.count = 7;
  back.contacts[5].depth = 9.0;  // stale content must not survive
  common::WireTraits<cdhd::ContactSet>::to_wire(s, wire);
  common::WireTraits<cdhd::ContactSet>::from_wire(wire, back);
  ASSERT_EQ(wire.contacts().size(), 3u);
  EXPECT_EQ(back.count, 3u);
  EXPECT_EQ(back.source_id, 4u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(back.contacts[i].object_id, s.contacts[i].object_id);
    EXPECT_EQ(back.contacts[i].point, s.contacts[i].point);
    EXPECT_EQ(back.contacts[i].normal, s.contacts[i].normal);
    EXPECT_EQ(back.contacts[i].depth, s.contacts[i].depth);
    EXPECT_EQ(back.contacts[i].force, s.contacts[i].force);
  }
  EXPECT_EQ(back.contacts[5].depth, 0.0);
  // A count beyond the bound is clamped, never read past the array.
  s.count = 1000;
  common::WireTraits<cdhd::ContactSet>::to_wire(s, wire);
  EXPECT_EQ(wire.contacts().size(), msg::kMaxContacts);
}

TEST(DdsTypes, RobotTypesMapEveryField) {
  Counter c;
  msg::RobotPose p;
  p.header = {5, 6};
  p.robot_id = 2;
  fill(p.position, c);
  fill(p.orientation, c);
  p.jaw = c();
  p.command_seq = 61;
  p.command_stamp_ns = 62;
  cdhd::RobotPose pw;
  const msg::RobotPose q = round_trip(p, pw);
  EXPECT_EQ(q.header.seq, 6u);
  EXPECT_EQ(q.robot_id, 2u);
  EXPECT_EQ(q.position, p.position);
  EXPECT_EQ(q.orientation, p.orientation);
  EXPECT_EQ(q.jaw, p.jaw);
  EXPECT_EQ(pw.command_seq(), 61u);
  EXPECT_EQ(q.command_seq, 61u);
  EXPECT_EQ(q.command_stamp_ns, 62u);

  msg::RobotWrench w;
  w.header = {7, 8};
  w.robot_id = 3;
  fill(w.force, c);
  fill(w.torque, c);
  w.jaw_effort = c();
  w.command_seq = 63;
  w.command_stamp_ns = 64;
  cdhd::RobotWrench ww;
  const msg::RobotWrench v = round_trip(w, ww);
  EXPECT_EQ(v.header.stamp_ns, 7u);
  EXPECT_EQ(v.robot_id, 3u);
  EXPECT_EQ(v.force, w.force);
  EXPECT_EQ(v.torque, w.torque);
  EXPECT_EQ(v.jaw_effort, w.jaw_effort);
  EXPECT_EQ(ww.command_stamp_ns(), 64u);
  EXPECT_EQ(v.command_seq, 63u);
  EXPECT_EQ(v.command_stamp_ns, 64u);
}

TEST(DdsTypes, DeviceStatusMapsAllTensionsSourcesTimingAndFaults) {
  Counter c;
  msg::DeviceStatus s;
  s.header = {11, 12};
  s.device_id = 1;
  fill(s.cable_lengths, c);
  fill(s.tensions, c);
  s.force_scale = 0.75;
  s.state = msg::OperatingStateKind::kPaused;
  s.reason = msg::StateReason::kPresenceLost;
  s.device_faults = 0x5;
  fill(s.wrench, c);
  fill(s.requested, c);
  s.dpk_iterations = 3;
  s.dpk_residual = c();
  s.source_count = 2;
  for (std::size_t i = 0; i < msg::kMaxForceSources; ++i) {
    msg::SourceState& src = s.sources[i];
    src.source_id = static_cast<std::uint32_t>(10 + i);
    src.mode = i % 2 == 0 ? msg::SourceMode::kFadingOut : msg::SourceMode::kLost;
    src.weight = c();
    src.received = 1000 + i;
    src.accepted = 1500 + i;
    src.superseded = 1700 + i;
    src.lost = 2000 + i;
    src.rejected = 3000 + i;
    src.deadline_missed = 4000 + i;
    src.writer_restarts = 4500 + i;
    src.competing = 4700 + i;
    src.round_trip_us = c();
  }
  s.timing = {4000.0, 5, 6, 7, c(), c(), c(), c()};
  s.counters = {21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32, 33, 34, 35, 36, 37, 38};
  cdhd::DeviceStatus wire;
  const msg::DeviceStatus t = round_trip(s, wire);
  EXPECT_EQ(wire.tensions()[17], s.tensions[17]);
  EXPECT_EQ(wire.sources()[7].mode(), cdhd::SOURCE_LOST);
  EXPECT_EQ(t.header.seq, 12u);
  EXPECT_EQ(t.cable_lengths, s.cable_lengths);
  EXPECT_EQ(t.tensions, s.tensions);
  EXPECT_EQ(t.force_scale, 0.75);
  EXPECT_EQ(t.state, s.state);
  EXPECT_EQ(t.reason, s.reason);
  EXPECT_EQ(t.device_faults, s.device_faults);
  EXPECT_EQ(t.wrench, s.wrench);
  EXPECT_EQ(t.requested, s.requested);
  EXPECT_EQ(t.dpk_iterations, 3u);
  EXPECT_EQ(t.dpk_residual, s.dpk_residual);
  EXPECT_EQ(t.source_count, 2u);
  for (std::size_t i = 0; i < msg::kMaxForceSources; ++i) {
    EXPECT_EQ(t.sources[i].source_id, s.sources[i].source_id);
    EXPECT_EQ(t.sources[i].mode, s.sources[i].mode);
    EXPECT_EQ(t.sources[i].weight, s.sources[i].weight);
    EXPECT_EQ(t.sources[i].received, s.sources[i].received);
    EXPECT_EQ(t.sources[i].accepted, s.sources[i].accepted);
    EXPECT_EQ(t.sources[i].superseded, s.sources[i].superseded);
    EXPECT_EQ(t.sources[i].lost, s.sources[i].lost);
    EXPECT_EQ(t.sources[i].rejected, s.sources[i].rejected);
    EXPECT_EQ(t.sources[i].deadline_missed, s.sources[i].deadline_missed);
    EXPECT_EQ(t.sources[i].writer_restarts, s.sources[i].writer_restarts);
    EXPECT_EQ(t.sources[i].competing, s.sources[i].competing);
    EXPECT_EQ(t.sources[i].round_trip_us, s.sources[i].round_trip_us);
  }
  EXPECT_EQ(t.timing.rate_hz, 4000.0);
  EXPECT_EQ(t.timing.cycles, 5u);
  EXPECT_EQ(t.timing.overruns, 6u);
  EXPECT_EQ(t.timing.period_jitter_p50_us, s.timing.period_jitter_p50_us);
  EXPECT_EQ(t.timing.period_jitter_p99_us, s.timing.period_jitter_p99_us);
  EXPECT_EQ(t.timing.period_jitter_max_us, s.timing.period_jitter_max_us);
  EXPECT_EQ(t.timing.cycle_time_max_us, s.timing.cycle_time_max_us);
  EXPECT_EQ(t.timing.skipped_periods, 7u);
  // Every counter keeps its own value (distinct values: a swapped field shows).
  const msg::LoopCounters& k = t.counters;
  const std::array<std::uint64_t, 18> got = {
      k.cycles,          k.poses,           k.rejected_samples,
      k.deadline_misses, k.liveliness_lost, k.scaled_cycles,
      k.dpk_cold,        k.dpk_failures,    k.distribution_failures,
      k.encoder_faults,  k.device_faults,   k.device_write_errors,
      k.transitions,     k.commands,        k.commands_refused,
      k.stalls,          k.events_dropped,  k.refused_unknown_instances};
  for (std::size_t i = 0; i < got.size(); ++i) EXPECT_EQ(got[i], 21u + i) << "counter " << i;
  static_assert(sizeof(msg::LoopCounters) == 18 * sizeof(std::uint64_t),
                "a counter was added: test it");
}

TEST(DdsTypes, OperatingStateReasonIsBoundedAndTerminated) {
  msg::OperatingState s;
  s.header = {3, 4};
  s.device_id = 6;
  s.state = msg::OperatingStateKind::kFault;
  s.homed = true;
  s.reason_code = msg::StateReason::kDeviceFault;
  s.device_faults = 0x4;
  s.transitions = 9;
  s.set_reason("bus-off on can0");
  cdhd::OperatingState wire;
  const msg::OperatingState t = round_trip(s, wire);
  EXPECT_EQ(wire.state(), cdhd::FAULT);
  EXPECT_EQ(std::string(wire.reason().c_str()), "bus-off on can0");
  EXPECT_EQ(t.state, msg::OperatingStateKind::kFault);
  EXPECT_TRUE(t.homed);
  EXPECT_EQ(t.device_id, 6u);
  EXPECT_EQ(t.reason_code, msg::StateReason::kDeviceFault);
  EXPECT_EQ(t.device_faults, 0x4u);
  EXPECT_EQ(t.transitions, 9u);
  EXPECT_EQ(t.reason_view(), "bus-off on can0");

  const std::string long_reason(300, 'x');
  s.set_reason(long_reason);
  EXPECT_EQ(s.reason_view().size(), msg::kReasonLength);
  s.reason.fill('y');  // no terminator at all: conversion must stay inside the array
  const msg::OperatingState u = round_trip(s, wire);
  EXPECT_EQ(u.reason_view().size(), msg::kReasonLength);
  EXPECT_EQ(msg::to_string(msg::OperatingStateKind::kPaused), "PAUSED");
}

TEST(DdsTypes, OperatingStateCommandMapsEveryField) {
  msg::OperatingStateCommand c;
  c.header = {9, 10};
  c.device_id = 2;
  c.issuer_id = 99;
  c.command = msg::OperatingCommandKind::kClearFault;
  cdhd::OperatingStateCommand wire;
  const msg::OperatingStateCommand d = round_trip(c, wire);
  EXPECT_EQ(wire.command(), cdhd::COMMAND_CLEAR_FAULT);
  EXPECT_EQ(d.header.seq, 10u);
  EXPECT_EQ(d.device_id, 2u);
  EXPECT_EQ(d.issuer_id, 99u);
  EXPECT_EQ(d.command, msg::OperatingCommandKind::kClearFault);
}

TEST(DdsTypes, StreamTypesAreBoundedAndPlainForDataSharing) {
  cdhd::PoseGraspPubSubType pose;
  cdhd::ForceCommandPubSubType force;
  cdhd::RobotPosePubSubType robot_pose;
  cdhd::RobotWrenchPubSubType robot_wrench;
  EXPECT_TRUE(pose.is_bounded());
  EXPECT_TRUE(pose.is_plain());
  EXPECT_TRUE(force.is_plain());
  EXPECT_TRUE(robot_pose.is_plain());
  EXPECT_TRUE(robot_wrench.is_plain());
  EXPECT_TRUE(std::is_trivially_copyable_v<msg::DeviceStatus>);
  EXPECT_TRUE(std::is_trivially_copyable_v<msg::OperatingState>);
  EXPECT_TRUE(std::is_trivially_copyable_v<msg::ContactSet>);
}

}  // namespace
}  // namespace cdhd::test
