#pragma once
// Plain C++ mirrors of the IDL types (idl/*.idl) and their mapping to the generated wire
// types. The generated classes (fastddsgen) have accessors and user-declared copy
// operations, so they are not trivially copyable and cannot go through LatestValue; the
// loop works with these plain, fixed-size structs instead (std::array, no heap). Field
// names, units and order are those of the IDL. Conversion is real-time safe (no heap)
// except for ContactSet and OperatingState on the wire side (std::vector / fixed_string
// assignments: done on DDS threads only).

#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>

#include <cdhd/idl/common.h>
#include <cdhd/idl/device.h>
#include <cdhd/idl/devicePubSubTypes.h>
#include <cdhd/idl/haptic.h>
#include <cdhd/idl/hapticPubSubTypes.h>
#include <cdhd/idl/robot.h>
#include <cdhd/idl/robotPubSubTypes.h>

namespace cdhd::common::msg {

inline constexpr std::size_t kActiveCables = ::cdhd::ACTIVE_CABLES;    // 8
inline constexpr std::size_t kAllCables = ::cdhd::ALL_CABLES;          // 18
inline constexpr std::size_t kMaxForceSources = ::cdhd::MAX_FORCE_SOURCES;  // 8
inline constexpr std::size_t kMaxContacts = ::cdhd::MAX_CONTACTS;      // 16
inline constexpr std::size_t kReasonLength = ::cdhd::REASON_LENGTH;    // 127 chars + NUL

using Vec3 = std::array<double, 3>;
using Quat = std::array<double, 4>;  // w, x, y, z

struct SampleHeader {
  std::uint64_t stamp_ns = 0;  // CLOCK_REALTIME ns; set by Writer when left 0
  std::uint64_t seq = 0;       // set by Writer (1, 2, 3, ...)
};

inline constexpr std::uint32_t kButtonClutch = ::cdhd::BUTTON_CLUTCH;
inline constexpr std::uint32_t kButtonPresence = ::cdhd::BUTTON_PRESENCE;
inline constexpr std::uint32_t kButtonUser1 = ::cdhd::BUTTON_USER_1;
inline constexpr std::uint32_t kButtonUser2 = ::cdhd::BUTTON_USER_2;

/// <dev>/measured_cp.
struct PoseGrasp {
  SampleHeader header;
  std::uint32_t device_id = 0;
  Vec3 position{};                  // m
  Quat orientation{1.0, 0.0, 0.0, 0.0};
  Vec3 linear_velocity{};           // m/s
  Vec3 angular_velocity{};          // rad/s
  double grasp = 0.0;               // rad
  double grasp_rate = 0.0;          // rad/s
  std::uint32_t buttons = 0;        // kButton* bits
};

/// <dev>/servo_cf (keyed by source_id).
struct ForceCommand {
  std::uint32_t source_id = 0;
  SampleHeader header;
  std::uint64_t pose_seq = 0;
  std::uint64_t pose_stamp_ns = 0;
  Vec3 force{};                     // N
  Vec3 torque{};                    // N*m
  double grasp_moment = 0.0;        // N*m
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
};

/// <robot>/measured_cf.
struct RobotWrench {
  SampleHeader header;
  std::uint32_t robot_id = 0;
  Vec3 force{};
  Vec3 torque{};
  double jaw_effort = 0.0;
};

enum class SourceMode : std::uint32_t {
  kUnused = ::cdhd::SOURCE_UNUSED,
  kActive = ::cdhd::SOURCE_ACTIVE,
  kFadingIn = ::cdhd::SOURCE_FADING_IN,
  kFadingOut = ::cdhd::SOURCE_FADING_OUT,
  kLost = ::cdhd::SOURCE_LOST,
};

struct SourceState {
  std::uint32_t source_id = 0;
  SourceMode mode = SourceMode::kUnused;
  double weight = 0.0;
  std::uint64_t received = 0;
  std::uint64_t lost = 0;
  std::uint64_t rejected = 0;
  std::uint64_t deadline_missed = 0;
  double round_trip_us = 0.0;
};

struct LoopTiming {
  double rate_hz = 0.0;
  std::uint64_t cycles = 0;
  std::uint64_t overruns = 0;
  double period_jitter_p50_us = 0.0;
  double period_jitter_p99_us = 0.0;
  double period_jitter_max_us = 0.0;
  double cycle_time_max_us = 0.0;
};

struct FaultCounters {
  std::uint64_t rejected_samples = 0;
  std::uint64_t deadline_misses = 0;
  std::uint64_t liveliness_lost = 0;
  std::uint64_t infeasible_scaled = 0;
  std::uint64_t dpk_failures = 0;
  std::uint64_t encoder_faults = 0;
  std::uint64_t drive_faults = 0;
};

/// <dev>/status.
struct DeviceStatus {
  SampleHeader header;
  std::uint32_t device_id = 0;
  std::array<double, kActiveCables> cable_lengths{};
  std::array<double, kAllCables> tensions{};
  double force_scale = 1.0;
  std::uint32_t source_count = 0;
  std::array<SourceState, kMaxForceSources> sources{};
  LoopTiming timing;
  FaultCounters faults;
};

enum class OperatingStateKind : std::uint32_t {
  kDisabled = ::cdhd::DISABLED,
  kEnabled = ::cdhd::ENABLED,
  kPaused = ::cdhd::PAUSED,
  kFault = ::cdhd::FAULT,
};

/// <dev>/operating_state. `reason` is NUL-terminated (at most kReasonLength chars).
struct OperatingState {
  SampleHeader header;
  std::uint32_t device_id = 0;
  OperatingStateKind state = OperatingStateKind::kDisabled;
  bool homed = false;
  std::array<char, kReasonLength + 1> reason{};

