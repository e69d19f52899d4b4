// Plain <-> wire conversion of the DDS types.
#include "cdhd/common/dds_types.hpp"

#include <algorithm>
#include <cstring>

namespace cdhd::common {

// Every constant and enum value of the plain vocabulary equals the IDL's.
static_assert(msg::kActiveCables == ::cdhd::ACTIVE_CABLES &&
              msg::kAllCables == ::cdhd::ALL_CABLES &&
              msg::kMaxForceSources == ::cdhd::MAX_FORCE_SOURCES &&
              msg::kMaxContacts == ::cdhd::MAX_CONTACTS &&
              msg::kReasonLength == ::cdhd::REASON_LENGTH);
static_assert(msg::kActiveCables == 8 && msg::kAllCables == 18 && msg::kMaxForceSources == 8 &&
                  msg::kReasonLength == 127 && msg::kMaxContacts == 16,
              "idl/device.idl and idl/haptic.idl use literal bounds: keep them equal to the "
              "constants of idl/common.idl");
static_assert(msg::kDeviceFaultEncoderFrameLost == ::cdhd::DEVICE_FAULT_ENCODER_FRAME_LOST &&
              msg::kDeviceFaultDrive == ::cdhd::DEVICE_FAULT_DRIVE &&
              msg::kDeviceFaultBusOff == ::cdhd::DEVICE_FAULT_BUS_OFF &&
              msg::kDeviceFaultCommunication == ::cdhd::DEVICE_FAULT_COMMUNICATION &&
              msg::kDeviceFaultCommandRejected == ::cdhd::DEVICE_FAULT_COMMAND_REJECTED &&
              msg::kDeviceFaultHoming == ::cdhd::DEVICE_FAULT_HOMING &&
              msg::kDeviceFaultEncoderJump == ::cdhd::DEVICE_FAULT_ENCODER_JUMP);
static_assert(msg::kButtonClutch == ::cdhd::BUTTON_CLUTCH &&
              msg::kButtonPresence == ::cdhd::BUTTON_PRESENCE &&
              msg::kButtonUser1 == ::cdhd::BUTTON_USER_1 &&
              msg::kButtonUser2 == ::cdhd::BUTTON_USER_2);
template <typename Plain, typename Wire>
constexpr bool same(Plain p, Wire w) {
  return static_cast<std::uint32_t>(p) == static_cast<std::uint32_t>(w);
}
static_assert(same(msg::SourceMode::kUnused, ::cdhd::SOURCE_UNUSED) &&
              same(msg::SourceMode::kActive, ::cdhd::SOURCE_ACTIVE) &&
              same(msg::SourceMode::kFadingIn, ::cdhd::SOURCE_FADING_IN) &&
              same(msg::SourceMode::kFadingOut, ::cdhd::SOURCE_FADING_OUT) &&
              same(msg::SourceMode::kLost, ::cdhd::SOURCE_LOST));
static_assert(same(msg::OperatingStateKind::kDisabled, ::cdhd::DISABLED) &&
              same(msg::OperatingStateKind::kEnabled, ::cdhd::ENABLED) &&
              same(msg::OperatingStateKind::kPaused, ::cdhd::PAUSED) &&
              same(msg::OperatingStateKind::kFault, ::cdhd::FAULT));
static_assert(same(msg::OperatingCommandKind::kEnable, ::cdhd::COMMAND_ENABLE) &&
              same(msg::OperatingCommandKind::kDisable, ::cdhd::COMMAND_DISABLE) &&
              same(msg::OperatingCommandKind::kPause, ::cdhd::COMMAND_PAUSE) &&
              same(msg::OperatingCommandKind::kResume, ::cdhd::COMMAND_RESUME) &&
              same(msg::OperatingCommandKind::kHome, ::cdhd::COMMAND_HOME) &&
              same(msg::OperatingCommandKind::kClearFault, ::cdhd::COMMAND_CLEAR_FAULT));
static_assert(same(msg::StateReason::kNone, ::cdhd::REASON_NONE) &&
              same(msg::StateReason::kStartup, ::cdhd::REASON_STARTUP) &&
              same(msg::StateReason::kCommand, ::cdhd::REASON_COMMAND) &&
              same(msg::StateReason::kPresenceLost, ::cdhd::REASON_PRESENCE_LOST) &&
              same(msg::StateReason::kDeviceFault, ::cdhd::REASON_DEVICE_FAULT) &&
              same(msg::StateReason::kEncoderInvalid, ::cdhd::REASON_ENCODER_INVALID) &&
              same(msg::StateReason::kEncoderJump, ::cdhd::REASON_ENCODER_JUMP) &&
              same(msg::StateReason::kDpkNotConverged, ::cdhd::REASON_DPK_NOT_CONVERGED) &&
              same(msg::StateReason::kDeviceWriteFailed, ::cdhd::REASON_DEVICE_WRITE_FAILED) &&
              same(msg::StateReason::kTensionOutOfBounds, ::cdhd::REASON_TENSION_OUT_OF_BOUNDS) &&
              same(msg::StateReason::kHomed, ::cdhd::REASON_HOMED) &&
              same(msg::StateReason::kHomingFailed, ::cdhd::REASON_HOMING_FAILED) &&
              same(msg::StateReason::kDurationElapsed, ::cdhd::REASON_DURATION_ELAPSED) &&
              same(msg::StateReason::kSecondMaster, ::cdhd::REASON_SECOND_MASTER));

static_assert(same(msg::NodeKind::kOther, ::cdhd::NODE_OTHER) &&
              same(msg::NodeKind::kEcho, ::cdhd::NODE_ECHO) &&
              same(msg::NodeKind::kMapper, ::cdhd::NODE_MAPPER) &&
              same(msg::NodeKind::kRobotSim, ::cdhd::NODE_ROBOT_SIM) &&
              same(msg::NodeKind::kRobot, ::cdhd::NODE_ROBOT) &&
              same(msg::NodeKind::kVirtualEnv, ::cdhd::NODE_VIRTUAL_ENV));
static_assert(same(msg::NodeState::kStarting, ::cdhd::NODE_STARTING) &&
              same(msg::NodeState::kWaiting, ::cdhd::NODE_WAITING) &&
              same(msg::NodeState::kActive, ::cdhd::NODE_ACTIVE) &&
              same(msg::NodeState::kHolding, ::cdhd::NODE_HOLDING) &&
              same(msg::NodeState::kFault, ::cdhd::NODE_FAULT));
static_assert(msg::kNodeFollowing == ::cdhd::NODE_FLAG_FOLLOWING &&
              msg::kNodeClutched == ::cdhd::NODE_FLAG_CLUTCHED &&
              msg::kNodeAligning == ::cdhd::NODE_FLAG_ALIGNING &&
              msg::kNodeInContact == ::cdhd::NODE_FLAG_IN_CONTACT &&
              msg::kNodeGrasping == ::cdhd::NODE_FLAG_GRASPING &&
              msg::kNodeMasterLost == ::cdhd::NODE_FLAG_MASTER_LOST &&
              msg::kNodePeerLost == ::cdhd::NODE_FLAG_PEER_LOST);

namespace {

void to_wire_header(const msg::SampleHeader& in, ::cdhd::SampleHeader& out) {
  out.stamp_ns(in.stamp_ns);
  out.seq(in.seq);
}

void from_wire_header(const ::cdhd::SampleHeader& in, msg::SampleHeader& out) {
  out.stamp_ns = in.stamp_ns();
  out.seq = in.seq();
}

}  // namespace

// PoseGrasp
void WireTraits<::cdhd::PoseGrasp>::to_wire(const Plain& in, Wire& out) {
  to_wire_header(in.header, out.header());
  out.device_id(in.device_id);
  out.position(in.position);
  out.orientation(in.orientation);
  out.linear_velocity(in.linear_velocity);
  out.angular_velocity(in.angular_velocity);
  out.grasp(in.grasp);
  out.grasp_rate(in.grasp_rate);
  out.buttons(in.buttons);
}
void WireTraits<::cdhd::PoseGrasp>::from_wire(const Wire& in, Plain& out) {
  from_wire_header(in.header(), out.header);
  out.device_id = in.device_id();
  out.position = in.position();
  out.orientation = in.orientation();
  out.linear_velocity = in.linear_velocity();
  out.angular_velocity = in.angular_velocity();
  out.grasp = in.grasp();
  out.grasp_rate = in.grasp_rate();
  out.buttons = in.buttons();
}

// ForceCommand
void WireTraits<::cdhd::ForceCommand>::to_wire(const Plain& in, Wire& out) {
  out.source_id(in.source_id);
  to_wire_header(in.header, out.header());
  out.pose_seq(in.pose_seq);
  out.pose_stamp_ns(in.pose_stamp_ns);
  out.origin_stamp_ns(in.origin_stamp_ns);
  out.force(in.force);
  out.torque(in.torque);
  out.grasp_moment(in.grasp_moment);
}
void WireTraits<::cdhd::ForceCommand>::from_wire(const Wire& in, Plain& out) {
  out.source_id = in.source_id();
  from_wire_header(in.header(), out.header);
  out.pose_seq = in.pose_seq();
  out.pose_stamp_ns = in.pose_stamp_ns();
  out.origin_stamp_ns = in.origin_stamp_ns();
  out.force = in.force();
  out.torque = in.torque();
  out.grasp_moment = in.grasp_moment();
}

// ContactSet
void WireTraits<::cdhd::ContactSet>::to_wire(const Plain& in, Wire& out) {
  to_wire_header(in.header, out.header());
  out.source_id(in.source_id);
  const std::size_t n = std::min<std::size_t>(in.count, msg::kMaxContacts);
  auto& seq = out.contacts();
  seq.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const msg::Contact& c = in.contacts[i];
    seq[i].object_id(c.object_id);
    seq[i].point(c.point);
    seq[i].normal(c.normal);
    seq[i].depth(c.depth);
    seq[i].force(c.force);
  }
}
void WireTraits<::cdhd::ContactSet>::from_wire(const Wire& in, Plain& out) {
  from_wire_header(in.header(), out.header);
  out.source_id = in.source_id();
  const auto& seq = in.contacts();
  const std::size_t n = std::min<std::size_t>(seq.size(), msg::kMaxContacts);
  out.count = static_cast<std::uint32_t>(n);
  for (std::size_t i = 0; i < n; ++i) {
    msg::Contact& c = out.contacts[i];
    c.object_id = seq[i].object_id();
    c.point = seq[i].point();
    c.normal = seq[i].normal();
    c.depth = seq[i].depth();
    c.force = seq[i].force();
  }
  for (std::size_t i = n; i < msg::kMaxContacts; ++i) out.contacts[i] = msg::Contact{};
}

