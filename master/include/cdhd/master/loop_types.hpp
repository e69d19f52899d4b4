#pragma once
// Plain data exchanged between the haptic loop and the outside (DDS threads, CLI, logger).
// All types are trivially copyable, fixed size, SI units (m, rad, N, N*m) as on the wire.
// The loop never sees a DDS type: the DDS bridge converts at its edge.

#include <array>
#include <atomic>
#include <cstdint>

#include "cdhd/common/latest_value.hpp"
#include "cdhd/common/spsc_queue.hpp"

namespace cdhd::master {

inline constexpr int kMaxSources = 8;

enum class OperatingState : std::uint8_t { kDisabled = 0, kEnabled = 1, kPaused = 2, kFault = 3 };
const char* to_string(OperatingState s) noexcept;

/// Why the loop is in its state (the last transition's cause).
enum class StateReason : std::uint8_t {
  kNone = 0,
  kStartup,
  kCommand,             // commanded (DDS or CLI)
  kPresenceLost,        // the operator let go of the handle
  kDeviceFault,         // the device reports a fault (drive, bus-off, command refused)
  kEncoderInvalid,      // encoder frames lost or invalid
  kEncoderJump,         // an implausible jump of a cable length between two cycles
  kDpkNotConverged,     // direct kinematics did not converge or left a large residual
  kDeviceWriteFailed,   // the device refused a motor command
  kTensionOutOfBounds,  // internal check: a computed tension outside [t_min, t_max]
};
const char* to_string(StateReason r) noexcept;

/// A state command (from DDS or the CLI).
enum class StateCommandKind : std::uint8_t { kEnable, kDisable, kPause, kResume, kClearFault };
const char* to_string(StateCommandKind k) noexcept;
struct StateCommand {
  StateCommandKind kind = StateCommandKind::kDisable;
  std::int64_t stamp_ns = 0;
};

/// The measured pose of one cycle (`measured_cp`).
struct PoseSample {
  std::uint64_t seq = 0;
  std::int64_t stamp_ns = 0;              // CLOCK_MONOTONIC of the encoder reading
  std::array<double, 3> position{};       // handle centre (m)
  std::array<double, 3> rotation{};       // rotation vector of the platform frame (rad)
  std::array<double, 3> velocity{};       // m/s
  std::array<double, 3> angular_velocity{};  // rad/s, world frame
  double grasp = 0.0;                     // ρ (rad)
  double grasp_rate = 0.0;                // ρ̇ (rad/s)
  std::uint32_t buttons = 0;              // device::DeviceButton bits
};

/// One force command of a source (`servo_cf`), as the DDS thread hands it over.
struct ForceCommand {
  std::uint64_t seq = 0;        // the source's own sequence number
  std::uint64_t echo_seq = 0;   // the pose seq it answers
  std::int64_t stamp_ns = 0;    // source timestamp
  std::int64_t rx_ns = 0;       // CLOCK_MONOTONIC when the DDS thread received it (0: unknown)
  std::array<double, 7> wrench{};  // F (N), M (N*m) about the handle centre, τρ (N*m)
};

/// Health of one force source's link, as the transport reports it.
struct SourceLink {
  bool alive = false;
  std::uint64_t liveliness_lost = 0;  // liveliness-lost events so far                // liveliness of the source's writer (false: never seen)
  std::uint64_t deadline_misses = 0;  // requested-deadline-missed events so far
  std::uint64_t received = 0;         // samples the transport received
  std::uint64_t lost = 0;             // samples missing from the source's sequence
};

/// Operating state with its reason, published on change (`operating_state`).
struct StateSample {
  OperatingState state = OperatingState::kDisabled;
  StateReason reason = StateReason::kStartup;
  std::uint32_t device_faults = 0;
  std::int64_t stamp_ns = 0;
  std::uint64_t transitions = 0;
};

/// Loop timing as measured by the loop thread.
struct TimingSnapshot {
  std::uint64_t cycles = 0;
  std::uint64_t overruns = 0;
  std::int64_t last_latency_ns = 0;  // wake-up minus scheduled time, last cycle
  std::int64_t max_latency_ns = 0;
  std::int64_t last_compute_ns = 0;  // time spent in the cycle
  std::int64_t max_compute_ns = 0;
  std::int64_t jitter_p50_ns = 0;    // |period - nominal| since start, refreshed periodically
  std::int64_t jitter_p99_ns = 0;
  std::int64_t jitter_max_ns = 0;
  double rate_hz = 0.0;
};

/// State of one force source as the loop sees it.
struct SourceStatus {
  double weight = 0.0;  // fade weight in [0, 1]
  bool healthy = false;
  std::uint64_t accepted = 0;
  std::uint64_t rejected = 0;
  std::uint64_t superseded = 0;  // samples never used because a newer one came in the same cycle
  std::uint64_t deadline_misses = 0;
  std::int64_t last_rtt_ns = 0;  // pose -> force round trip of the last sample with a known echo
};

/// Counters of the loop (read from the loop thread, or after it stopped).
struct LoopCounters {
  std::uint64_t cycles = 0;
  std::uint64_t poses = 0;
  std::uint64_t dpk_cold = 0;
  std::uint64_t dpk_failures = 0;
  std::uint64_t distribution_failures = 0;
  std::uint64_t scaled_cycles = 0;     // cycles with force scale < 1
  std::uint64_t device_write_errors = 0;
  std::uint64_t transitions = 0;
  std::uint64_t commands = 0;
  std::uint64_t commands_refused = 0;
  std::uint64_t encoder_faults = 0;    // invalid frames and implausible jumps
  std::uint64_t device_faults = 0;     // cycles the device reported a fault
  std::uint64_t events_dropped = 0;    // events lost because the log was full
};

/// Device status at 100 Hz (`status`).
struct StatusSnapshot {
  std::uint64_t seq = 0;
  std::int64_t stamp_ns = 0;
  OperatingState state = OperatingState::kDisabled;
  StateReason reason = StateReason::kStartup;
  std::uint32_t device_faults = 0;
  std::array<double, 8> lengths{};      // m
  std::array<double, 18> tensions{};    // N (passive entries 0 while holding pretension)
  double force_scale = 0.0;             // s of the rendered wrench s*f (1: fully rendered)
  std::array<double, 7> wrench{};       // rendered wrench command s*f (SI)
  std::array<double, 7> requested{};    // blended wrench f before scaling (SI)
  int dpk_iterations = 0;
  double dpk_residual = 0.0;            // m
  int source_count = 0;
  std::array<SourceStatus, kMaxSources> sources{};
  TimingSnapshot timing{};
  LoopCounters counters{};
};

/// An event for the log (drained and logged outside the loop).
enum class LoopEventKind : std::uint8_t {
  kStateChanged,        // state, reason
  kCommandRefused,      // command kind in `value`, current state
  kSampleRejected,      // source, reject cause in `code`, first of a burst
  kSourceLost,          // source
  kSourceReturned,      // source
  kDistributionFailed,  // device::Status in `code`, first of a burst
  kDrivesOff,           // fault hold time elapsed: motor power removed
};
enum class RejectCause : std::uint8_t { kNonFinite = 1, kForceRange, kMomentRange, kGraspRange };
const char* to_string(RejectCause c) noexcept;

struct LoopEvent {
  std::int64_t stamp_ns = 0;
  LoopEventKind kind = LoopEventKind::kStateChanged;
  OperatingState state = OperatingState::kDisabled;
  StateReason reason = StateReason::kNone;
  std::uint8_t source = 0;
  std::uint8_t code = 0;
  std::uint32_t device_faults = 0;
};

/// The loop's view of the outside world. Implemented by the DDS bridge (dds_io.hpp) and
/// by LocalIo (in-process, for tests and the bench). Every member is called from the loop
/// thread and must be real-time safe: no heap, no locks, no waiting.
class LoopIo {
 public:
  virtual ~LoopIo() = default;
  /// Hands a pose out; returns the sequence number it goes out with (echoed by sources).
  virtual std::uint64_t post_pose(const PoseSample& pose) noexcept = 0;
  virtual void post_state(const StateSample& state) noexcept = 0;
  virtual void post_status(const StatusSnapshot& status) noexcept = 0;
  /// Newest command of configured source `index`, if one arrived since the last read.
  virtual bool read_force(int index, ForceCommand& out) noexcept = 0;
  [[nodiscard]] virtual SourceLink link(int index) noexcept = 0;
  /// Next queued state command from the transport (DDS `state_command`).
  virtual bool pop_command(StateCommand& out) noexcept = 0;
};

/// Lock-free in-process LoopIo: another thread (or a test) plays the force sources and the
/// command issuer, and reads what the loop publishes.
class LocalIo final : public LoopIo {
 public:
  struct Source {
    common::LatestValue<ForceCommand> command;
    std::atomic<bool> alive{true};
    std::atomic<std::uint64_t> deadline_misses{0};
    std::atomic<std::uint64_t> received{0};
  };