  /// Sets `reason`, truncated to kReasonLength characters. Real-time safe.
  void set_reason(std::string_view text) noexcept;
  [[nodiscard]] std::string_view reason_view() const noexcept;
};

enum class OperatingCommandKind : std::uint32_t {
  kEnable = ::cdhd::COMMAND_ENABLE,
  kDisable = ::cdhd::COMMAND_DISABLE,
  kPause = ::cdhd::COMMAND_PAUSE,
  kResume = ::cdhd::COMMAND_RESUME,
  kHome = ::cdhd::COMMAND_HOME,
  kClearFault = ::cdhd::COMMAND_CLEAR_FAULT,
};

/// <dev>/state_command.
struct OperatingStateCommand {
  SampleHeader header;
  std::uint32_t device_id = 0;
  std::uint32_t issuer_id = 0;
  OperatingCommandKind command = OperatingCommandKind::kDisable;
};

std::string_view to_string(OperatingStateKind state) noexcept;
std::string_view to_string(OperatingCommandKind command) noexcept;
std::string_view to_string(SourceMode mode) noexcept;

}  // namespace cdhd::common::msg

namespace cdhd::common {

/// Binds a generated wire type to its PubSubType and its plain mirror.
/// Specialised below for every topic type: Wire = ::cdhd::X, Plain = msg::X.
template <typename Wire>
struct WireTraits;

#define CDHD_WIRE_TRAITS(NAME, KEYED)                                                   \
  template <>                                                                           \
  struct WireTraits<::cdhd::NAME> {                                                     \
    using Wire = ::cdhd::NAME;                                                          \
    using PubSub = ::cdhd::NAME##PubSubType;                                            \
    using Plain = msg::NAME;                                                            \
    static constexpr bool kKeyed = KEYED;                                               \
    static void to_wire(const Plain& in, Wire& out);                                    \
    static void from_wire(const Wire& in, Plain& out);                                  \
  }

CDHD_WIRE_TRAITS(PoseGrasp, false);
CDHD_WIRE_TRAITS(ForceCommand, true);
CDHD_WIRE_TRAITS(ContactSet, false);
CDHD_WIRE_TRAITS(RobotPose, false);
CDHD_WIRE_TRAITS(RobotWrench, false);
CDHD_WIRE_TRAITS(DeviceStatus, false);
CDHD_WIRE_TRAITS(OperatingState, false);
CDHD_WIRE_TRAITS(OperatingStateCommand, false);

#undef CDHD_WIRE_TRAITS

/// Key of a keyed plain sample (the force source id).
inline std::uint32_t sample_key(const msg::ForceCommand& s) noexcept { return s.source_id; }

}  // namespace cdhd::common
