// DDS edge of the master process: loop types <-> wire types.
#include "cdhd/master/dds_io.hpp"

#include <Eigen/Geometry>
#include <thread>

#include "cdhd/common/topics.hpp"

namespace cdhd::master {

namespace msg = common::msg;
namespace topics = common::topics;

namespace {
common::ReaderOptions<::cdhd::OperatingStateCommand> command_options() {
  common::ReaderOptions<::cdhd::OperatingStateCommand> o;
  o.queue_depth = 16;
  return o;
}
common::ReaderOptions<::cdhd::ForceCommand> force_options(bool light) {
  common::ReaderOptions<::cdhd::ForceCommand> o;
  if (light) o.deadline = topics::kStreamDeadline;
  return o;
}
common::WriterOptions threaded() {
  common::WriterOptions o;
  o.publisher_thread = true;
  return o;
}

msg::OperatingStateKind wire_state(OperatingState s) noexcept {
  switch (s) {
    case OperatingState::kDisabled: return msg::OperatingStateKind::kDisabled;
    case OperatingState::kEnabled: return msg::OperatingStateKind::kEnabled;
    case OperatingState::kPaused: return msg::OperatingStateKind::kPaused;
    case OperatingState::kFault: return msg::OperatingStateKind::kFault;
  }
  return msg::OperatingStateKind::kFault;
}

msg::SourceMode mode(const SourceStatus& s) noexcept {
  if (s.accepted == 0) return msg::SourceMode::kUnused;
  if (s.healthy) return s.weight >= 1.0 ? msg::SourceMode::kActive : msg::SourceMode::kFadingIn;
  return s.weight > 0.0 ? msg::SourceMode::kFadingOut : msg::SourceMode::kLost;
}
}  // namespace

DdsIo::DdsIo(common::Participant& participant, const std::string& device_name,
             const LoopConfig& config, std::uint32_t device_id, bool light_streams)
    : device_(device_name),
      device_id_(device_id),
      source_count_(static_cast<int>(config.sources.size())),
      pose_writer_(participant, topics::topic_name(device_name, topics::kMeasuredCp),
                   light_streams ? topics::kLightStreamWriterProfile
                                 : topics::kMeasuredCp.writer_profile,
                   threaded()),
      status_writer_(participant, topics::topic_name(device_name, topics::kStatus),
                     topics::kStatus.writer_profile, threaded()),
      state_writer_(participant, topics::topic_name(device_name, topics::kOperatingState),
                    topics::kOperatingState.writer_profile, threaded()),
      force_reader_(participant, topics::topic_name(device_name, topics::kServoCf),
                    light_streams ? topics::kLightStreamReaderProfile
                                  : topics::kServoCf.reader_profile,
                    force_options(light_streams)),
      command_reader_(participant, topics::topic_name(device_name, topics::kStateCommand),
                      topics::kStateCommand.reader_profile, command_options()) {
  slots_.fill(-1);
  for (int i = 0; i < source_count_; ++i) source_ids_[i] = config.sources[i].id;
  pose_msg_.device_id = device_id_;
  status_msg_.device_id = device_id_;
  state_msg_.device_id = device_id_;
}

std::uint64_t DdsIo::post_pose(const PoseSample& p) noexcept {
  pose_msg_.header.stamp_ns = 0;  // the writer stamps with the wire clock
  for (int i = 0; i < 3; ++i) {
    pose_msg_.position[i] = p.position[i];
    pose_msg_.linear_velocity[i] = p.velocity[i];
    pose_msg_.angular_velocity[i] = p.angular_velocity[i];
  }
  const Eigen::Vector3d rv(p.rotation[0], p.rotation[1], p.rotation[2]);
  const double angle = rv.norm();
  const Eigen::Quaterniond q =
      angle > 1e-12 ? Eigen::Quaterniond(Eigen::AngleAxisd(angle, rv / angle)) : Eigen::Quaterniond::Identity();
  pose_msg_.orientation = {q.w(), q.x(), q.y(), q.z()};
  pose_msg_.grasp = p.grasp;
  pose_msg_.grasp_rate = p.grasp_rate;
  pose_msg_.buttons = p.buttons;
  return pose_writer_.post(pose_msg_);
}

void DdsIo::post_state(const StateSample& s) noexcept {
  state_msg_.header.stamp_ns = 0;
  state_msg_.state = wire_state(s.state);
  state_msg_.homed = true;  // the simulated device and absolute encoders need no homing run
  state_msg_.set_reason(to_string(s.reason));
  (void)state_writer_.post(state_msg_);
}

void DdsIo::post_status(const StatusSnapshot& st) noexcept {
  msg::DeviceStatus& m = status_msg_;
  m.header.stamp_ns = 0;
  for (int j = 0; j < 8; ++j) m.cable_lengths[j] = st.lengths[j];
  for (int j = 0; j < 18; ++j) m.tensions[j] = st.tensions[j];
  m.force_scale = st.force_scale;
  m.source_count = static_cast<std::uint32_t>(st.source_count);
  msg::FaultCounters& f = m.faults;
  f = {};
  for (int i = 0; i < st.source_count; ++i) {
    const SourceStatus& s = st.sources[i];
    msg::SourceState& o = m.sources[i];
    o.source_id = source_ids_[i];
    o.mode = mode(s);
    o.weight = s.weight;
    o.received = s.accepted + s.rejected;
    o.rejected = s.rejected;
    o.deadline_missed = s.deadline_misses;
    o.round_trip_us = 1e-3 * static_cast<double>(s.last_rtt_ns);
    const int k = slots_[i];
    if (k >= 0) {
      const common::SlotStatus ss = force_reader_.slot_status(static_cast<std::size_t>(k));
      o.lost = ss.lost;
      f.liveliness_lost += ss.liveliness_lost;
    }
    f.rejected_samples += s.rejected;
    f.deadline_misses += s.deadline_misses;
  }
  f.infeasible_scaled = st.counters.scaled_cycles;
  f.dpk_failures = st.counters.dpk_failures;
  f.encoder_faults = st.counters.encoder_faults;
  f.drive_faults = st.counters.device_faults;
  msg::LoopTiming& t = m.timing;
  t.rate_hz = st.timing.rate_hz;
  t.cycles = st.timing.cycles;
  t.overruns = st.timing.overruns;
  t.period_jitter_p50_us = 1e-3 * static_cast<double>(st.timing.jitter_p50_ns);
  t.period_jitter_p99_us = 1e-3 * static_cast<double>(st.timing.jitter_p99_ns);
  t.period_jitter_max_us = 1e-3 * static_cast<double>(st.timing.jitter_max_ns);
  t.cycle_time_max_us = 1e-3 * static_cast<double>(st.timing.max_compute_ns);
  (void)status_writer_.post(m);
}

int DdsIo::slot(int index) noexcept {
  if (slots_[index] < 0) slots_[index] = force_reader_.find_slot(source_ids_[index]);
  return slots_[index];
}

bool DdsIo::read_force(int index, ForceCommand& out) noexcept {
  const int k = slot(index);
  if (k < 0) return false;
  msg::ForceCommand m;
  if (!force_reader_.read(static_cast<std::size_t>(k), m)) return false;
  out.seq = m.header.seq;
  out.echo_seq = m.pose_seq;
  out.stamp_ns = static_cast<std::int64_t>(m.header.stamp_ns);
  out.rx_ns = static_cast<std::int64_t>(force_reader_.slot_status(static_cast<std::size_t>(k)).last_receive_ns);
  for (int i = 0; i < 3; ++i) {
    out.wrench[i] = m.force[i];
    out.wrench[3 + i] = m.torque[i];
  }
  out.wrench[6] = m.grasp_moment;
  return true;
}

SourceLink DdsIo::link(int index) noexcept {
  SourceLink l;
  const int k = slot(index);
  if (k < 0) return l;  // never seen: not alive
  const common::SlotStatus s = force_reader_.slot_status(static_cast<std::size_t>(k));
  l.alive = s.alive;
  l.deadline_misses = s.deadline_missed;
  l.liveliness_lost = s.liveliness_lost;
  l.received = s.received;
  l.lost = s.lost;
  return l;
}

bool DdsIo::pop_command(StateCommand& out) noexcept {
  msg::OperatingStateCommand c;
  while (command_reader_.pop(c)) {
    if (c.device_id != device_id_) continue;
    out.stamp_ns = static_cast<std::int64_t>(c.header.stamp_ns);
    switch (c.command) {
      case msg::OperatingCommandKind::kEnable: out.kind = StateCommandKind::kEnable; return true;
      case msg::OperatingCommandKind::kDisable: out.kind = StateCommandKind::kDisable; return true;
      case msg::OperatingCommandKind::kPause: out.kind = StateCommandKind::kPause; return true;
      case msg::OperatingCommandKind::kResume: out.kind = StateCommandKind::kResume; return true;
      case msg::OperatingCommandKind::kClearFault: out.kind = StateCommandKind::kClearFault; return true;
      case msg::OperatingCommandKind::kHome: break;
    }
    ++ignored_commands_;
  }
  return false;
}

bool DdsIo::wait_for_sources(int writers, std::chrono::milliseconds timeout) const {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  if (!force_reader_.wait_for_matched(writers, timeout)) return false;
  const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
  return pose_writer_.wait_for_matched(writers, std::max(left, std::chrono::milliseconds(1)));
}

std::uint64_t DdsIo::poses_superseded() const noexcept {
  const common::WriterStats s = pose_writer_.stats();
  return s.posted - s.sent - s.failed;
}

std::vector<TopicCounters> DdsIo::traffic() const {
  std::vector<TopicCounters> out;
  const auto writer = [&](const auto& w) {
    const common::WriterStats s = w.stats();
    TopicCounters t;
    t.topic = w.topic_name();
    t.sent = s.sent;
    t.lost = s.failed + (s.posted - s.sent - s.failed);  // failed or superseded before sending
    t.deadline_missed = s.deadline_missed;
    t.matched = s.matched;
    out.push_back(t);
  };
  writer(pose_writer_);
  writer(status_writer_);
  writer(state_writer_);
  for (int i = 0; i < source_count_; ++i) {
    TopicCounters t;
    t.topic = force_reader_.topic_name() + "[" + std::to_string(source_ids_[i]) + "]";
    const int k = force_reader_.find_slot(source_ids_[i]);
    if (k >= 0) {
      const common::SlotStatus s = force_reader_.slot_status(static_cast<std::size_t>(k));
      t.received = s.received;
      t.lost = s.lost;
      t.deadline_missed = s.deadline_missed;
    }
    t.matched = force_reader_.matched();
    out.push_back(t);
  }
  const common::ReaderStats c = command_reader_.stats();
  TopicCounters t;
  t.topic = command_reader_.topic_name();
  t.received = c.received;
  t.lost = c.lost + c.queue_full;
  t.matched = c.matched;
  out.push_back(t);
  return out;
}

}  // namespace cdhd::master
