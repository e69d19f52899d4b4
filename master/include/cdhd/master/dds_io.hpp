#pragma once
// The master's DDS edge: LoopIo over the common DDS layer. Publishes <dev>/measured_cp every
// cycle, <dev>/status at the status rate, <dev>/operating_state on change (transient local),
// reads <dev>/servo_cf (keyed per source) and queues <dev>/state_command.
//
// The configured source ids own their servo_cf slots: samples of any other source id are
// refused by a key filter before Fast DDS stores them (no instance, bounded memory), counted
// (unknown_sources(); refused_unknown_instances in the status). One writer owns each id: a
// second writer's samples are refused, counted and logged (competing_writers()). Every sample it
// publishes carries the device id; state commands for another device id are ignored. It watches
// <dev>/status for writers of OTHER participants: another master on this device (foreign_master(),
// foreign_masters()).
//
// Construct from a normal-priority thread BEFORE the loop thread raises its priority (Fast
// DDS threads inherit the creator's scheduling). The loop-side members are real-time safe:
// they only post to the writers' publisher threads and read lock-free slots.

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "cdhd/common/dds.hpp"
#include "cdhd/common/topics.hpp"
#include "cdhd/master/haptic_loop.hpp"
#include "cdhd/master/loop_types.hpp"

namespace cdhd::master {

/// Traffic of one topic, for the summary. Losses are named for where they happen: a writer's
/// samples superseded in the hand-off to its publisher thread (never sent) or refused by
/// DataWriter::write; a reader's samples lost on the wire (sequence gaps it saw) or dropped
/// because its queue was full.
struct TopicCounters {
  std::string topic;
  bool writer = false;               // this process writes the topic
  std::uint64_t posted = 0;          // writers: handed to the publisher thread
  std::uint64_t sent = 0;            // writers: DataWriter::write succeeded
  std::uint64_t superseded = 0;      // writers: superseded before sending (hand-off)
  std::uint64_t write_failures = 0;  // writers: DataWriter::write failed
  std::uint64_t received = 0;        // readers: valid samples
  std::uint64_t lost_on_wire = 0;    // readers: missing from the writers' sequences
  std::uint64_t queue_full = 0;      // readers: dropped, the reader's queue was full
  std::uint64_t deadline_missed = 0;
  std::int32_t matched = 0;
};

class DdsIo final : public LoopIo {
 public:
  /// Creates the writers and readers of the device `device_name` for the configured sources;
  /// `device_id` 0: msg::device_id_for(device_name), as the nodes bound to that device derive it.
  /// `light_streams`: the cdhd.stream.light profiles for measured_cp and servo_cf, with the
  /// 2 ms deadline enforced by the reader layer instead of DDS.
  /// `device_id`: stamped on every published sample; state commands must carry it.
  DdsIo(common::Participant& participant, const std::string& device_name, const LoopConfig& config,
        std::uint32_t device_id = 0, bool light_streams = false);
  ~DdsIo() override;
  DdsIo(const DdsIo&) = delete;
  DdsIo& operator=(const DdsIo&) = delete;

  // LoopIo (loop thread, real-time safe).
  std::uint64_t post_pose(const msg::PoseGrasp& pose) noexcept override;
  void post_state(const msg::OperatingState& state) noexcept override;
  void post_status(const msg::DeviceStatus& status) noexcept override;
  bool read_force(int index, ReceivedForce& out) noexcept override;
  [[nodiscard]] SourceLink link(int index) noexcept override;
  bool pop_command(msg::OperatingStateCommand& out) noexcept override;
  /// Lock-free: a writer of another participant is matched on <dev>/status.
  [[nodiscard]] bool foreign_master() noexcept override {
    return foreign_masters_.load(std::memory_order_relaxed) > 0;
  }

