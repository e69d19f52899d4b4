#pragma once
// The monitor's DDS side (cdhd-monitor, docs/monitor.md): readers of the device's topics
// (<dev>/measured_cp, <dev>/status, <dev>/operating_state, <dev>/servo_cf of every source),
// of the configured environments' <env>/contacts and of the configured nodes' <node>/status,
// and the writer of <dev>/state_command. A reader never computes anything on a DDS thread:
// every sample is queued (lock-free, SpscQueue inside common::Reader) and pump() moves the
// queues into a MonitorState on the monitor's frame thread. The 1 kHz stream readers use the
// light stream profile, which matches writers of both stream profile sets (it requests no
// deadline and no liveliness), so the monitor never constrains what the master offers.

#include <cdhd/common/dds.hpp>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "cdhd/remote/monitor_state.hpp"

namespace cdhd::remote {

/// Queue depths: a frame at 30 Hz takes ~33 samples of each 1 kHz stream; the queues hold
/// about a second, so a monitor stalled by the scheduler loses nothing (and counts the rest).
struct MonitorQueues {
  std::size_t pose = 2048;
  std::size_t force = 4096;  // every source together
  std::size_t status = 256;
  std::size_t state = 64;
  std::size_t contacts = 512;  // per environment
  std::size_t node = 64;       // per node
};

class MonitorNode {
 public:
  /// Configure time: creates the readers and the command writer (throws common::DdsError).
  MonitorNode(common::Participant& participant, const MonitorConfig& config,
              const MonitorQueues& queues = {});
  ~MonitorNode();
  MonitorNode(const MonitorNode&) = delete;
  MonitorNode& operator=(const MonitorNode&) = delete;

  /// Moves every queued sample into `state`, stamped with `now_ns` (monotonic), and updates
  /// the drop counters. Call from one thread only. Returns the number of samples moved.
  std::size_t pump(MonitorState& state, std::int64_t now_ns);

  /// Writes one command on <dev>/state_command (any thread; serialised). Returns false if
  /// the write failed.
  bool send(common::msg::OperatingCommandKind command);
  /// Readers of <dev>/state_command currently matched (a master listening).
  [[nodiscard]] std::int32_t command_readers() const noexcept;
  /// Writers matched on <dev>/measured_cp (a master publishing).
  [[nodiscard]] std::int32_t pose_writers() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cdhd::remote