// RobotPose
void WireTraits<::cdhd::RobotPose>::to_wire(const Plain& in, Wire& out) {
  to_wire_header(in.header, out.header());
  out.robot_id(in.robot_id);
  out.position(in.position);
  out.orientation(in.orientation);
  out.jaw(in.jaw);
  out.command_seq(in.command_seq);
  out.command_stamp_ns(in.command_stamp_ns);
}
void WireTraits<::cdhd::RobotPose>::from_wire(const Wire& in, Plain& out) {
  from_wire_header(in.header(), out.header);
  out.robot_id = in.robot_id();
  out.position = in.position();
  out.orientation = in.orientation();
  out.jaw = in.jaw();
  out.command_seq = in.command_seq();
  out.command_stamp_ns = in.command_stamp_ns();
}

// RobotWrench
void WireTraits<::cdhd::RobotWrench>::to_wire(const Plain& in, Wire& out) {
  to_wire_header(in.header, out.header());
  out.robot_id(in.robot_id);
  out.force(in.force);
  out.torque(in.torque);
  out.jaw_effort(in.jaw_effort);
  out.command_seq(in.command_seq);
  out.command_stamp_ns(in.command_stamp_ns);
}
void WireTraits<::cdhd::RobotWrench>::from_wire(const Wire& in, Plain& out) {
  from_wire_header(in.header(), out.header);
  out.robot_id = in.robot_id();
  out.force = in.force();
  out.torque = in.torque();
  out.jaw_effort = in.jaw_effort();
  out.command_seq = in.command_seq();
  out.command_stamp_ns = in.command_stamp_ns();
}

