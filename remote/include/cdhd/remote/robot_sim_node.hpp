#pragma once
// The robot node (`cdhd-robot-sim` with the SimRobot backend): a RobotBackend (robot_sim.hpp)
// driven from DDS on the loop thread.
//
//   reads  <robot>/servo_cp (RobotPose; samples of another robot id are ignored, malformed
//          ones rejected and counted)
//   writes <robot>/measured_cp (RobotPose) and <robot>/measured_cf (RobotWrench) every cycle
//          (1 kHz), <robot>/status (NodeStatus, kind from the backend: kRobotSim for the
//          simulator; flags kNodeInContact, kNodeGrasping, kNodePeerLost)
//
// servo_cp silent for longer than command_hold_s: the backend holds the tool where it is
// (HOLDING, the reason says so) until commands return.
//
// Measured: the age of each new servo_cp at the cycle that applies it (its wire stamp ->
// CLOCK_REALTIME at the cycle, one host): NodeStatus round_trip fields carry its p50 / p99
// (a one-way figure: measured_cp carries no field naming the command it follows).

#include <atomic>
#include <cdhd/common/dds.hpp>
#include <cdhd/common/loop_thread.hpp>
#include <cdhd/common/realtime.hpp>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "cdhd/remote/mapper_node.hpp"  // LatencyHistogram
#include "cdhd/remote/robot_sim.hpp"

namespace cdhd::remote {

struct RobotNodeConfig {
  std::string robot = "psm1";   // robot name: topic prefix and <robot>/status
  std::uint32_t robot_id = 0;   // 0: common::msg::device_id_for(robot)
  std::string backend = "sim";  // only "sim" exists; a real driver adds its name
  double rate_hz = 1000.0;
  double status_rate_hz = 50.0;
  double command_hold_s = 0.05;  // servo_cp silent longer: hold the tool
  bool light_qos = false;
  /// A new servo_cp is applied at once: the DDS thread that receives it runs the cycle
  /// (CyclicTask::run_cycle_here: one simulation step to now) and writes the state answering
  /// it; the loop ticks at rate_hz while the commands pause. false: the command waits for the
  /// next tick (up to a period), as a robot with its own servo period.
  bool step_on_command = true;
  common::RealtimeOptions realtime{.priority = 0, .lock_memory = false, .spin_us = 0};
  SimRobotConfig sim = SimRobotConfig::with_default_scene();

  void validate() const;
  static RobotNodeConfig load(const std::string& path);
  static RobotNodeConfig parse(const std::string& yaml_text, const std::string& origin);
  static std::string describe();
};

/// The backend the config selects ("sim": SimRobot). Throws common::ConfigError otherwise.
std::unique_ptr<RobotBackend> make_robot_backend(const RobotNodeConfig& config);

struct RobotNodeStats {
  common::msg::NodeState state = common::msg::NodeState::kStarting;
  std::uint32_t flags = 0;
  std::uint64_t cycles = 0;
  std::uint64_t commands = 0;        // new servo_cp applied
  std::uint64_t foreign = 0;         // servo_cp of another robot id
  std::uint64_t rejected = 0;        // malformed servo_cp
  std::uint64_t published = 0;       // measured_cp + measured_cf pairs posted
  std::uint64_t command_losses = 0;  // servo_cp went silent beyond command_hold_s
  std::uint64_t holding_cycles = 0;
  std::uint64_t contact_cycles = 0;
  std::uint64_t grasp_cycles = 0;
  std::uint64_t overruns = 0;
};

class RobotNode final : public common::CyclicTask {
 public:
  RobotNode(common::Participant& participant, RobotNodeConfig config,
            std::unique_ptr<RobotBackend> backend);
  ~RobotNode() override;
  RobotNode(const RobotNode&) = delete;
  RobotNode& operator=(const RobotNode&) = delete;

  void activate(std::int64_t now_ns) noexcept override;
  void cycle(std::int64_t now_ns, const common::msg::LoopTiming& timing) noexcept override;
  void deactivate(std::int64_t now_ns) noexcept override;

  bool wait_for_peers(std::chrono::milliseconds timeout) const;
  [[nodiscard]] RobotNodeStats stats() const noexcept;
  [[nodiscard]] const RobotNodeConfig& config() const noexcept { return config_; }
  [[nodiscard]] std::uint32_t robot_id() const noexcept { return robot_id_; }
  // Valid while the loop is not running.
  [[nodiscard]] const RobotMeasurement& last_measurement() const noexcept { return meas_; }
  [[nodiscard]] const LatencyHistogram& command_age() const noexcept { return command_age_; }
  [[nodiscard]] std::string_view reason() const noexcept { return reason_; }
  [[nodiscard]] common::ReaderStats command_reader_stats() const noexcept;
  [[nodiscard]] common::WriterStats measured_cp_writer_stats() const noexcept;

 private:
  void post_status(const common::msg::LoopTiming& timing) noexcept;

  RobotNodeConfig config_;
  std::uint32_t robot_id_ = 0;
  std::unique_ptr<RobotBackend> backend_;
  std::unique_ptr<common::Reader<cdhd::RobotPose>> command_reader_;
  std::unique_ptr<common::Writer<cdhd::RobotPose>> pose_writer_;
  std::unique_ptr<common::Writer<cdhd::RobotWrench>> wrench_writer_;
  std::unique_ptr<common::Writer<cdhd::NodeStatus>> status_writer_;

  // Loop thread only.
  common::msg::RobotPose sample_{};
  RobotCommand command_{};
  std::int64_t command_rx_ns_ = 0;
  std::uint64_t applied_seq_ = 0, applied_stamp_ns_ = 0;  // servo_cp header last applied
  std::int64_t command_hold_ns_ = 0;
  std::int64_t last_ns_ = 0;
  bool command_lost_ = false;
  RobotMeasurement meas_{};
  common::msg::RobotPose pose_out_{};
  common::msg::RobotWrench wrench_out_{};
  common::msg::NodeStatus status_{};
  common::msg::NodeState state_value_ = common::msg::NodeState::kStarting;
  std::uint32_t flags_value_ = 0;
  std::string_view reason_ = "starting";
  std::string reason_waiting_, reason_holding_, reason_active_;
  LatencyHistogram command_age_;
  std::uint64_t status_every_ = 20;
  std::uint64_t cycle_count_ = 0;

  std::atomic<std::uint32_t> state_{0}, flags_{0};
  std::atomic<std::uint64_t> cycles_{0}, commands_{0}, foreign_{0}, rejected_{0}, published_{0},
      command_losses_{0}, holding_cycles_{0}, contact_cycles_{0}, grasp_cycles_{0}, overruns_{0};
};

}  // namespace cdhd::remote
