#pragma once
// Minimal force source: answers every measured_cp pose with a servo_cf force command that
// echoes the pose's seq and stamp. The wrench is a spring-damper to an anchor point plus a
// constant offset, saturated in norm. Used as the test force source of the master tests
// and as the round-trip peer of the benchmark (`cdhd-echo`, `cdhd-bench`).
//
// The answer is computed and written on the Fast DDS thread that delivers the pose (no
// extra thread hop): the round trip measures DDS, not a scheduler.
//
// Loss of the master: a watchdog thread notices when measured_cp has been silent for longer
// than `EchoConfig::hold` (the master was killed, frozen or cut off), reports it
// (EchoEvent::kSilent) and the node stops commanding: no servo_cf is written until poses
// return (EchoEvent::kReceiving). The node only ever writes in answer to a pose, so
// "stopped" is also what goes out on the wire; the event says so to the operator.

#include <atomic>
#include <cdhd/common/dds.hpp>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

namespace cdhd::remote {

struct EchoConfig {
  std::string device = "cdhd";       // topic prefix of the device
  std::uint32_t device_id = 0;       // answer only poses of this device (0: device_id_for(device))
  std::uint32_t source_id = 1;       // key of our servo_cf instance
  common::msg::Vec3 anchor{};        // m, spring rest point in the device base frame
  double stiffness = 0.0;            // N/m, >= 0
  double damping = 0.0;              // N*s/m, >= 0
  common::msg::Vec3 force_offset{};  // N, added to the spring force
  common::msg::Vec3 torque{};        // N*m, constant
  double grasp_moment = 0.0;         // N*m, constant
  double max_force = 10.0;           // N, > 0: norm of the force is saturated to it
  bool light_qos = false;            // cdhd.stream.light profiles (peer must use them too)
  /// measured_cp silent for longer than this: the master is gone, stop commanding (> 0).
  std::chrono::nanoseconds hold = std::chrono::milliseconds(50);

  /// Throws common::ConfigError naming the field and the reason.
  void validate() const;
};

/// Wrench answering `pose` (pure function of the config and the pose; no DDS).
/// Fills force, torque, grasp_moment, pose_seq, pose_stamp_ns and source_id. A pose with a
/// non-finite position or velocity gets zero force.
/// Real-time safe.
void echo_wrench(const EchoConfig& config, const common::msg::PoseGrasp& pose,
                 common::msg::ForceCommand& out) noexcept;

struct EchoStats {
  std::uint64_t poses = 0;          // poses received
  std::uint64_t answered = 0;       // force commands written
  std::uint64_t failed = 0;         // writes that failed
  std::uint64_t poses_lost = 0;     // gaps in the pose sequence
  std::uint64_t silences = 0;       // times measured_cp went silent for longer than the hold
  bool commanding = false;          // poses arriving within the hold: servo_cf being written
  std::uint64_t foreign_poses = 0;  // poses of another device id (ignored)
};

/// A change of the pose stream, reported by EchoNode (from a Fast DDS or the watchdog
/// thread).
struct EchoEvent {
  enum class Kind {
    kReceiving,  // first pose, or poses back after a silence: commanding again
    kSilent,     // no pose for longer than the hold: stopped commanding
  };
  Kind kind = Kind::kReceiving;
  /// kReceiving: since the node was created (first pose) or since the last pose before
  /// the silence; kSilent: since the last pose.
  std::chrono::nanoseconds elapsed{0};
  bool first = false;  // kReceiving: the first pose of this node
  EchoStats stats;     // at the event
};

class EchoNode {
 public:
  /// Configure time: validates the config, creates the reader and the writer on
  /// `participant`. Throws common::ConfigError / common::DdsError.
  /// `on_event` (optional) is called on a Fast DDS thread or the watchdog thread.
  EchoNode(common::Participant& participant, EchoConfig config,
           std::function<void(const EchoEvent&)> on_event = {});
  ~EchoNode();
  EchoNode(const EchoNode&) = delete;
  EchoNode& operator=(const EchoNode&) = delete;

  [[nodiscard]] EchoStats stats() const noexcept;
  /// Configure time: waits for a pose writer and a force reader to match.
  bool wait_for_peer(std::chrono::milliseconds timeout) const;
  [[nodiscard]] const EchoConfig& config() const noexcept { return config_; }

 private:
  void answer(const common::msg::PoseGrasp& pose);
  void watch();
  static std::int64_t now_ns() noexcept;

  EchoConfig config_;
  std::unique_ptr<common::Writer<cdhd::ForceCommand>> writer_;
  std::unique_ptr<common::Reader<cdhd::PoseGrasp>> reader_;
  common::msg::ForceCommand command_{};  // DDS thread only
  std::function<void(const EchoEvent&)> on_event_;
  const std::int64_t created_ns_;
  std::atomic<std::int64_t> last_pose_ns_{0};  // steady clock; 0: no pose yet
  std::atomic<bool> commanding_{false};
  std::atomic<std::uint64_t> silences_{0};
  std::atomic<std::uint64_t> foreign_poses_{0};
  // Set once the reader and writer exist: a pose can arrive on a Fast DDS thread while the
  // reader is still being created, before reader_ holds it.
  std::atomic<bool> ready_{false};
  std::uint32_t device_id_ = 0;
  std::mutex stop_mutex_;
  std::condition_variable stop_cv_;
  bool stop_ = false;
  std::thread watchdog_;
};

}  // namespace cdhd::remote