// DeviceStatus
namespace {
void to_wire_counters(const msg::LoopCounters& c, ::cdhd::LoopCounters& w) {
  w.cycles(c.cycles);
  w.poses(c.poses);
  w.rejected_samples(c.rejected_samples);
  w.deadline_misses(c.deadline_misses);
  w.liveliness_lost(c.liveliness_lost);
  w.scaled_cycles(c.scaled_cycles);
  w.dpk_cold(c.dpk_cold);
  w.dpk_failures(c.dpk_failures);
  w.distribution_failures(c.distribution_failures);
  w.encoder_faults(c.encoder_faults);
  w.device_faults(c.device_faults);
  w.device_write_errors(c.device_write_errors);
  w.transitions(c.transitions);
  w.commands(c.commands);
  w.commands_refused(c.commands_refused);
  w.stalls(c.stalls);
  w.events_dropped(c.events_dropped);
  w.refused_unknown_instances(c.refused_unknown_instances);
}
void from_wire_counters(const ::cdhd::LoopCounters& w, msg::LoopCounters& c) {
  c.cycles = w.cycles();
  c.poses = w.poses();
  c.rejected_samples = w.rejected_samples();
  c.deadline_misses = w.deadline_misses();
  c.liveliness_lost = w.liveliness_lost();
  c.scaled_cycles = w.scaled_cycles();
  c.dpk_cold = w.dpk_cold();
  c.dpk_failures = w.dpk_failures();
  c.distribution_failures = w.distribution_failures();
  c.encoder_faults = w.encoder_faults();
  c.device_faults = w.device_faults();
  c.device_write_errors = w.device_write_errors();
  c.transitions = w.transitions();
  c.commands = w.commands();
  c.commands_refused = w.commands_refused();
  c.stalls = w.stalls();
  c.events_dropped = w.events_dropped();
  c.refused_unknown_instances = w.refused_unknown_instances();
}
}  // namespace

