// DDS edge of the master process: loop types <-> wire types.
#include "cdhd/master/dds_io.hpp"

#include <thread>

#include "cdhd/common/topics.hpp"

namespace cdhd::master {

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

}  // namespace

DdsIo::DdsIo(common::Participant& participant, const std::string& device_name,
             const LoopConfig& config, std::uint32_t device_id, bool light_streams)
    : device_(device_name),
      device_id_(device_id),
      source_count_(static_cast<int>(config.sources.size())),
      pose_writer_(
          participant, topics::topic_name(device_name, topics::kMeasuredCp),
          light_streams ? topics::kLightStreamWriterProfile : topics::kMeasuredCp.writer_profile,
          threaded()),
      status_writer_(participant, topics::topic_name(device_name, topics::kStatus),
                     topics::kStatus.writer_profile, threaded()),
      state_writer_(participant, topics::topic_name(device_name, topics::kOperatingState),
                    topics::kOperatingState.writer_profile, threaded()),
      force_reader_(
          participant, topics::topic_name(device_name, topics::kServoCf),
          light_streams ? topics::kLightStreamReaderProfile : topics::kServoCf.reader_profile,
          force_options(light_streams)),
      command_reader_(participant, topics::topic_name(device_name, topics::kStateCommand),
                      topics::kStateCommand.reader_profile, command_options()) {
  slots_.fill(-1);
  for (int i = 0; i < source_count_; ++i) source_ids_[i] = config.sources[i].id;
  pose_msg_.device_id = device_id_;
  status_msg_.device_id = device_id_;
  state_msg_.device_id = device_id_;
}

std::uint64_t DdsIo::post_pose(const msg::PoseGrasp& p) noexcept {
  pose_msg_ = p;
  pose_msg_.device_id = device_id_;
  return pose_writer_.post(pose_msg_);
}

void DdsIo::post_state(const msg::OperatingState& s) noexcept {
  state_msg_ = s;
  state_msg_.device_id = device_id_;
  (void)state_writer_.post(state_msg_);
}

void DdsIo::post_status(const msg::DeviceStatus& st) noexcept {
  status_msg_ = st;
  status_msg_.device_id = device_id_;
  std::uint64_t liveliness_lost = 0;
  for (int i = 0; i < source_count_; ++i) {
    const int k = slots_[i];
    if (k >= 0)
      liveliness_lost += force_reader_.slot_status(static_cast<std::size_t>(k)).liveliness_lost;
  }
  status_msg_.counters.liveliness_lost = liveliness_lost;
  (void)status_writer_.post(status_msg_);
}

int DdsIo::slot(int index) noexcept {
  if (slots_[index] < 0) slots_[index] = force_reader_.find_slot(source_ids_[index]);
  return slots_[index];
}

bool DdsIo::read_force(int index, ReceivedForce& out) noexcept {
  const int k = slot(index);
  if (k < 0) return false;
  if (!force_reader_.read(static_cast<std::size_t>(k), out.command)) return false;
  out.rx_ns = static_cast<std::int64_t>(
      force_reader_.slot_status(static_cast<std::size_t>(k)).last_receive_ns);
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

bool DdsIo::pop_command(msg::OperatingStateCommand& out) noexcept {
  while (command_reader_.pop(out)) {
    if (out.device_id == device_id_) return true;
    ++foreign_commands_;  // addressed to another device on this topic
  }
  return false;
}

bool DdsIo::wait_for_sources(int writers, std::chrono::milliseconds timeout) const {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  if (!force_reader_.wait_for_matched(writers, timeout)) return false;
  const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
      deadline - std::chrono::steady_clock::now());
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
