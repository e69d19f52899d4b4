#pragma once
// The master's haptic loop core, independent of DDS and of threads: one call of `step` is one
// cycle (read lengths, DPK, pose out; force commands in, validate, blend, fade; tension
// distribution with exact force scaling; motor command; state machine; status).
//
// Lifecycle: construct (configure: may allocate and throw ConfigError), `activate` once, then
// `step` every period from one thread. `activate` and `step` are real-time safe: no heap, no
// locks, no logging, no exceptions. The loop talks to the outside only through the lock-free
// `LoopIo` it is given, its command queue (`commands()`, e.g. for the CLI) and its event
// log (`events()`, drained by the logger).

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "cdhd/device/device_interface.hpp"
#include "cdhd/device/model.hpp"
#include "cdhd/master/histogram.hpp"
#include "cdhd/master/loop_types.hpp"

namespace cdhd::master {

/// One force source: key on `servo_cf`, gain, limits, fade times (SI).
struct SourceConfig {
  std::string name;
  std::uint32_t id = 0;           // the source key on servo_cf
  double gain = 1.0;              // multiplies the source's wrench
  double max_force_n = 20.0;      // |F| saturation after the gain (direction kept)
  double max_moment_nm = 1.0;     // |M| saturation
  double max_grasp_nm = 0.3;      // |τρ| saturation
  double reject_force_n = 200.0;  // a sample with |F| above this is rejected as out of range
  double reject_moment_nm = 20.0;
  double reject_grasp_nm = 5.0;
  double fade_out_s = 0.05;   // full contribution to zero on loss
  double fade_in_s = 0.5;     // zero to full contribution on return (soft start)
  double stale_after_s = 0.005;  // no new sample for this long: treated as lost
};

struct LoopConfig {
  double rate_hz = 1000.0;
  double status_rate_hz = 100.0;
  double fault_hold_s = 2.0;              // FAULT: hold t_min this long, then motor power off
  double max_cable_speed_mm_s = 2000.0;   // a faster length change between cycles is a jump
  double max_dpk_residual_mm = 0.5;       // a larger least-squares residual is a DPK failure
  double velocity_cutoff_hz = 50.0;       // low-pass of the finite-difference twist
  bool pause_on_presence_lost = true;     // ENABLED -> PAUSED when the presence button drops
  device::DpkOptions dpk{};
  device::WrenchDefinition wrench = device::WrenchDefinition::kWholeHand;
  std::vector<SourceConfig> sources;
};

/// Throws ConfigError naming the field when a value is out of its range.
void validate(const LoopConfig& config);

/// Round-trip histogram: 2 µs bins up to 10 ms.
using RttHistogram = DurationHistogram<5000, 2000>;

class HapticLoop {
 public:
  using CommandQueue = common::SpscQueue<StateCommand>;  // 32 entries
  using EventLog = common::SpscQueue<LoopEvent>;         // 256 entries: a full log drops

  /// Configure: validates `config`, sizes all working memory. The device and the io must
  /// outlive the loop.
  HapticLoop(const LoopConfig& config, device::Device& device, LoopIo& io);

  /// State commands from the process itself (CLI, signals): one producer thread.
  [[nodiscard]] CommandQueue& commands() noexcept { return commands_; }
  /// Events for the log: one consumer thread (the logger).
  [[nodiscard]] EventLog& events() noexcept { return events_; }

  /// Powers the drives (pretension t_min) and publishes the initial state. Real-time safe.
  void activate(std::int64_t now_ns) noexcept;
  /// One cycle at time `now_ns` (CLOCK_MONOTONIC). Returns the state after the cycle.
  /// Real-time safe.
  [[nodiscard]] OperatingState step(std::int64_t now_ns) noexcept;
  /// Motor power off (t_min commanded, then drives disabled). Real-time safe.
  void deactivate(std::int64_t now_ns) noexcept;

  /// The loop thread hands its timing in before each `step` (reported in the status).
  void set_timing(const TimingSnapshot& timing) noexcept { timing_ = timing; }

