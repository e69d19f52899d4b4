#pragma once
// The master's DDS edge: LoopIo over the common DDS layer. Publishes <dev>/measured_cp every
// cycle, <dev>/status at the status rate, <dev>/operating_state on change (transient local),
// reads <dev>/servo_cf (keyed per source) and queues <dev>/state_command.
//
// Construct from a normal-priority thread BEFORE the loop thread raises its priority (Fast
// DDS threads inherit the creator's scheduling). The loop-side members are real-time safe:
// they only post to the writers' publisher threads and read lock-free slots.

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "cdhd/common/dds.hpp"
#include "cdhd/master/haptic_loop.hpp"
#include "cdhd/master/loop_types.hpp"

namespace cdhd::master {

/// Traffic of one topic, for the summary.
struct TopicCounters {
  std::string topic;
  std::uint64_t sent = 0;
  std::uint64_t received = 0;
  std::uint64_t lost = 0;  // from sequence gaps (readers) or failed writes (writers)
  std::uint64_t deadline_missed = 0;
  std::int32_t matched = 0;
};

class DdsIo final : public LoopIo {
 public:
  /// Creates the writers and readers of the device `device_name` for the configured sources.
  /// `light_streams`: the cdhd.stream.light profiles for measured_cp and servo_cf, with the
  /// 2 ms deadline enforced by the reader layer instead of DDS.
  DdsIo(common::Participant& participant, const std::string& device_name, const LoopConfig& config,
        std::uint32_t device_id = 0, bool light_streams = false);

  // LoopIo (loop thread, real-time safe).
  std::uint64_t post_pose(const msg::PoseGrasp& pose) noexcept override;
  void post_state(const msg::OperatingState& state) noexcept override;
  void post_status(const msg::DeviceStatus& status) noexcept override;
  bool read_force(int index, ReceivedForce& out) noexcept override;
  [[nodiscard]] SourceLink link(int index) noexcept override;
  bool pop_command(msg::OperatingStateCommand& out) noexcept override;

  /// Configure time: waits until `writers` servo_cf writers and as many pose readers matched.
  bool wait_for_sources(int writers, std::chrono::milliseconds timeout) const;
  /// Poses handed to the publisher thread but superseded before it sent them (any thread).
  [[nodiscard]] std::uint64_t poses_superseded() const noexcept;
  /// Traffic per topic (any thread).
  [[nodiscard]] std::vector<TopicCounters> traffic() const;
  /// State commands addressed to another device id (ignored).
  [[nodiscard]] std::uint64_t foreign_commands() const noexcept { return foreign_commands_; }

 private:
  [[nodiscard]] int slot(int index) noexcept;

  std::string device_;
  std::uint32_t device_id_;
  int source_count_;
  std::array<std::uint32_t, kMaxSources> source_ids_{};
  std::array<int, kMaxSources> slots_{};
  common::Writer<::cdhd::PoseGrasp> pose_writer_;
  common::Writer<::cdhd::DeviceStatus> status_writer_;
  common::Writer<::cdhd::OperatingState> state_writer_;
  common::Reader<::cdhd::ForceCommand> force_reader_;
  common::Reader<::cdhd::OperatingStateCommand> command_reader_;
  common::msg::PoseGrasp pose_msg_{};
  common::msg::DeviceStatus status_msg_{};
  common::msg::OperatingState state_msg_{};
  std::uint64_t foreign_commands_ = 0;
};

}  // namespace cdhd::master