void WireTraits<::cdhd::DeviceStatus>::to_wire(const Plain& in, Wire& out) {
  to_wire_header(in.header, out.header());
  out.device_id(in.device_id);
  out.state(static_cast<::cdhd::OperatingStateKind>(in.state));
  out.reason(static_cast<std::uint32_t>(in.reason));
  out.device_faults(in.device_faults);
  out.cable_lengths(in.cable_lengths);
  out.tensions(in.tensions);
  out.force_scale(in.force_scale);
  out.wrench(in.wrench);
  out.requested(in.requested);
  out.dpk_iterations(in.dpk_iterations);
  out.dpk_residual(in.dpk_residual);
  out.source_count(std::min<std::uint32_t>(in.source_count, msg::kMaxForceSources));
  for (std::size_t i = 0; i < msg::kMaxForceSources; ++i) {
    const msg::SourceState& s = in.sources[i];
    ::cdhd::SourceState& w = out.sources()[i];
    w.source_id(s.source_id);
    w.mode(static_cast<::cdhd::SourceMode>(s.mode));
    w.weight(s.weight);
    w.received(s.received);
    w.accepted(s.accepted);
    w.rejected(s.rejected);
    w.superseded(s.superseded);
    w.lost(s.lost);
    w.deadline_missed(s.deadline_missed);
    w.writer_restarts(s.writer_restarts);
    w.competing(s.competing);
    w.round_trip_us(s.round_trip_us);
  }
  ::cdhd::LoopTiming& t = out.timing();
  t.rate_hz(in.timing.rate_hz);
  t.cycles(in.timing.cycles);
  t.overruns(in.timing.overruns);
  t.skipped_periods(in.timing.skipped_periods);
  t.period_jitter_p50_us(in.timing.period_jitter_p50_us);
  t.period_jitter_p99_us(in.timing.period_jitter_p99_us);
  t.period_jitter_max_us(in.timing.period_jitter_max_us);
  t.cycle_time_max_us(in.timing.cycle_time_max_us);
  to_wire_counters(in.counters, out.counters());
}
void WireTraits<::cdhd::DeviceStatus>::from_wire(const Wire& in, Plain& out) {
  from_wire_header(in.header(), out.header);
  out.device_id = in.device_id();
  out.state = static_cast<msg::OperatingStateKind>(in.state());
  out.reason = static_cast<msg::StateReason>(in.reason());
  out.device_faults = in.device_faults();
  out.cable_lengths = in.cable_lengths();
  out.tensions = in.tensions();
  out.force_scale = in.force_scale();
  out.wrench = in.wrench();
  out.requested = in.requested();
  out.dpk_iterations = in.dpk_iterations();
  out.dpk_residual = in.dpk_residual();
  out.source_count = std::min<std::uint32_t>(in.source_count(), msg::kMaxForceSources);
  for (std::size_t i = 0; i < msg::kMaxForceSources; ++i) {
    const ::cdhd::SourceState& w = in.sources()[i];
    msg::SourceState& s = out.sources[i];
    s.source_id = w.source_id();
    s.mode = static_cast<msg::SourceMode>(w.mode());
    s.weight = w.weight();
    s.received = w.received();
    s.accepted = w.accepted();
    s.rejected = w.rejected();
    s.superseded = w.superseded();
    s.lost = w.lost();
    s.deadline_missed = w.deadline_missed();
    s.writer_restarts = w.writer_restarts();
    s.competing = w.competing();
    s.round_trip_us = w.round_trip_us();
  }
  const ::cdhd::LoopTiming& t = in.timing();
  out.timing.rate_hz = t.rate_hz();
  out.timing.cycles = t.cycles();
  out.timing.overruns = t.overruns();
  out.timing.skipped_periods = t.skipped_periods();
  out.timing.period_jitter_p50_us = t.period_jitter_p50_us();
  out.timing.period_jitter_p99_us = t.period_jitter_p99_us();
  out.timing.period_jitter_max_us = t.period_jitter_max_us();
  out.timing.cycle_time_max_us = t.cycle_time_max_us();
  from_wire_counters(in.counters(), out.counters);
}

