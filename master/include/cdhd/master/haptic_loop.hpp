#pragma once
// The master's haptic loop, independent of DDS and of threads: one call of `step` is one
// cycle, a short orchestration of parts with one job each:
//   estimator  (read lengths, plausibility, DPK, twist)        -> pose out
//   supervisor (commands, state machine, every fault decision) -> operating_state
//   arbiter    (force sources: validate, saturate, fade, blend) -> requested wrench
//   statics + tension distribution with exact force scaling     -> motor command, status
//
// Lifecycle: construct (configure: may allocate and throw ConfigError), `activate` once, then
// `step` every period from one thread (or run it as a common::CyclicTask on the LoopThread).
// `activate`, `step` and `deactivate` are real-time safe: no heap, no locks, no logging, no
// exceptions, bounded time. The loop talks to the outside only through the lock-free
// `LoopIo` it is given, its command queue (`commands()`, e.g. for the process itself) and its
// event log (`events()`, drained by the logger).

#include <cstdint>
#include <vector>

#include "cdhd/common/loop_thread.hpp"
#include "cdhd/device/device_interface.hpp"
#include "cdhd/device/estimator.hpp"
#include "cdhd/device/model.hpp"
#include "cdhd/master/loop_types.hpp"
#include "cdhd/master/safety_supervisor.hpp"
#include "cdhd/master/source_arbiter.hpp"

namespace cdhd::master {

/// The estimator's defaults in the loop: a warm solve takes 2 iterations on a 1 kHz trajectory,
/// so 8 bounds a failing one.
inline device::EstimatorConfig loop_estimator_defaults() {
  device::EstimatorConfig e;
  e.dpk.max_iterations = 8;
  return e;
}

struct LoopConfig {
  double rate_hz = 1000.0;
  double status_rate_hz = 100.0;
  double fault_hold_s = 2.0;           // FAULT: hold t_min this long, then motor power off
  bool pause_on_presence_lost = true;  // ENABLED -> PAUSED when the presence button drops
  int stall_periods = 100;  // a longer gap between cycles is a stall: sources fade in again
  /// The pose estimator's settings (plausibility, DPK, twist filter, cold-start budget, wrench
  /// definition of the statics); its rate_hz is this loop's.
  device::EstimatorConfig estimator = loop_estimator_defaults();
  std::vector<SourceConfig> sources;
};

/// Throws ConfigError naming the field when a value is out of its range.
void validate(const LoopConfig& config);

class HapticLoop final : public common::CyclicTask {
 public:
  using CommandQueue = common::SpscQueue<msg::OperatingStateCommand>;  // 32 entries

  /// Configure: validates `config`, sizes all working memory. The device and the io must
  /// outlive the loop.
  HapticLoop(const LoopConfig& config, device::Device& device, LoopIo& io);

  /// State commands from the process itself (CLI, signals): one producer thread.
  [[nodiscard]] CommandQueue& commands() noexcept { return commands_; }
  /// Events for the log: one consumer thread (the logger).
  [[nodiscard]] EventLog& events() noexcept { return events_; }

  // common::CyclicTask (loop thread, real-time safe).
  /// Powers the drives (pretension t_min) and publishes the initial state.
  void activate(std::int64_t now_ns) noexcept override;
  void cycle(std::int64_t now_ns, const msg::LoopTiming& timing) noexcept override;
  /// Motor power off (t_min commanded, then drives disabled).
  void deactivate(std::int64_t now_ns) noexcept override;
  /// One cycle at time `now_ns` (CLOCK_MONOTONIC). Returns the state after the cycle.
  msg::OperatingStateKind step(std::int64_t now_ns) noexcept;

  // --- Inspection (loop thread, or after the loop stopped) ---
  [[nodiscard]] msg::OperatingStateKind state() const noexcept { return supervisor_.state(); }
  [[nodiscard]] msg::StateReason reason() const noexcept { return supervisor_.reason(); }
  [[nodiscard]] const msg::LoopCounters& counters() const noexcept { return counters_; }
  [[nodiscard]] const SourceArbiter& sources() const noexcept { return arbiter_; }
  [[nodiscard]] const device::Tensions& tensions() const noexcept { return tensions_; }
  /// The eight tensions of the last motor command (N).
  [[nodiscard]] const device::Vec8& motor_tensions() const noexcept { return command_.tension; }
  /// The last pose (mm, rad) and whether it is valid.
  [[nodiscard]] const device::Vec7& pose() const noexcept { return estimator_.pose(); }
  [[nodiscard]] bool pose_valid() const noexcept { return estimator_.valid(); }
  [[nodiscard]] const device::PoseEstimator& estimator() const noexcept { return estimator_; }
  /// Blended wrench before scaling and the rendered command s*f (model units: N, N*mm).
  [[nodiscard]] const device::Vec7& requested_wrench() const noexcept { return requested_; }
  [[nodiscard]] const device::Vec7& commanded_wrench() const noexcept { return commanded_; }
  [[nodiscard]] double force_scale() const noexcept { return tensions_.scale; }
  [[nodiscard]] const LoopConfig& config() const noexcept { return config_; }
  [[nodiscard]] std::uint64_t pose_seq() const noexcept { return pose_seq_; }
  /// Gaps of lost readings held within the device's window (DeviceSpec::reading_gap_ns).
  [[nodiscard]] std::uint64_t reading_gaps() const noexcept { return reading_gaps_; }

