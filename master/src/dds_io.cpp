// DDS edge of the master process: loop types <-> wire types.
#include "cdhd/master/dds_io.hpp"

#include <fastdds/rtps/common/InstanceHandle.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <functional>
#include <thread>

#include "cdhd/common/stream_qos.hpp"
#include "cdhd/common/topics.hpp"

namespace cdhd::master {

namespace topics = common::topics;

namespace {
common::ReaderOptions<::cdhd::OperatingStateCommand> command_options() {
  common::ReaderOptions<::cdhd::OperatingStateCommand> o;
  o.queue_depth = 16;
  return o;
}
common::ReaderOptions<::cdhd::ForceCommand> force_options(
    const common::StreamQos& qos, const LoopConfig& config,
    std::function<void(std::uint32_t)> on_unknown,
    std::function<void(std::size_t, const eprosima::fastrtps::rtps::InstanceHandle_t&)>
        on_competing,
    std::function<bool(std::size_t, const eprosima::fastrtps::rtps::InstanceHandle_t&)> admit) {
  common::ReaderOptions<::cdhd::ForceCommand> o;
  double hold_s = 0.0;
  for (const SourceConfig& s : config.sources) {
    o.expected_keys.push_back(s.id);
    hold_s = std::max(hold_s, s.hold_s);
  }
  // An owner silent beyond the hold time is already fading out: a writer then writing its
  // id is its restart (the arbiter fades the new one in once the old one is at zero).
  o.owner_timeout = std::chrono::nanoseconds(static_cast<std::int64_t>(hold_s * 1e9));
  o.on_unknown_key = std::move(on_unknown);
  o.on_competing = std::move(on_competing);
  o.admit_owner = std::move(admit);
  return qos.reader_options(std::move(o));
}
std::array<std::string, kMaxSources> identities_of(const LoopConfig& config) {
  std::array<std::string, kMaxSources> out{};
  for (std::size_t i = 0; i < config.sources.size() && i < out.size(); ++i)
    out[i] = config.sources[i].identity;
  return out;
}
common::WriterOptions threaded(std::size_t handoff_depth) {
  common::WriterOptions o;
  o.publisher_thread = true;
  o.handoff_depth = handoff_depth;
  return o;
}

}  // namespace

namespace dds = eprosima::fastdds::dds;

/// A reader of <dev>/status that requests the least (best effort, volatile, no deadline,
/// automatic liveliness) so that every status writer matches it, whatever its profile; it
/// counts the matched writers of OTHER participants (GUID prefix not ours). Data is not read.
class DdsIo::MasterWatch final : public dds::DataReaderListener {
 public:
  MasterWatch(common::Participant& participant, const std::string& topic_name,
              std::atomic<int>& current, std::atomic<int>& seen)
      : participant_(participant),
        own_(participant.native().guid().guidPrefix),
        current_(current),
        seen_(seen) {
    auto& topic = participant_.topic<::cdhd::DeviceStatus>(topic_name);
    dds::DataReaderQos qos = dds::DATAREADER_QOS_DEFAULT;
    qos.reliability().kind = dds::BEST_EFFORT_RELIABILITY_QOS;
    qos.durability().kind = dds::VOLATILE_DURABILITY_QOS;
    qos.history().kind = dds::KEEP_LAST_HISTORY_QOS;
    qos.history().depth = 1;
    qos.liveliness().kind = dds::AUTOMATIC_LIVELINESS_QOS;
    qos.liveliness().lease_duration = eprosima::fastrtps::c_TimeInfinite;
    qos.deadline().period = eprosima::fastrtps::c_TimeInfinite;
    reader_ = participant_.subscriber().create_datareader(&topic, qos, this,
                                                          dds::StatusMask::subscription_matched());
    if (reader_ == nullptr) {
      throw common::DdsError("DDS topic '" + topic_name + "'",
                             "cannot create the second-master watch (a DataReader)");
    }
  }
  ~MasterWatch() override {
    // set_listener(nullptr) does not wait for a callback that already has the listener: the
    // gate does (common/dds.hpp CallbackGate), so none runs on the members that go next.
    reader_->set_listener(nullptr);
    gate_.close();
    participant_.subscriber().delete_datareader(reader_);
  }
  MasterWatch(const MasterWatch&) = delete;
  MasterWatch& operator=(const MasterWatch&) = delete;