  /// Configure time: waits until `writers` servo_cf writers and as many pose readers matched
  /// (discovery only: a matched writer may deliver nothing readable).
  bool wait_for_matched_sources(int writers, std::chrono::milliseconds timeout) const;
  /// Waits until `sources` configured sources each delivered at least one valid sample
  /// (sources answering poses need the loop running). False on timeout.
  bool wait_for_sources(int sources, std::chrono::milliseconds timeout) const;
  /// Configured sources that delivered at least one valid sample (any thread).
  [[nodiscard]] int delivering_sources() const noexcept;
  /// servo_cf samples of source ids not in the config (dropped), and the newest such id.
  [[nodiscard]] std::uint64_t unknown_sources() const noexcept {
    return force_reader_.unknown_keys();
  }
  [[nodiscard]] std::uint32_t last_unknown_source() const noexcept {
    return force_reader_.stats().last_unknown_key;
  }
  /// The distinct unknown source ids seen (the first kMaxUnknownIds), any thread.
  [[nodiscard]] std::vector<std::uint32_t> unknown_source_ids() const;
  static constexpr std::size_t kMaxUnknownIds = 64;
  /// A writer refused as a second writer of a configured source id (its GUID).
  struct CompetingWriter {
    std::uint32_t source_id = 0;
    std::string writer;
  };
  /// The distinct competing writers seen (the first kMaxCompetingWriters), any thread; each
  /// was logged once, as a warning naming the id and the GUID, when its first sample came.
  [[nodiscard]] std::vector<CompetingWriter> competing_writers() const;
  static constexpr std::size_t kMaxCompetingWriters = 16;
  /// A writer refused for configured source id `source_id` because its identity (DDS
  /// Security) is not SourceConfig::identity: its GUID and the subject it announced.
  struct UnauthorisedWriter {
    std::uint32_t source_id = 0;
    std::string writer;
    std::string subject;
  };
  /// The distinct such writers (the first kMaxCompetingWriters), any thread; each logged once.
  [[nodiscard]] std::vector<UnauthorisedWriter> unauthorised_writers() const;
  /// Samples of such writers for configured source `index` (any thread).
  [[nodiscard]] std::uint64_t unauthorised_samples(int index) const noexcept {
    return force_reader_.slot_status(static_cast<std::size_t>(index)).unauthorised;
  }
  /// The GUID of the writer that owns configured source `index` (empty: none yet).
  [[nodiscard]] std::string source_owner(int index) const {
    return force_reader_.writers(static_cast<std::size_t>(index)).first;
  }
  /// Other participants currently writing <dev>/status (another master on this device).
  [[nodiscard]] int foreign_masters() const noexcept {
    return foreign_masters_.load(std::memory_order_relaxed);
  }
  /// Other participants that wrote <dev>/status at any time during the run.
  [[nodiscard]] int foreign_masters_seen() const noexcept {
    return foreign_masters_seen_.load(std::memory_order_relaxed);
  }
  [[nodiscard]] std::uint32_t device_id() const noexcept { return device_id_; }
  /// Poses handed to the publisher thread but superseded before it sent them (any thread).
  [[nodiscard]] std::uint64_t poses_superseded() const noexcept;
  /// Depth of the pose hand-off queue to the publisher thread (why 32: topics.hpp; the same
  /// constant as cdhd-bench's, so that the bench hands off like the master).
  static constexpr std::size_t kPoseHandoffDepth = common::topics::kPoseHandoffDepth;
  /// Matched readers of <dev>/measured_cp and writers of <dev>/servo_cf (any thread).
  [[nodiscard]] std::int32_t pose_readers() const noexcept { return pose_writer_.matched(); }
  [[nodiscard]] std::int32_t force_writers() const noexcept { return force_reader_.matched(); }
  /// Traffic per topic (any thread).
  [[nodiscard]] std::vector<TopicCounters> traffic() const;
  /// State commands addressed to another device id (ignored).
  [[nodiscard]] std::uint64_t foreign_commands() const noexcept { return foreign_commands_; }

 private:
  class MasterWatch;
  [[nodiscard]] int slot(int index) noexcept;
  void unknown_source(std::uint32_t id);
  void competing_writer(std::size_t slot, const eprosima::fastrtps::rtps::InstanceHandle_t& w);
  bool admit_writer(std::size_t slot, const eprosima::fastrtps::rtps::InstanceHandle_t& w);

  std::string device_;
  std::uint32_t device_id_;
  int source_count_;
  std::array<std::uint32_t, kMaxSources> source_ids_{};
  std::array<int, kMaxSources> slots_{};
  // Before the readers: their DDS-thread callbacks use these.
  std::atomic<int> foreign_masters_{0}, foreign_masters_seen_{0};
  mutable std::mutex unknown_mutex_;
  std::vector<std::uint32_t> unknown_ids_;        // under unknown_mutex_
  std::vector<CompetingWriter> competing_;        // under unknown_mutex_
  std::vector<UnauthorisedWriter> unauthorised_;  // under unknown_mutex_
  common::Participant& participant_;
  std::array<std::string, kMaxSources> identities_{};  // SourceConfig::identity per slot
  common::Writer<::cdhd::PoseGrasp> pose_writer_;
  common::Writer<::cdhd::DeviceStatus> status_writer_;
  common::Writer<::cdhd::OperatingState> state_writer_;
  common::Reader<::cdhd::ForceCommand> force_reader_;
  common::Reader<::cdhd::OperatingStateCommand> command_reader_;
  common::msg::PoseGrasp pose_msg_{};
  common::msg::DeviceStatus status_msg_{};
  common::msg::OperatingState state_msg_{};
  std::uint64_t foreign_commands_ = 0;
  std::unique_ptr<MasterWatch> master_watch_;
};

}  // namespace cdhd::master
