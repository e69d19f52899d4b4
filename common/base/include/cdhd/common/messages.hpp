#pragma once
// The stack's message vocabulary: plain, fixed-size value types (std::array, no heap,
// trivially copyable) for every topic, shared by master/, remote/ and device/. Field names,
// units and order are those of the IDL (idl/*.idl); SI units (m, rad, N, N*m). No Fast DDS
// include: the DDS layer (common/dds, dds_types.hpp) converts to and from the generated
// types in one place and static_asserts every constant and enum value here against the IDL.

#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>

namespace cdhd::common::msg {

inline constexpr std::size_t kActiveCables = 8;     // motor-driven cables (cable lengths q)
inline constexpr std::size_t kAllCables = 18;       // active + passive cables (tensions t)
inline constexpr std::size_t kMaxForceSources = 8;  // force sources one master renders
inline constexpr std::size_t kMaxContacts = 16;
inline constexpr std::size_t kReasonLength = 127;  // chars of OperatingState::reason

using Vec3 = std::array<double, 3>;
using Quat = std::array<double, 4>;     // w, x, y, z
using Wrench7 = std::array<double, 7>;  // F (N), M (N*m) about the handle centre, τρ (N*m)

struct SampleHeader {
  std::uint64_t stamp_ns = 0;  // CLOCK_REALTIME ns; set by the Writer when left 0
  std::uint64_t seq = 0;       // set by the Writer (1, 2, 3, ...)
};

/// Bits of PoseGrasp::buttons (and of the device's button reading).
inline constexpr std::uint32_t kButtonClutch = 1u
                                               << 0;  // held: reposition without moving the slave
inline constexpr std::uint32_t kButtonPresence = 1u << 1;  // operator's hand on the handle
inline constexpr std::uint32_t kButtonUser1 = 1u << 2;
inline constexpr std::uint32_t kButtonUser2 = 1u << 3;

/// Bits of DeviceStatus::device_faults and OperatingState::device_faults: the device backend's
/// fault bits (device::DeviceFault, device_interface.hpp, has the same values).
inline constexpr std::uint32_t kDeviceFaultEncoderFrameLost = 1u << 0;  // a reading was late
inline constexpr std::uint32_t kDeviceFaultDrive = 1u << 1;             // a drive reports a fault
inline constexpr std::uint32_t kDeviceFaultBusOff = 1u << 2;            // the CAN bus went off
inline constexpr std::uint32_t kDeviceFaultCommunication = 1u << 3;     // the drives do not answer
inline constexpr std::uint32_t kDeviceFaultCommandRejected = 1u << 4;   // a command refused
inline constexpr std::uint32_t kDeviceFaultHoming = 1u << 5;            // a homing run failed
inline constexpr std::uint32_t kDeviceFaultEncoderJump = 1u << 6;       // an encoder jumped

/// <dev>/measured_cp.
struct PoseGrasp {
  SampleHeader header;
  std::uint32_t device_id = 0;
  Vec3 position{};  // m
  Quat orientation{1.0, 0.0, 0.0, 0.0};
  Vec3 linear_velocity{};     // m/s
  Vec3 angular_velocity{};    // rad/s
  double grasp = 0.0;         // rad
  double grasp_rate = 0.0;    // rad/s
  std::uint32_t buttons = 0;  // kButton* bits
};

/// <dev>/servo_cf (keyed by source_id).
struct ForceCommand {
  std::uint32_t source_id = 0;
  SampleHeader header;
  std::uint64_t pose_seq = 0;
  std::uint64_t pose_stamp_ns = 0;
  std::uint64_t origin_stamp_ns = 0;  // through a robot: the pose the robot state answers (0)
  Vec3 force{};                       // N
  Vec3 torque{};                      // N*m
  double grasp_moment = 0.0;          // N*m
};

struct Contact {
  std::uint32_t object_id = 0;
  Vec3 point{};
  Vec3 normal{};
  double depth = 0.0;
  Vec3 force{};
};

/// <env>/contacts. Only the first `count` entries are valid.
struct ContactSet {
  SampleHeader header;
  std::uint32_t source_id = 0;
  std::uint32_t count = 0;
  std::array<Contact, kMaxContacts> contacts{};
};

/// <robot>/servo_cp and <robot>/measured_cp.
struct RobotPose {
  SampleHeader header;
  std::uint32_t robot_id = 0;
  Vec3 position{};
  Quat orientation{1.0, 0.0, 0.0, 0.0};
  double jaw = 0.0;
  std::uint64_t command_seq = 0;       // measured_cp: seq of the servo_cp last applied (0)
  std::uint64_t command_stamp_ns = 0;  // measured_cp: its stamp
};

/// <robot>/measured_cf.
struct RobotWrench {
  SampleHeader header;
  std::uint32_t robot_id = 0;
  Vec3 force{};
  Vec3 torque{};
  double jaw_effort = 0.0;
  std::uint64_t command_seq = 0;       // seq of the servo_cp last applied (0: none)
  std::uint64_t command_stamp_ns = 0;  // its stamp
};

enum class SourceMode : std::uint32_t {
  kUnused = 0,     // configured, never delivered a valid sample
  kActive = 1,     // contributing with full weight
  kFadingIn = 2,   // returned, weight ramping up
  kFadingOut = 3,  // silent or lost, weight ramping down
  kLost = 4,       // faded out, contributes nothing
};

/// One force source as the master sees it.
struct SourceState {
  std::uint32_t source_id = 0;
  SourceMode mode = SourceMode::kUnused;
  double weight = 0.0;         // fade weight in [0, 1]
  std::uint64_t received = 0;  // samples received (accepted + rejected)
  std::uint64_t accepted = 0;
  std::uint64_t rejected = 0;         // non-finite or out-of-range
  std::uint64_t superseded = 0;       // never used: a newer one came within the same cycle
  std::uint64_t lost = 0;             // missing from the source's sequence (on the wire)
  std::uint64_t deadline_missed = 0;  // deadline-missed events (counted; the hold decides)
  std::uint64_t writer_restarts = 0;  // the source's sequence went backwards
  std::uint64_t competing = 0;        // samples of a second writer of this id (refused)
  double round_trip_us = 0.0;         // last pose -> force round trip
};

/// Timing of a node's loop thread.
struct LoopTiming {
  double rate_hz = 0.0;
  std::uint64_t cycles = 0;
  std::uint64_t overruns = 0;         // cycles that ended after their period
  std::uint64_t skipped_periods = 0;  // periods lost to overruns or stalls
  double period_jitter_p50_us = 0.0;  // |actual - nominal period| since start
  double period_jitter_p99_us = 0.0;
  double period_jitter_max_us = 0.0;
  double cycle_time_max_us = 0.0;  // computation time per cycle
};

/// Counters of the master's loop (totals since start).
struct LoopCounters {
  std::uint64_t cycles = 0;
  std::uint64_t poses = 0;
  std::uint64_t rejected_samples = 0;       // all sources
  std::uint64_t deadline_misses = 0;        // all sources
  std::uint64_t liveliness_lost = 0;        // all sources
  std::uint64_t scaled_cycles = 0;          // cycles whose wrench was scaled (s < 1)
  std::uint64_t dpk_cold = 0;               // cold starts of the direct kinematics
  std::uint64_t dpk_failures = 0;           // direct kinematics did not converge
  std::uint64_t distribution_failures = 0;  // no tension distribution (pretension held)
  std::uint64_t encoder_faults = 0;         // invalid readings and implausible jumps
  std::uint64_t device_faults = 0;          // cycles the device reported a fault
  std::uint64_t device_write_errors = 0;
  std::uint64_t transitions = 0;
  std::uint64_t commands = 0;
  std::uint64_t commands_refused = 0;           // refused in this state or not supported
  std::uint64_t stalls = 0;                     // gaps of more than stall_periods between cycles
  std::uint64_t events_dropped = 0;             // log events lost because the log was full
  std::uint64_t refused_unknown_instances = 0;  // servo_cf samples of unconfigured source ids
};

enum class OperatingStateKind : std::uint32_t {
  kDisabled = 0,
  kEnabled = 1,
  kPaused = 2,
  kFault = 3,
};

/// Why the loop is in its state (the last transition's cause); OperatingState::reason_code.
enum class StateReason : std::uint32_t {
  kNone = 0,
  kStartup,
  kCommand,             // commanded (DDS or the process itself)
  kPresenceLost,        // the operator let go of the handle
  kDeviceFault,         // the device reports a fault (drive, bus-off, command refused)
  kEncoderInvalid,      // encoder frames lost or invalid
  kEncoderJump,         // an implausible jump of a cable length between two cycles
  kDpkNotConverged,     // direct kinematics did not converge or left a large residual
  kDeviceWriteFailed,   // the device refused a motor command
  kTensionOutOfBounds,  // internal check: a computed tension outside [t_min, t_max]
  kHomed,               // a homing run completed
  kHomingFailed,        // a homing run failed or timed out
  kDurationElapsed,     // the process ended its run
  kSecondMaster,        // another master writes this device's topics
};

/// <dev>/status.
struct DeviceStatus {
  SampleHeader header;
  std::uint32_t device_id = 0;
  OperatingStateKind state = OperatingStateKind::kDisabled;
  StateReason reason = StateReason::kStartup;
  std::uint32_t device_faults = 0;                    // device::DeviceFault bits
  std::array<double, kActiveCables> cable_lengths{};  // m
  std::array<double, kAllCables> tensions{};          // N, as commanded
  double force_scale = 1.0;  // s of the rendered wrench s*f (1: fully rendered)
  Wrench7 wrench{};          // rendered wrench s*f
  Wrench7 requested{};       // blended wrench f before scaling
  std::uint32_t dpk_iterations = 0;
  double dpk_residual = 0.0;       // m
  std::uint32_t source_count = 0;  // valid entries of sources
  std::array<SourceState, kMaxForceSources> sources{};
  LoopTiming timing;
  LoopCounters counters;
};

/// <dev>/operating_state. `reason` is NUL-terminated (at most kReasonLength chars).
struct OperatingState {
  SampleHeader header;
  std::uint32_t device_id = 0;
  OperatingStateKind state = OperatingStateKind::kDisabled;
  bool homed = false;
  StateReason reason_code = StateReason::kStartup;
  std::uint32_t device_faults = 0;
  std::uint64_t transitions = 0;
  std::array<char, kReasonLength + 1> reason{};

