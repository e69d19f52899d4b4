// Plain <-> wire conversion where it does more than copy a member: the contact sequence and
// its count, the bounded reason text, the stream types' data-sharing properties. That every
// member of every type comes back unchanged: test_msg_fields.cpp, from the field lists.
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

// A source count beyond the array (a corrupt or foreign sample) never lets a reader walk past
// the 8 sources, either way.
TEST(DdsTypes, DeviceStatusSourceCountIsClampedToTheArray) {
  msg::DeviceStatus s;
  s.source_count = 100;
  cdhd::DeviceStatus wire;
  common::WireTraits<cdhd::DeviceStatus>::to_wire(s, wire);
  EXPECT_EQ(wire.source_count(), msg::kMaxForceSources);
  wire.source_count(50);
  msg::DeviceStatus back;
  common::WireTraits<cdhd::DeviceStatus>::from_wire(wire, back);
  EXPECT_EQ(back.source_count, msg::kMaxForceSources);
}

TEST(DdsTypes, StreamTypesAreBoundedAndPlainForDataSharing) {
  cdhd::PoseGraspPubSubType pose;
  cdhd::ForceCommandPubSubType force;
  cdhd::RobotPosePubSubType robot_pose;
  cdhd::RobotWrenchPubSubType robot_wrench;
  EXPECT_TRUE(cdhd::ForceCommand::isKeyDefined());
  EXPECT_FALSE(cdhd::PoseGrasp::isKeyDefined());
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