// OperatingState
void WireTraits<::cdhd::OperatingState>::to_wire(const Plain& in, Wire& out) {
  to_wire_header(in.header, out.header());
  out.device_id(in.device_id);
  out.state(static_cast<::cdhd::OperatingStateKind>(in.state));
  out.homed(in.homed);
  out.reason_code(static_cast<std::uint32_t>(in.reason_code));
  out.device_faults(in.device_faults);
  out.transitions(in.transitions);
  std::array<char, msg::kReasonLength + 1> text = in.reason;
  text.back() = '\0';  // the plain array may be full: never read past it
  out.reason() = text.data();
}
void WireTraits<::cdhd::OperatingState>::from_wire(const Wire& in, Plain& out) {
  from_wire_header(in.header(), out.header);
  out.device_id = in.device_id();
  out.state = static_cast<msg::OperatingStateKind>(in.state());
  out.homed = in.homed();
  out.reason_code = static_cast<msg::StateReason>(in.reason_code());
  out.device_faults = in.device_faults();
  out.transitions = in.transitions();
  out.set_reason(std::string_view(in.reason().c_str(), in.reason().size()));
}

// OperatingStateCommand
void WireTraits<::cdhd::OperatingStateCommand>::to_wire(const Plain& in, Wire& out) {
  to_wire_header(in.header, out.header());
  out.device_id(in.device_id);
  out.issuer_id(in.issuer_id);
  out.command(static_cast<::cdhd::OperatingCommandKind>(in.command));
}
void WireTraits<::cdhd::OperatingStateCommand>::from_wire(const Wire& in, Plain& out) {
  from_wire_header(in.header(), out.header);
  out.device_id = in.device_id();
  out.issuer_id = in.issuer_id();
  out.command = static_cast<msg::OperatingCommandKind>(in.command());
}

// NodeStatus
void WireTraits<::cdhd::NodeStatus>::to_wire(const Plain& in, Wire& out) {
  to_wire_header(in.header, out.header());
  out.node_id(in.node_id);
  out.kind(static_cast<::cdhd::NodeKind>(in.kind));
  out.state(static_cast<::cdhd::NodeState>(in.state));
  out.flags(in.flags);
  out.cycles(in.cycles);
  out.overruns(in.overruns);
  out.received(in.received);
  out.lost(in.lost);
  out.rejected(in.rejected);
  out.deadline_missed(in.deadline_missed);
  out.round_trip_p50_us(in.round_trip_p50_us);
  out.round_trip_p99_us(in.round_trip_p99_us);
  std::copy(in.force.begin(), in.force.end(), out.force().begin());
  out.grasp_moment(in.grasp_moment);
  std::array<char, msg::kReasonLength + 1> text = in.reason;
  text.back() = '\0';
  out.reason() = text.data();
}
void WireTraits<::cdhd::NodeStatus>::from_wire(const Wire& in, Plain& out) {
  from_wire_header(in.header(), out.header);
  out.node_id = in.node_id();
  out.kind = static_cast<msg::NodeKind>(in.kind());
  out.state = static_cast<msg::NodeState>(in.state());
  out.flags = in.flags();
  out.cycles = in.cycles();
  out.overruns = in.overruns();
  out.received = in.received();
  out.lost = in.lost();
  out.rejected = in.rejected();
  out.deadline_missed = in.deadline_missed();
  out.round_trip_p50_us = in.round_trip_p50_us();
  out.round_trip_p99_us = in.round_trip_p99_us();
  std::copy(in.force().begin(), in.force().end(), out.force.begin());
  out.grasp_moment = in.grasp_moment();
  out.set_reason(std::string_view(in.reason().c_str(), in.reason().size()));
}

}  // namespace cdhd::common