  void on_subscription_matched(dds::DataReader*, const dds::SubscriptionMatchedStatus& s) override {
    const common::detail::CallbackGate::Pass pass(gate_);
    if (!pass) return;
    const eprosima::fastrtps::rtps::GUID_t writer =
        eprosima::fastrtps::rtps::iHandle2GUID(s.last_publication_handle);
    if (writer.guidPrefix == own_) return;  // our own status writer
    std::lock_guard<std::mutex> lock(mutex_);
    if (s.current_count_change > 0) {
      writers_.push_back(writer);
      if (std::find(seen_prefixes_.begin(), seen_prefixes_.end(), writer.guidPrefix) ==
          seen_prefixes_.end()) {
        seen_prefixes_.push_back(writer.guidPrefix);
      }
    } else if (s.current_count_change < 0) {
      const auto it = std::find(writers_.begin(), writers_.end(), writer);
      if (it != writers_.end()) writers_.erase(it);
    }
    std::vector<eprosima::fastrtps::rtps::GuidPrefix_t> now;
    for (const auto& w : writers_) {
      if (std::find(now.begin(), now.end(), w.guidPrefix) == now.end()) now.push_back(w.guidPrefix);
    }
    current_.store(static_cast<int>(now.size()), std::memory_order_relaxed);
    seen_.store(static_cast<int>(seen_prefixes_.size()), std::memory_order_relaxed);
  }

 private:
  common::Participant& participant_;
  eprosima::fastrtps::rtps::GuidPrefix_t own_;
  std::atomic<int>& current_;
  std::atomic<int>& seen_;
  dds::DataReader* reader_ = nullptr;
  common::detail::CallbackGate gate_;  // on_subscription_matched
  std::mutex mutex_;
  std::vector<eprosima::fastrtps::rtps::GUID_t> writers_;              // under mutex_
  std::vector<eprosima::fastrtps::rtps::GuidPrefix_t> seen_prefixes_;  // under mutex_
};

DdsIo::DdsIo(common::Participant& participant, const std::string& device_name,
             const LoopConfig& config, std::uint32_t device_id, bool light_streams)
    : device_(device_name),
      device_id_(device_id != 0 ? device_id : msg::device_id_for(device_name)),
      source_count_(static_cast<int>(config.sources.size())),
      participant_(participant),
      identities_(identities_of(config)),
      pose_writer_(participant, topics::topic_name(device_name, topics::kMeasuredCp),
                   common::stream_qos(light_streams, topics::kMeasuredCp).writer_profile,
                   threaded(kPoseHandoffDepth)),
      status_writer_(participant, topics::topic_name(device_name, topics::kStatus),
                     topics::kStatus.writer_profile, threaded(4)),
      state_writer_(participant, topics::topic_name(device_name, topics::kOperatingState),
                    topics::kOperatingState.writer_profile, threaded(16)),
      force_reader_(
          participant, topics::topic_name(device_name, topics::kServoCf),
          common::stream_qos(light_streams, topics::kServoCf).reader_profile,
          force_options(
              common::stream_qos(light_streams, topics::kServoCf), config,
              [this](std::uint32_t id) { unknown_source(id); },
              [this](std::size_t slot, const eprosima::fastrtps::rtps::InstanceHandle_t& w) {
                competing_writer(slot, w);
              },
              [this](std::size_t slot, const eprosima::fastrtps::rtps::InstanceHandle_t& w) {
                return admit_writer(slot, w);
              })),
      command_reader_(participant, topics::topic_name(device_name, topics::kStateCommand),
                      topics::kStateCommand.reader_profile, command_options()) {
  slots_.fill(-1);
  for (int i = 0; i < source_count_; ++i) source_ids_[i] = config.sources[i].id;
  pose_msg_.device_id = device_id_;
  status_msg_.device_id = device_id_;
  state_msg_.device_id = device_id_;
  master_watch_ =
      std::make_unique<MasterWatch>(participant, topics::topic_name(device_name, topics::kStatus),
                                    foreign_masters_, foreign_masters_seen_);
}

DdsIo::~DdsIo() = default;

void DdsIo::unknown_source(std::uint32_t id) {
  std::lock_guard<std::mutex> lock(unknown_mutex_);
  if (unknown_ids_.size() >= kMaxUnknownIds) return;
  if (std::find(unknown_ids_.begin(), unknown_ids_.end(), id) == unknown_ids_.end())
    unknown_ids_.push_back(id);
}

void DdsIo::competing_writer(std::size_t slot,
                             const eprosima::fastrtps::rtps::InstanceHandle_t& writer) {
  if (slot >= static_cast<std::size_t>(source_count_)) return;
  const std::uint32_t id = source_ids_[slot];  // expected key i owns slot i
  const std::string guid = common::detail::guid_string(writer);
  {
    std::lock_guard<std::mutex> lock(unknown_mutex_);
    for (const CompetingWriter& c : competing_)
      if (c.source_id == id && c.writer == guid) return;
    if (competing_.size() >= kMaxCompetingWriters) return;
    competing_.push_back({id, guid});
  }
  spdlog::warn(
      "force source id {}: a second writer ({}) writes this id beside its owner: its samples "
      "are refused and the source is held, then faded out while it writes",
      id, guid);
}

bool DdsIo::admit_writer(std::size_t slot,
                         const eprosima::fastrtps::rtps::InstanceHandle_t& writer) {
  if (slot >= static_cast<std::size_t>(source_count_) || identities_[slot].empty() ||
      !participant_.secure()) {
    return true;
  }
  const std::string subject =
      participant_.subject_of(eprosima::fastrtps::rtps::iHandle2GUID(writer).guidPrefix);
  if (common::Participant::common_name(subject) == identities_[slot]) return true;
  const std::uint32_t id = source_ids_[slot];
  const std::string guid = common::detail::guid_string(writer);
  {
    std::lock_guard<std::mutex> lock(unknown_mutex_);
    for (const UnauthorisedWriter& u : unauthorised_)
      if (u.source_id == id && u.writer == guid) return false;
    if (unauthorised_.size() >= kMaxCompetingWriters) return false;
    unauthorised_.push_back({id, guid, subject});
  }
  spdlog::warn(
      "force source id {}: writer {} of identity '{}' may not write it (only CN={}): its "
      "samples are refused and counted",
      id, guid, subject.empty() ? "unknown" : subject, identities_[slot]);
  return false;
}

std::vector<DdsIo::UnauthorisedWriter> DdsIo::unauthorised_writers() const {
  std::lock_guard<std::mutex> lock(unknown_mutex_);
  return unauthorised_;
}

std::vector<DdsIo::CompetingWriter> DdsIo::competing_writers() const {
  std::lock_guard<std::mutex> lock(unknown_mutex_);
  return competing_;
}

std::vector<std::uint32_t> DdsIo::unknown_source_ids() const {
  std::lock_guard<std::mutex> lock(unknown_mutex_);
  return unknown_ids_;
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
  status_msg_.counters.refused_unknown_instances = force_reader_.unknown_keys();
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
  l.competing = s.competing;
  l.last_competing_ns = static_cast<std::int64_t>(s.last_competing_ns);
  l.owner_changes = s.owner_changes;
  return l;
}

bool DdsIo::pop_command(msg::OperatingStateCommand& out) noexcept {
  while (command_reader_.pop(out)) {
    if (out.device_id == device_id_) return true;
    ++foreign_commands_;  // addressed to another device on this topic
  }
  return false;
}

bool DdsIo::wait_for_matched_sources(int writers, std::chrono::milliseconds timeout) const {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  if (!force_reader_.wait_for_matched(writers, timeout)) return false;
  const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
      deadline - std::chrono::steady_clock::now());
  return pose_writer_.wait_for_matched(writers, std::max(left, std::chrono::milliseconds(1)));
}