  // --- Inspection (loop thread, or after the loop stopped) ---
  [[nodiscard]] OperatingState state() const noexcept { return state_; }
  [[nodiscard]] StateReason reason() const noexcept { return reason_; }
  [[nodiscard]] const LoopCounters& counters() const noexcept { return counters_; }
  [[nodiscard]] const SourceStatus& source_status(int i) const noexcept { return sources_[i].status; }
  [[nodiscard]] int source_count() const noexcept { return source_count_; }
  /// Index of the source with key `id`, or -1. Not real-time (configure-time helper).
  [[nodiscard]] int source_index(std::uint32_t id) const noexcept;
  [[nodiscard]] const device::Tensions& tensions() const noexcept { return tensions_; }
  /// The eight tensions of the last motor command (N).
  [[nodiscard]] const device::Vec8& motor_tensions() const noexcept { return command_.tension; }
  /// The last pose (mm, rad) and whether it is valid.
  [[nodiscard]] const device::Vec7& pose() const noexcept { return pose_; }
  [[nodiscard]] bool pose_valid() const noexcept { return pose_valid_; }
  /// Blended wrench before scaling and the rendered command s*f (model units: N, N*mm).
  [[nodiscard]] const device::Vec7& requested_wrench() const noexcept { return requested_; }
  [[nodiscard]] const device::Vec7& commanded_wrench() const noexcept { return commanded_; }
  [[nodiscard]] double force_scale() const noexcept { return tensions_.scale; }
  [[nodiscard]] const device::DpkResult& dpk_result() const noexcept { return dpk_; }
  /// Pose -> force round trip of each source (from the echoed pose seq).
  [[nodiscard]] const RttHistogram& rtt(int i) const noexcept { return sources_[i].rtt; }
  [[nodiscard]] const LoopConfig& config() const noexcept { return config_; }
  [[nodiscard]] std::uint64_t pose_seq() const noexcept { return pose_seq_; }

 private:
  struct Source {
    SourceConfig cfg;
    ForceCommand last{};      // last accepted command
    bool has_sample = false;
    bool in_reject_burst = false;
    std::int64_t last_seen_ns = 0;
    std::uint64_t misses_seen = 0;
    device::Vec7 contribution = device::Vec7::Zero();  // gained, saturated, model units
    SourceStatus status{};
    RttHistogram rtt{};
  };

  void handle_commands(std::int64_t now_ns) noexcept;
  void apply_command(const StateCommand& cmd, std::int64_t now_ns) noexcept;
  void transition(OperatingState to, StateReason why, std::int64_t now_ns) noexcept;
  void fault(StateReason why, std::int64_t now_ns) noexcept;
  bool measure(std::int64_t now_ns) noexcept;  // read + DPK; false: FAULT raised
  void publish_pose(std::int64_t now_ns) noexcept;
  void update_sources(std::int64_t now_ns, double dt) noexcept;
  [[nodiscard]] RejectCause check(const Source& s, const ForceCommand& c) const noexcept;
  void blend() noexcept;
  void compute_tensions(std::int64_t now_ns) noexcept;
  void hold_pretension() noexcept;
  void send(std::int64_t now_ns) noexcept;
  void publish_status(std::int64_t now_ns) noexcept;
  void emit(LoopEventKind kind, std::int64_t now_ns, std::uint8_t source = 0,
            std::uint8_t code = 0) noexcept;

  LoopConfig config_;
  device::Device& device_;
  LoopIo& io_;
  CommandQueue commands_{32};
  EventLog events_{256};
  const device::Geometry& geometry_;
  double period_s_ = 0.001;
  std::int64_t status_every_ = 10;

  std::array<Source, kMaxSources> sources_{};
  int source_count_ = 0;

  OperatingState state_ = OperatingState::kDisabled;
  StateReason reason_ = StateReason::kStartup;
  std::int64_t fault_since_ns_ = 0;
  bool drives_off_ = false;
  bool distribution_burst_ = false;
  std::uint32_t last_buttons_ = 0;

  device::EncoderSample encoders_{};
  device::Vec8 q_prev_ = device::Vec8::Zero();
  std::int64_t q_prev_ns_ = 0;
  bool q_prev_valid_ = false;
  device::Vec7 pose_ = device::Vec7::Zero();
  bool pose_valid_ = false;
  device::Vec7 twist_ = device::Vec7::Zero();  // mm/s, rad/s (angular in world), ρ̇
  device::DpkResult dpk_{};
  device::StaticsData statics_{};
  device::Tensions tensions_{};
  device::Vec7 requested_ = device::Vec7::Zero();
  device::Vec7 commanded_ = device::Vec7::Zero();
  device::MotorCommand command_{};

  std::uint64_t pose_seq_ = 0;
  static constexpr std::size_t kStampRing = 4096;
  std::array<std::int64_t, kStampRing> pose_stamp_{};
  std::array<std::uint64_t, kStampRing> pose_stamp_seq_{};

  std::int64_t last_step_ns_ = 0;
  bool stepped_ = false;
  std::uint64_t status_seq_ = 0;
  TimingSnapshot timing_{};
  LoopCounters counters_{};
  StatusSnapshot status_{};
};

}  // namespace cdhd::master
