// Plain <-> wire conversion of the DDS types.
#include "cdhd/common/dds_types.hpp"

#include <algorithm>
#include <cstring>

namespace cdhd::common {

static_assert(msg::kActiveCables == 8 && msg::kAllCables == 18 && msg::kMaxForceSources == 8 &&
                  msg::kReasonLength == 127 && msg::kMaxContacts == 16,
              "idl/device.idl and idl/haptic.idl use literal bounds: keep them equal to the "
              "constants of idl/common.idl");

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

namespace msg {

void OperatingState::set_reason(std::string_view text) noexcept {
  const std::size_t n = std::min(text.size(), kReasonLength);
  std::memcpy(reason.data(), text.data(), n);
  reason[n] = '\0';
}

std::string_view OperatingState::reason_view() const noexcept {
  return std::string_view(reason.data(), ::strnlen(reason.data(), reason.size()));
}

std::string_view to_string(OperatingStateKind state) noexcept {
  switch (state) {
    case OperatingStateKind::kDisabled: return "DISABLED";
    case OperatingStateKind::kEnabled: return "ENABLED";
    case OperatingStateKind::kPaused: return "PAUSED";
    case OperatingStateKind::kFault: return "FAULT";
  }
  return "UNKNOWN";
}

std::string_view to_string(OperatingCommandKind command) noexcept {
  switch (command) {
    case OperatingCommandKind::kEnable: return "enable";
    case OperatingCommandKind::kDisable: return "disable";
    case OperatingCommandKind::kPause: return "pause";
    case OperatingCommandKind::kResume: return "resume";
    case OperatingCommandKind::kHome: return "home";
    case OperatingCommandKind::kClearFault: return "clear_fault";
  }
  return "unknown";
}

std::string_view to_string(SourceMode mode) noexcept {
  switch (mode) {
    case SourceMode::kUnused: return "unused";
    case SourceMode::kActive: return "active";
    case SourceMode::kFadingIn: return "fading_in";
    case SourceMode::kFadingOut: return "fading_out";
    case SourceMode::kLost: return "lost";
  }
  return "unknown";
}

}  // namespace msg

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
  out.force(in.force);
  out.torque(in.torque);
  out.grasp_moment(in.grasp_moment);
}
void WireTraits<::cdhd::ForceCommand>::from_wire(const Wire& in, Plain& out) {
  out.source_id = in.source_id();
  from_wire_header(in.header(), out.header);
  out.pose_seq = in.pose_seq();
  out.pose_stamp_ns = in.pose_stamp_ns();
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
}
void WireTraits<::cdhd::RobotPose>::from_wire(const Wire& in, Plain& out) {
  from_wire_header(in.header(), out.header);
  out.robot_id = in.robot_id();
  out.position = in.position();
  out.orientation = in.orientation();
  out.jaw = in.jaw();
}

// RobotWrench
void WireTraits<::cdhd::RobotWrench>::to_wire(const Plain& in, Wire& out) {
  to_wire_header(in.header, out.header());
  out.robot_id(in.robot_id);
  out.force(in.force);
  out.torque(in.torque);
  out.jaw_effort(in.jaw_effort);
}
void WireTraits<::cdhd::RobotWrench>::from_wire(const Wire& in, Plain& out) {
  from_wire_header(in.header(), out.header);
  out.robot_id = in.robot_id();
  out.force = in.force();
  out.torque = in.torque();
  out.jaw_effort = in.jaw_effort();
}