  std::uint64_t post_pose(const PoseSample& sample) noexcept override {
    PoseSample p = sample;
    p.seq = ++pose_seq_;
    pose.write(p);
    return p.seq;
  }
  void post_state(const StateSample& s) noexcept override { state.write(s); }
  void post_status(const StatusSnapshot& s) noexcept override { status.write(s); }
  bool read_force(int index, ForceCommand& out) noexcept override {
    return sources[static_cast<std::size_t>(index)].command.read(out);
  }
  [[nodiscard]] SourceLink link(int index) noexcept override {
    const Source& s = sources[static_cast<std::size_t>(index)];
    SourceLink l;
    l.alive = s.alive.load(std::memory_order_acquire);
    l.deadline_misses = s.deadline_misses.load(std::memory_order_acquire);
    l.received = s.received.load(std::memory_order_relaxed);
    return l;
  }
  bool pop_command(StateCommand& out) noexcept override { return commands.pop(out); }

  /// Source side: hands a command to the loop (one writer thread per source).
  void send_force(int index, const ForceCommand& c) noexcept {
    Source& s = sources[static_cast<std::size_t>(index)];
    s.received.fetch_add(1, std::memory_order_relaxed);
    s.command.write(c);
  }

  std::array<Source, kMaxSources> sources;
  common::SpscQueue<StateCommand> commands{32};
  common::LatestValue<PoseSample> pose;
  common::LatestValue<StateSample> state;
  common::LatestValue<StatusSnapshot> status;

 private:
  std::uint64_t pose_seq_ = 0;
};

}  // namespace cdhd::master