  /// Sets `reason`, truncated to kReasonLength characters. Real-time safe.
  void set_reason(std::string_view text) noexcept;
  [[nodiscard]] std::string_view reason_view() const noexcept;
};

enum class OperatingCommandKind : std::uint32_t {
  kEnable = 0,
  kDisable = 1,
  kPause = 2,
  kResume = 3,
  kHome = 4,
  kClearFault = 5,
};

/// <dev>/state_command.
struct OperatingStateCommand {
  SampleHeader header;
  std::uint32_t device_id = 0;
  std::uint32_t issuer_id = 0;
  OperatingCommandKind command = OperatingCommandKind::kDisable;
};

/// The default device id of a device name (32-bit FNV-1a, never 0): every sample of a device
/// carries it, and nodes bound to a device ignore samples of others.
std::uint32_t device_id_for(std::string_view device_name) noexcept;

enum class NodeKind : std::uint32_t {
  kOther = 0,
  kEcho = 1,
  kMapper = 2,
  kRobotSim = 3,
  kRobot = 4,
  kVirtualEnv = 5,
};

enum class NodeState : std::uint32_t {
  kStarting = 0,  // configured, inputs not yet seen
  kWaiting = 1,   // running, waiting for an input or a condition (alignment, presence)
  kActive = 2,    // doing its job (following, rendering)
  kHolding = 3,   // an input missed its deadline: outputs held safe, no force commanded
  kFault = 4,
};

/// Bits of NodeStatus::flags.
inline constexpr std::uint32_t kNodeFollowing = 1;
inline constexpr std::uint32_t kNodeClutched = 2;
inline constexpr std::uint32_t kNodeAligning = 4;
inline constexpr std::uint32_t kNodeInContact = 8;
inline constexpr std::uint32_t kNodeGrasping = 16;
inline constexpr std::uint32_t kNodeMasterLost = 32;
inline constexpr std::uint32_t kNodePeerLost = 64;

/// <node>/status: health of a remote node, 50 Hz.
struct NodeStatus {
  SampleHeader header;
  std::uint32_t node_id = 0;
  NodeKind kind = NodeKind::kOther;
  NodeState state = NodeState::kStarting;
  std::uint32_t flags = 0;
  std::uint64_t cycles = 0;
  std::uint64_t overruns = 0;
  std::uint64_t received = 0;
  std::uint64_t lost = 0;
  std::uint64_t rejected = 0;
  std::uint64_t deadline_missed = 0;
  double round_trip_p50_us = 0.0;
  double round_trip_p99_us = 0.0;
  Vec3 force{};
  double grasp_moment = 0.0;
  std::array<char, kReasonLength + 1> reason{};

  /// Sets `reason`, truncated to kReasonLength characters. Real-time safe.
  void set_reason(std::string_view text) noexcept;
  [[nodiscard]] std::string_view reason_view() const noexcept;
};

std::string_view to_string(OperatingStateKind state) noexcept;
std::string_view to_string(NodeKind kind) noexcept;
std::string_view to_string(NodeState state) noexcept;
std::string_view to_string(OperatingCommandKind command) noexcept;
std::string_view to_string(SourceMode mode) noexcept;
std::string_view to_string(StateReason reason) noexcept;

}  // namespace cdhd::common::msg