int DdsIo::delivering_sources() const noexcept {
  int n = 0;
  for (int i = 0; i < source_count_; ++i) {
    const int k = force_reader_.find_slot(source_ids_[i]);
    if (k >= 0 && force_reader_.slot_status(static_cast<std::size_t>(k)).received > 0) ++n;
  }
  return n;
}

bool DdsIo::wait_for_sources(int sources, std::chrono::milliseconds timeout) const {
  // Matching is not delivering (Fast DDS 2.9 matches a peer whose data representation we
  // cannot read): count the configured sources whose slot holds a valid sample.
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (delivering_sources() < sources) {
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return true;
}

std::uint64_t DdsIo::poses_superseded() const noexcept {
  return pose_writer_.stats().superseded;
}

std::vector<TopicCounters> DdsIo::traffic() const {
  std::vector<TopicCounters> out;
  const auto writer = [&](const auto& w) {
    const common::WriterStats s = w.stats();
    TopicCounters t;
    t.topic = w.topic_name();
    t.writer = true;
    t.posted = s.posted;
    t.sent = s.sent;
    t.superseded = s.superseded;
    t.write_failures = s.failed;
    t.deadline_missed = s.deadline_missed;
    t.matched = s.matched;
    out.push_back(t);
  };
  writer(pose_writer_);
  writer(status_writer_);
  writer(state_writer_);
  for (int i = 0; i < source_count_; ++i) {  // the configured sources only
    TopicCounters t;
    t.topic = force_reader_.topic_name() + "[" + std::to_string(source_ids_[i]) + "]";
    const int k = force_reader_.find_slot(source_ids_[i]);
    if (k >= 0) {
      const common::SlotStatus s = force_reader_.slot_status(static_cast<std::size_t>(k));
      t.received = s.received;
      t.lost_on_wire = s.lost;
      t.deadline_missed = s.deadline_missed;
    }
    t.matched = force_reader_.matched();
    out.push_back(t);
  }
  const common::ReaderStats c = command_reader_.stats();
  TopicCounters t;
  t.topic = command_reader_.topic_name();
  t.received = c.received;
  t.lost_on_wire = c.lost;
  t.queue_full = c.queue_full;
  t.matched = c.matched;
  out.push_back(t);
  return out;
}

}  // namespace cdhd::master