  /// Extremes over every cycle since construction, for the run's summary (loop thread, or
  /// after the loop stopped): the range of the eight motor tensions commanded, the range of
  /// all 18 tensions over the cycles the distribution ran, the largest rendered force norm
  /// and the largest change of the rendered force between two consecutive cycles (N).
  ///
  /// The rendered wrench s*f over the rendered cycles (ENABLED, the distribution ran): the
  /// minimum, sum (mean = sum / rendered_cycles) and maximum of |F| (N), |M| (N*m) and the
  /// grasp moment τρ (N*m, signed); all 0 when nothing was rendered. Fixed state, updated in
  /// the cycle without allocation.
  struct Range {
    double min = 0.0, sum = 0.0, max = 0.0;
    [[nodiscard]] double mean(std::uint64_t n) const noexcept {
      return n > 0 ? sum / static_cast<double>(n) : 0.0;
    }
  };
  struct Extremes {
    double motor_min_n = 0.0, motor_max_n = 0.0;
    double all_min_n = 0.0, all_max_n = 0.0;
    std::uint64_t distributed_cycles = 0;
    double max_force_n = 0.0;
    double max_force_step_n = 0.0;
    double t_min_n = 0.0, t_max_n = 0.0;  // the geometry's bounds, for comparison
    std::uint64_t enabled_cycles = 0;     // cycles that ended in ENABLED
    std::uint64_t rendered_cycles = 0;    // ENABLED and the distribution ran
    Range force_n, moment_nm, grasp_nm;   // over the rendered cycles
  };
  [[nodiscard]] const Extremes& extremes() const noexcept { return extremes_; }

 private:
  void track_extremes(bool distributed) noexcept;
  void handle_commands(std::int64_t now_ns) noexcept;
  bool measure(std::int64_t now_ns) noexcept;  // read + estimate; false: no valid pose
  /// True while the reading is lost within the device's window: no pose (t_min), no fault.
  bool hold_reading_gap(std::int64_t now_ns) noexcept;
  /// After a gap between cycles or in the readings: the sources fade in from zero again.
  void fade_in_again() noexcept;
  void publish_pose() noexcept;
  bool compute_tensions(std::int64_t now_ns) noexcept;  // false: pretension held
  void hold_pretension() noexcept;
  void send(std::int64_t now_ns) noexcept;
  void publish_status(std::int64_t now_ns) noexcept;

  LoopConfig config_;
  device::Device& device_;
  LoopIo& io_;
  const device::Geometry& geometry_;
  CommandQueue commands_{32};
  EventLog events_{256};
  msg::LoopCounters counters_{};
  SourceArbiter arbiter_;
  SafetySupervisor supervisor_;
  double period_s_ = 0.001;
  std::int64_t status_every_ = 10;
  bool distribution_burst_ = false;
  std::int64_t stall_ns_ = 0;
  bool in_reading_gap_ = false;
  std::int64_t reading_gap_first_ns_ = 0;  // the gap's first cycle
  std::uint64_t reading_gap_cycles_ = 0;
  std::uint64_t reading_gaps_ = 0;

  device::PoseEstimator estimator_;
  device::EncoderSample encoders_{};
  device::StaticsData statics_{};  // when the estimator has none at its pose
  device::Tensions tensions_{};
  device::Vec7 requested_ = device::Vec7::Zero();
  device::Vec7 commanded_ = device::Vec7::Zero();
  device::MotorCommand command_{};
  std::uint64_t pose_seq_ = 0;
  msg::PoseGrasp pose_msg_{};

  std::int64_t last_step_ns_ = 0;
  bool stepped_ = false;
  msg::LoopTiming timing_{};
  msg::DeviceStatus status_{};
  Extremes extremes_{};
  bool extremes_started_ = false;
  device::Vec7 last_commanded_ = device::Vec7::Zero();
};

}  // namespace cdhd::master
