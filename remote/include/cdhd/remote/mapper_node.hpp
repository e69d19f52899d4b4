#pragma once
// The slave-robot mapper node (`cdhd-mapper`): the Mapper (mapper.hpp) on the loop thread,
// fed from DDS.
//
//   reads  <device>/measured_cp (PoseGrasp), <robot>/measured_cp (RobotPose),
//          <robot>/measured_cf (RobotWrench)
//   writes <robot>/servo_cp (RobotPose, every cycle once a robot pose is known),
//          <device>/servo_cf (ForceCommand keyed by source_id: one answer per new master
//          pose, echoing its seq and stamp, so that the master measures the round trip),
//          <name>/status (NodeStatus, kind kMapper, posted from the loop at status_rate_hz)
//
// The cycle (common::CyclicTask, run by common::LoopThread) only reads the readers' latest
// values and posts to the writers' publisher threads: no heap, no lock, no log.
//
// Measured here: the age of each new master pose at the cycle that consumes it (wire stamp ->
// CLOCK_REALTIME at the cycle, one host), the pose -> answer latency (pose stamp -> servo_cf
// post; the NodeStatus round trip fields), and the age of each new robot sample. The robot's
// own servo_cp -> measured_cp round trip is not measurable without a field on measured_cp
// naming the servo_cp it applied (see docs/remote.md).

#include <array>
#include <atomic>
#include <cdhd/common/dds.hpp>
#include <cdhd/common/histogram.hpp>
#include <cdhd/common/loop_thread.hpp>
#include <cdhd/common/realtime.hpp>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "cdhd/remote/mapper.hpp"

namespace cdhd::remote {

struct MapperNodeConfig {
  std::string device = "cdhd";  // master device name (topic prefix)
  std::string robot = "psm1";   // robot name (topic prefix)
  std::string name = "mapper";  // node name (<name>/status)
  std::uint32_t device_id = 0;  // 0: common::msg::device_id_for(device)
  std::uint32_t robot_id = 0;   // 0: device_id_for(robot)
  std::uint32_t source_id = 2;  // key of our servo_cf instance
  double rate_hz = 1000.0;
  double status_rate_hz = 50.0;
  bool light_qos = false;  // cdhd.stream.light profiles on every 1 kHz stream
  /// A new master pose (and a robot state that a pose's answer waits for) starts a cycle at
  /// once (common::LoopWake, loop_thread.hpp); false: fixed-rate cycles.
  bool wake_on_pose = true;
  /// The DDS thread that receives a new master pose or robot wrench runs the cycle itself
  /// (CyclicTask::run_cycle_here) and writes servo_cp / servo_cf at once: no thread hand-off
  /// on the way through the node; the loop thread runs the cycles while the inputs pause.
  bool answer_on_receipt = true;
  /// A master pose is answered (servo_cf) when the robot state answering the servo_cp sent
  /// for it arrives, so that the force answers this pose; at the latest this long after the
  /// pose (or at the next pose), then with the newest force. 0: at once, with the force of
  /// the newest robot state (which answers an older pose). [0, 1 ms]: with poses every
  /// period, answers stay less than period + wait apart (the 2 ms servo_cf deadline).
  double robot_answer_wait_s = 0.001;
  common::RealtimeOptions realtime{.priority = 0, .lock_memory = false, .spin_us = 0};
  MapperConfig mapping;

  /// Throws common::ConfigError naming the field.
  void validate() const;
  /// Reads a YAML file (deploy/remote/mapper.yaml): every key ranged, errors name the field.
  static MapperNodeConfig load(const std::string& path);
  static MapperNodeConfig parse(const std::string& yaml_text, const std::string& origin);
  /// Markdown table of the keys (for --help and docs).
  static std::string describe();
};

/// Latency histograms: 5 µs bins up to 50 ms.
using LatencyHistogram = common::DurationHistogram<10000, 5000>;

/// Snapshot of the node for logs and tests (any thread).
struct MapperNodeStats {
  common::msg::NodeState state = common::msg::NodeState::kStarting;
  std::uint32_t flags = 0;
  std::uint64_t cycles = 0;
  std::uint64_t master_poses = 0;    // new master poses consumed by the loop
  std::uint64_t robot_poses = 0;     // new robot measured_cp consumed
  std::uint64_t robot_wrenches = 0;  // new robot measured_cf consumed
  std::uint64_t answers = 0;         // servo_cf posted
  std::uint64_t commands = 0;        // servo_cp posted
  std::uint64_t foreign = 0;         // samples of another device / robot id (ignored)
  std::uint64_t rejected = 0;        // malformed samples (non-finite, bad quaternion)
  std::uint64_t engagements = 0, clutches = 0, alignments = 0, presence_losses = 0;
  std::uint64_t master_losses = 0, robot_losses = 0;
  std::uint64_t holding_cycles = 0;  // cycles in HOLDING
  std::uint64_t overruns = 0;
};

class MapperNode final : public common::CyclicTask {
 public:
  /// Configure time: validates, creates readers and writers on `participant`.
  MapperNode(common::Participant& participant, MapperNodeConfig config);
  ~MapperNode() override;
  MapperNode(const MapperNode&) = delete;
  MapperNode& operator=(const MapperNode&) = delete;