// DeviceStatus
void WireTraits<::cdhd::DeviceStatus>::to_wire(const Plain& in, Wire& out) {
  to_wire_header(in.header, out.header());
  out.device_id(in.device_id);
  out.cable_lengths(in.cable_lengths);
  out.tensions(in.tensions);
  out.force_scale(in.force_scale);
  out.source_count(std::min<std::uint32_t>(in.source_count, msg::kMaxForceSources));
  for (std::size_t i = 0; i < msg::kMaxForceSources; ++i) {
    const msg::SourceState& s = in.sources[i];
    ::cdhd::SourceState& w = out.sources()[i];
    w.source_id(s.source_id);
    w.mode(static_cast<::cdhd::SourceMode>(s.mode));
    w.weight(s.weight);
    w.received(s.received);
    w.lost(s.lost);
    w.rejected(s.rejected);
    w.deadline_missed(s.deadline_missed);
    w.round_trip_us(s.round_trip_us);
  }
  ::cdhd::LoopTiming& t = out.timing();
  t.rate_hz(in.timing.rate_hz);
  t.cycles(in.timing.cycles);
  t.overruns(in.timing.overruns);
  t.period_jitter_p50_us(in.timing.period_jitter_p50_us);
  t.period_jitter_p99_us(in.timing.period_jitter_p99_us);
  t.period_jitter_max_us(in.timing.period_jitter_max_us);
  t.cycle_time_max_us(in.timing.cycle_time_max_us);
  ::cdhd::FaultCounters& f = out.faults();
  f.rejected_samples(in.faults.rejected_samples);
  f.deadline_misses(in.faults.deadline_misses);
  f.liveliness_lost(in.faults.liveliness_lost);
  f.infeasible_scaled(in.faults.infeasible_scaled);
  f.dpk_failures(in.faults.dpk_failures);
  f.encoder_faults(in.faults.encoder_faults);
  f.drive_faults(in.faults.drive_faults);
}
void WireTraits<::cdhd::DeviceStatus>::from_wire(const Wire& in, Plain& out) {
  from_wire_header(in.header(), out.header);
  out.device_id = in.device_id();
  out.cable_lengths = in.cable_lengths();
  out.tensions = in.tensions();
  out.force_scale = in.force_scale();
  out.source_count = std::min<std::uint32_t>(in.source_count(), msg::kMaxForceSources);
  for (std::size_t i = 0; i < msg::kMaxForceSources; ++i) {
    const ::cdhd::SourceState& w = in.sources()[i];
    msg::SourceState& s = out.sources[i];
    s.source_id = w.source_id();
    s.mode = static_cast<msg::SourceMode>(w.mode());
    s.weight = w.weight();
    s.received = w.received();
    s.lost = w.lost();
    s.rejected = w.rejected();
    s.deadline_missed = w.deadline_missed();
    s.round_trip_us = w.round_trip_us();
  }
  const ::cdhd::LoopTiming& t = in.timing();
  out.timing.rate_hz = t.rate_hz();
  out.timing.cycles = t.cycles();
  out.timing.overruns = t.overruns();
  out.timing.period_jitter_p50_us = t.period_jitter_p50_us();
  out.timing.period_jitter_p99_us = t.period_jitter_p99_us();
  out.timing.period_jitter_max_us = t.period_jitter_max_us();
  out.timing.cycle_time_max_us = t.cycle_time_max_us();
  const ::cdhd::FaultCounters& f = in.faults();
  out.faults.rejected_samples = f.rejected_samples();
  out.faults.deadline_misses = f.deadline_misses();
  out.faults.liveliness_lost = f.liveliness_lost();
  out.faults.infeasible_scaled = f.infeasible_scaled();
  out.faults.dpk_failures = f.dpk_failures();
  out.faults.encoder_faults = f.encoder_faults();
  out.faults.drive_faults = f.drive_faults();
}

// OperatingState
void WireTraits<::cdhd::OperatingState>::to_wire(const Plain& in, Wire& out) {
  to_wire_header(in.header, out.header());
  out.device_id(in.device_id);
  out.state(static_cast<::cdhd::OperatingStateKind>(in.state));
  out.homed(in.homed);
  std::array<char, msg::kReasonLength + 1> text = in.reason;
  text.back() = '\0';  // the plain array may be full: never read past it
  out.reason() = text.data();
}
void WireTraits<::cdhd::OperatingState>::from_wire(const Wire& in, Plain& out) {
  from_wire_header(in.header(), out.header);
  out.device_id = in.device_id();
  out.state = static_cast<msg::OperatingStateKind>(in.state());
  out.homed = in.homed();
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

}  // namespace cdhd::common
