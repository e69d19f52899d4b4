#pragma once
// The stack's message vocabulary: plain, fixed-size value types (std::array, no heap,
// trivially copyable) for every topic, shared by master/, remote/ and device/. The members
// come from the field lists of msg_fields.hpp (names and order those of the IDL, idl/*.idl,
// checked at build time; SI units: m, rad, N, N*m). No Fast DDS include: the DDS layer
// (common/dds, dds_types.hpp) converts to and from the generated types in one place and
// static_asserts every constant and enum value here against the IDL.

#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "cdhd/common/msg_fields.hpp"

namespace cdhd::common::msg {

inline constexpr std::size_t kActiveCables = 8;     // motor-driven cables (cable lengths q)
inline constexpr std::size_t kAllCables = 18;       // active + passive cables (tensions t)
inline constexpr std::size_t kMaxForceSources = 8;  // force sources one master renders
inline constexpr std::size_t kMaxContacts = 16;
inline constexpr std::size_t kReasonLength = 127;  // chars of OperatingState::reason

using Vec3 = std::array<double, 3>;
using Quat = std::array<double, 4>;     // w, x, y, z
using Wrench7 = std::array<double, 7>;  // F (N), M (N*m) about the handle centre, τρ (N*m)
using CableLengths = std::array<double, kActiveCables>;  // m
using Tensions = std::array<double, kAllCables>;         // N
using ReasonText = std::array<char, kReasonLength + 1>;  // NUL-terminated
inline constexpr Quat kIdentityQuat{1.0, 0.0, 0.0, 0.0};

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

enum class SourceMode : std::uint32_t {
  kUnused = 0,     // configured, never delivered a valid sample
  kActive = 1,     // contributing with full weight
  kFadingIn = 2,   // returned, weight ramping up
  kFadingOut = 3,  // silent or lost, weight ramping down
  kLost = 4,       // faded out, contributes nothing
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

enum class OperatingCommandKind : std::uint32_t {
  kEnable = 0,
  kDisable = 1,
  kPause = 2,
  kResume = 3,
  kHome = 4,
  kClearFault = 5,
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

// The messages, each from its field list (msg_fields.hpp: members, defaults and units).

CDHD_MSG_STRUCT(SampleHeader)

/// <dev>/measured_cp.
CDHD_MSG_STRUCT(PoseGrasp)

/// <dev>/servo_cf (keyed by source_id).
CDHD_MSG_STRUCT(ForceCommand)

CDHD_MSG_STRUCT(Contact)

/// <env>/contacts. Only the first `count` entries are valid.
CDHD_MSG_STRUCT(ContactSet)

/// <robot>/servo_cp and <robot>/measured_cp.
CDHD_MSG_STRUCT(RobotPose)

/// <robot>/measured_cf.
CDHD_MSG_STRUCT(RobotWrench)

/// One force source as the master sees it.
CDHD_MSG_STRUCT(SourceState)

/// Timing of a node's loop thread.
CDHD_MSG_STRUCT(LoopTiming)

/// Counters of the master's loop (totals since start).
CDHD_MSG_STRUCT(LoopCounters)

/// <dev>/status. Only the first `source_count` entries of `sources` are valid.
CDHD_MSG_STRUCT(DeviceStatus)

/// <dev>/operating_state. `reason` is NUL-terminated (at most kReasonLength chars).
CDHD_MSG_STRUCT(OperatingState,
                /// Sets `reason`, truncated to kReasonLength characters. Real-time safe.
                void set_reason(std::string_view text) noexcept;
                [[nodiscard]] std::string_view reason_view() const noexcept;)

/// <dev>/state_command.
CDHD_MSG_STRUCT(OperatingStateCommand)

/// <node>/status: health of a remote node, 50 Hz.
CDHD_MSG_STRUCT(NodeStatus,
                /// Sets `reason`, truncated to kReasonLength characters. Real-time safe.
                void set_reason(std::string_view text) noexcept;
                [[nodiscard]] std::string_view reason_view() const noexcept;)

std::string_view to_string(OperatingStateKind state) noexcept;
std::string_view to_string(NodeKind kind) noexcept;
std::string_view to_string(NodeState state) noexcept;
std::string_view to_string(OperatingCommandKind command) noexcept;
std::string_view to_string(SourceMode mode) noexcept;
std::string_view to_string(StateReason reason) noexcept;

}  // namespace cdhd::common::msg