  void activate(std::int64_t now_ns) noexcept override;
  void cycle(std::int64_t now_ns, const common::msg::LoopTiming& timing) noexcept override;
  void deactivate(std::int64_t now_ns) noexcept override;
  /// The master pose wake-up (MapperNodeConfig::wake_on_pose), or nullptr.
  common::LoopWake* wake() noexcept override { return config_.wake_on_pose ? &wake_ : nullptr; }

  /// Configure time: waits until the master pose and the robot streams are matched.
  bool wait_for_peers(std::chrono::milliseconds timeout) const;

  [[nodiscard]] MapperNodeStats stats() const noexcept;
  [[nodiscard]] const MapperNodeConfig& config() const noexcept { return config_; }
  [[nodiscard]] std::uint32_t device_id() const noexcept { return device_id_; }
  [[nodiscard]] std::uint32_t robot_id() const noexcept { return robot_id_; }

  // Valid while the loop is not running (after LoopThread::join).
  [[nodiscard]] const Mapper& mapper() const noexcept { return mapper_; }
  [[nodiscard]] const MapperOutput& last_output() const noexcept { return out_; }
  [[nodiscard]] const LatencyHistogram& master_pose_age() const noexcept { return pose_age_; }
  [[nodiscard]] const LatencyHistogram& answer_latency() const noexcept { return answer_; }
  [[nodiscard]] const LatencyHistogram& robot_sample_age() const noexcept { return robot_age_; }
  [[nodiscard]] common::ReaderStats master_reader_stats() const noexcept;
  [[nodiscard]] common::ReaderStats robot_pose_reader_stats() const noexcept;
  [[nodiscard]] common::ReaderStats robot_wrench_reader_stats() const noexcept;
  [[nodiscard]] common::WriterStats servo_cp_writer_stats() const noexcept;
  [[nodiscard]] common::WriterStats servo_cf_writer_stats() const noexcept;

 private:
  void post_status(std::int64_t now_ns, const common::msg::LoopTiming& timing) noexcept;

  MapperNodeConfig config_;
  std::uint32_t device_id_ = 0, robot_id_ = 0, node_id_ = 0;
  Mapper mapper_;
  common::LoopWake wake_;  // notified by master_reader_ (declared before it)
  std::unique_ptr<common::Reader<cdhd::PoseGrasp>> master_reader_;
  std::unique_ptr<common::Reader<cdhd::RobotPose>> robot_pose_reader_;
  std::unique_ptr<common::Reader<cdhd::RobotWrench>> robot_wrench_reader_;
  std::unique_ptr<common::Writer<cdhd::RobotPose>> servo_cp_writer_;
  std::unique_ptr<common::Writer<cdhd::ForceCommand>> servo_cf_writer_;
  std::unique_ptr<common::Writer<cdhd::NodeStatus>> status_writer_;

  // Loop thread only.
  common::msg::PoseGrasp pose_{};
  common::msg::RobotPose robot_pose_{};
  common::msg::RobotWrench robot_wrench_{};
  common::msg::RobotPose servo_cp_{};
  common::msg::ForceCommand answer_cmd_{};
  common::msg::NodeStatus status_{};
  MapperOutput out_{};
  LatencyHistogram pose_age_, answer_, robot_age_;
  std::int64_t period_ns_ = 1000000, status_period_ns_ = 20000000;
  std::int64_t last_servo_ns_ = 0, last_status_ns_ = 0;
  // servo_cf for the pending master pose, with the newest force.
  void answer() noexcept;

  std::uint64_t pending_answer_seq_ = 0, pending_answer_stamp_ = 0;
  std::uint64_t pending_servo_seq_ = 0;  // servo_cp sent for the pending pose (0: none)
  std::int64_t pending_since_ns_ = 0;
  std::int64_t answer_wait_ns_ = 0;
  bool answer_pending_ = false;
  // servo_cp seq -> stamp of the newest master pose when that servo_cp was posted, so that
  // an answer can say which pose the robot state behind its force answers
  // (ForceCommand::origin_stamp_ns). Fixed ring: older servo_cp than kOriginRing cycles are
  // not known (origin 0).
  static constexpr std::size_t kOriginRing = 256;
  struct OriginEntry {
    std::uint64_t servo_seq = 0, pose_stamp_ns = 0;
  };
  std::array<OriginEntry, kOriginRing> origin_{};
  std::uint64_t master_stamp_ns_ = 0;    // newest accepted master pose
  std::uint64_t robot_command_seq_ = 0;  // servo_cp seq the newest robot wrench answers

  // Published to other threads (relaxed atomics, written by the loop).
  std::atomic<std::uint32_t> state_{0}, flags_{0};
  std::atomic<std::uint64_t> cycles_{0}, master_poses_{0}, robot_poses_{0}, robot_wrenches_{0},
      answers_{0}, commands_{0}, foreign_{0}, rejected_{0}, engagements_{0}, clutches_{0},
      alignments_{0}, presence_losses_{0}, master_losses_{0}, robot_losses_{0}, holding_cycles_{0},
      overruns_{0};
};

}  // namespace cdhd::remote
