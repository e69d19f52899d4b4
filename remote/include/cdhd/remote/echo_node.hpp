#pragma once
// Minimal force source: answers every measured_cp pose with a servo_cf force command that
// echoes the pose's seq and stamp. The wrench is a spring-damper to an anchor point plus a
// constant offset, saturated in norm. Used as the test force source of the master tests
// and as the round-trip peer of the benchmark (`cdhd-echo`, `cdhd-bench-rtt`).
//
// The answer is computed and written on the Fast DDS thread that delivers the pose (no
// extra thread hop): the round trip measures DDS, not a scheduler.

#include <atomic>
#include <cdhd/common/dds.hpp>
#include <cstdint>
#include <memory>
#include <string>

namespace cdhd::remote {

struct EchoConfig {
  std::string device = "cdhd";       // topic prefix of the device
  std::uint32_t source_id = 1;       // key of our servo_cf instance
  common::msg::Vec3 anchor{};        // m, spring rest point in the device base frame
  double stiffness = 0.0;            // N/m, >= 0
  double damping = 0.0;              // N*s/m, >= 0
  common::msg::Vec3 force_offset{};  // N, added to the spring force
  common::msg::Vec3 torque{};        // N*m, constant
  double grasp_moment = 0.0;         // N*m, constant
  double max_force = 10.0;           // N, > 0: norm of the force is saturated to it
  bool light_qos = false;            // cdhd.stream.light profiles (peer must use them too)

  /// Throws std::invalid_argument naming the field and the reason.
  void validate() const;
};

/// Wrench answering `pose` (pure function of the config and the pose; no DDS).
/// Fills force, torque, grasp_moment, pose_seq, pose_stamp_ns and source_id. A pose with a
/// non-finite position or velocity gets zero force.
/// Real-time safe.
void echo_wrench(const EchoConfig& config, const common::msg::PoseGrasp& pose,
                 common::msg::ForceCommand& out) noexcept;

struct EchoStats {
  std::uint64_t poses = 0;       // poses received
  std::uint64_t answered = 0;    // force commands written
  std::uint64_t failed = 0;      // writes that failed
  std::uint64_t poses_lost = 0;  // gaps in the pose sequence
};

class EchoNode {
 public:
  /// Configure time: validates the config, creates the reader and the writer on
  /// `participant`. Throws std::invalid_argument / common::DdsError.
  EchoNode(common::Participant& participant, EchoConfig config);
  ~EchoNode();
  EchoNode(const EchoNode&) = delete;
  EchoNode& operator=(const EchoNode&) = delete;

  [[nodiscard]] EchoStats stats() const noexcept;
  /// Configure time: waits for a pose writer and a force reader to match.
  bool wait_for_peer(std::chrono::milliseconds timeout) const;
  [[nodiscard]] const EchoConfig& config() const noexcept { return config_; }

 private:
  void answer(const common::msg::PoseGrasp& pose);

  EchoConfig config_;
  std::unique_ptr<common::Writer<cdhd::ForceCommand>> writer_;
  std::unique_ptr<common::Reader<cdhd::PoseGrasp>> reader_;
  common::msg::ForceCommand command_{};  // DDS thread only
};

}  // namespace cdhd::remote
