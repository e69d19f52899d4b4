// Plain <-> wire conversion of the DDS types, generically from the field lists
// (cdhd/common/msg_fields.hpp), each checked here against the IDL's members
// (cdhd/idl/idl_fields.hpp, generated at build time from idl/*.idl).
#include "cdhd/common/dds_types.hpp"

#include <algorithm>
#include <cdhd/idl/idl_fields.hpp>
#include <cstring>
#include <string_view>
#include <type_traits>
#include <vector>

namespace cdhd::common {

// Every constant and enum value of the plain vocabulary equals the IDL's.
static_assert(msg::kActiveCables == ::cdhd::ACTIVE_CABLES &&
              msg::kAllCables == ::cdhd::ALL_CABLES &&
              msg::kMaxForceSources == ::cdhd::MAX_FORCE_SOURCES &&
              msg::kMaxContacts == ::cdhd::MAX_CONTACTS &&
              msg::kReasonLength == ::cdhd::REASON_LENGTH);
static_assert(msg::kActiveCables == 8 && msg::kAllCables == 18 && msg::kMaxForceSources == 8 &&
                  msg::kReasonLength == 127 && msg::kMaxContacts == 16,
              "idl/device.idl and idl/haptic.idl use literal bounds: keep them equal to the "
              "constants of idl/common.idl");
static_assert(msg::kDeviceFaultEncoderFrameLost == ::cdhd::DEVICE_FAULT_ENCODER_FRAME_LOST &&
              msg::kDeviceFaultDrive == ::cdhd::DEVICE_FAULT_DRIVE &&
              msg::kDeviceFaultBusOff == ::cdhd::DEVICE_FAULT_BUS_OFF &&
              msg::kDeviceFaultCommunication == ::cdhd::DEVICE_FAULT_COMMUNICATION &&
              msg::kDeviceFaultCommandRejected == ::cdhd::DEVICE_FAULT_COMMAND_REJECTED &&
              msg::kDeviceFaultHoming == ::cdhd::DEVICE_FAULT_HOMING &&
              msg::kDeviceFaultEncoderJump == ::cdhd::DEVICE_FAULT_ENCODER_JUMP);
static_assert(msg::kButtonClutch == ::cdhd::BUTTON_CLUTCH &&
              msg::kButtonPresence == ::cdhd::BUTTON_PRESENCE &&
              msg::kButtonUser1 == ::cdhd::BUTTON_USER_1 &&
              msg::kButtonUser2 == ::cdhd::BUTTON_USER_2);
template <typename Plain, typename Wire>
constexpr bool same(Plain p, Wire w) {
  return static_cast<std::uint32_t>(p) == static_cast<std::uint32_t>(w);
}
static_assert(same(msg::SourceMode::kUnused, ::cdhd::SOURCE_UNUSED) &&
              same(msg::SourceMode::kActive, ::cdhd::SOURCE_ACTIVE) &&
              same(msg::SourceMode::kFadingIn, ::cdhd::SOURCE_FADING_IN) &&
              same(msg::SourceMode::kFadingOut, ::cdhd::SOURCE_FADING_OUT) &&
              same(msg::SourceMode::kLost, ::cdhd::SOURCE_LOST));
static_assert(same(msg::OperatingStateKind::kDisabled, ::cdhd::DISABLED) &&
              same(msg::OperatingStateKind::kEnabled, ::cdhd::ENABLED) &&
              same(msg::OperatingStateKind::kPaused, ::cdhd::PAUSED) &&
              same(msg::OperatingStateKind::kFault, ::cdhd::FAULT));
static_assert(same(msg::OperatingCommandKind::kEnable, ::cdhd::COMMAND_ENABLE) &&
              same(msg::OperatingCommandKind::kDisable, ::cdhd::COMMAND_DISABLE) &&
              same(msg::OperatingCommandKind::kPause, ::cdhd::COMMAND_PAUSE) &&
              same(msg::OperatingCommandKind::kResume, ::cdhd::COMMAND_RESUME) &&
              same(msg::OperatingCommandKind::kHome, ::cdhd::COMMAND_HOME) &&
              same(msg::OperatingCommandKind::kClearFault, ::cdhd::COMMAND_CLEAR_FAULT));
static_assert(same(msg::StateReason::kNone, ::cdhd::REASON_NONE) &&
              same(msg::StateReason::kStartup, ::cdhd::REASON_STARTUP) &&
              same(msg::StateReason::kCommand, ::cdhd::REASON_COMMAND) &&
              same(msg::StateReason::kPresenceLost, ::cdhd::REASON_PRESENCE_LOST) &&
              same(msg::StateReason::kDeviceFault, ::cdhd::REASON_DEVICE_FAULT) &&
              same(msg::StateReason::kEncoderInvalid, ::cdhd::REASON_ENCODER_INVALID) &&
              same(msg::StateReason::kEncoderJump, ::cdhd::REASON_ENCODER_JUMP) &&
              same(msg::StateReason::kDpkNotConverged, ::cdhd::REASON_DPK_NOT_CONVERGED) &&
              same(msg::StateReason::kDeviceWriteFailed, ::cdhd::REASON_DEVICE_WRITE_FAILED) &&
              same(msg::StateReason::kTensionOutOfBounds, ::cdhd::REASON_TENSION_OUT_OF_BOUNDS) &&
              same(msg::StateReason::kHomed, ::cdhd::REASON_HOMED) &&
              same(msg::StateReason::kHomingFailed, ::cdhd::REASON_HOMING_FAILED) &&
              same(msg::StateReason::kDurationElapsed, ::cdhd::REASON_DURATION_ELAPSED) &&
              same(msg::StateReason::kSecondMaster, ::cdhd::REASON_SECOND_MASTER));

static_assert(same(msg::NodeKind::kOther, ::cdhd::NODE_OTHER) &&
              same(msg::NodeKind::kEcho, ::cdhd::NODE_ECHO) &&
              same(msg::NodeKind::kMapper, ::cdhd::NODE_MAPPER) &&
              same(msg::NodeKind::kRobotSim, ::cdhd::NODE_ROBOT_SIM) &&
              same(msg::NodeKind::kRobot, ::cdhd::NODE_ROBOT) &&
              same(msg::NodeKind::kVirtualEnv, ::cdhd::NODE_VIRTUAL_ENV));
static_assert(same(msg::NodeState::kStarting, ::cdhd::NODE_STARTING) &&
              same(msg::NodeState::kWaiting, ::cdhd::NODE_WAITING) &&
              same(msg::NodeState::kActive, ::cdhd::NODE_ACTIVE) &&
              same(msg::NodeState::kHolding, ::cdhd::NODE_HOLDING) &&
              same(msg::NodeState::kFault, ::cdhd::NODE_FAULT));
static_assert(msg::kNodeFollowing == ::cdhd::NODE_FLAG_FOLLOWING &&
              msg::kNodeClutched == ::cdhd::NODE_FLAG_CLUTCHED &&
              msg::kNodeAligning == ::cdhd::NODE_FLAG_ALIGNING &&
              msg::kNodeInContact == ::cdhd::NODE_FLAG_IN_CONTACT &&
              msg::kNodeGrasping == ::cdhd::NODE_FLAG_GRASPING &&
              msg::kNodeMasterLost == ::cdhd::NODE_FLAG_MASTER_LOST &&
              msg::kNodePeerLost == ::cdhd::NODE_FLAG_PEER_LOST);

// Every field list names the members of its IDL struct, in the IDL's order, and every IDL
// struct has a field list: a member added to or removed from idl/*.idl and not from
// msg_fields.hpp (or the reverse) stops the build here.
#define CDHD_CHECK_FIELDS(NAME)                                                                 \
  static_assert(msg::Fields<msg::NAME>::kMembers == std::string_view(::cdhd::idl_fields::NAME), \
                "msg_fields.hpp: CDHD_FIELDS_" #NAME                                            \
                " does not list the members of the IDL "                                        \
                "struct " #NAME " in order (build/idl/generated/cdhd/idl/idl_fields.hpp)");
CDHD_MESSAGES(CDHD_CHECK_FIELDS)
#undef CDHD_CHECK_FIELDS

namespace {

constexpr std::size_t count_names(std::string_view list) {
  return static_cast<std::size_t>(std::count(list.begin(), list.end(), ','));
}
// Plain loops over the characters: GCC 12 with -fsanitize=undefined (the sanitizer build)
// does not evaluate std::string_view::find's null check in a constant expression.
constexpr bool same_chars(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i] != b[i]) return false;
  }
  return true;
}
constexpr bool has_name(std::string_view list, std::string_view name) {
  std::size_t start = 0;
  for (std::size_t i = 0; i < list.size(); ++i) {
    if (list[i] != ',') continue;
    if (same_chars(list.substr(start, i - start), name)) return true;
    start = i + 1;
  }
  return false;
}
#define CDHD_MESSAGE_NAME(NAME) #NAME ","
#define CDHD_HAS_STRUCT(NAME) &&has_name(::cdhd::idl_fields::kStructs, #NAME)
static_assert(count_names(CDHD_MESSAGES(CDHD_MESSAGE_NAME)) ==
                  count_names(::cdhd::idl_fields::kStructs) CDHD_MESSAGES(CDHD_HAS_STRUCT),
              "msg_fields.hpp: CDHD_MESSAGES must name every IDL struct, each once");
#undef CDHD_HAS_STRUCT
#undef CDHD_MESSAGE_NAME

using msg::IsArray;
using msg::Message;

// One member plain -> wire and back, by type; a message member through its own list.
#define CDHD_DECLARE_CONVERSION(NAME)                          \
  void to_wire_struct(const msg::NAME& in, ::cdhd::NAME& out); \
  void from_wire_struct(const ::cdhd::NAME& in, msg::NAME& out);
CDHD_MESSAGES(CDHD_DECLARE_CONVERSION)
#undef CDHD_DECLARE_CONVERSION

template <typename P, typename W>
void to_wire_value(const P& in, W& out) {
  if constexpr (std::is_same_v<P, W>) {
    out = in;
  } else if constexpr (Message<P>) {
    to_wire_struct(in, out);
  } else if constexpr (std::is_enum_v<P> || std::is_enum_v<W>) {
    out = static_cast<W>(in);
  } else if constexpr (std::is_same_v<P, msg::ReasonText>) {
    msg::ReasonText text = in;
    text.back() = '\0';  // the plain array may be full: never read past it
    out = text.data();
  } else {
    static_assert(IsArray<P>::value && IsArray<W>::value &&
                  std::tuple_size_v<P> == std::tuple_size_v<W>);
    for (std::size_t i = 0; i < in.size(); ++i) to_wire_value(in[i], out[i]);
  }
}

template <typename P, typename W>
void from_wire_value(const W& in, P& out) {
  if constexpr (std::is_same_v<P, W>) {
    out = in;
  } else if constexpr (Message<P>) {
    from_wire_struct(in, out);
  } else if constexpr (std::is_enum_v<P> || std::is_enum_v<W>) {
    out = static_cast<P>(in);
  } else if constexpr (std::is_same_v<P, msg::ReasonText>) {
    out = {};
    std::memcpy(out.data(), in.c_str(), std::min<std::size_t>(in.size(), msg::kReasonLength));
  } else {
    static_assert(IsArray<P>::value && IsArray<W>::value &&
                  std::tuple_size_v<P> == std::tuple_size_v<W>);
    for (std::size_t i = 0; i < out.size(); ++i) from_wire_value(in[i], out[i]);
  }
}

// An IDL sequence<ELEM, MAX> <-> the plain array and its count (clamped to MAX).
template <typename P, std::size_t N, typename W>
void to_wire_sequence(const std::array<P, N>& in, std::uint32_t count, std::vector<W>& out) {
  const std::size_t n = std::min<std::size_t>(count, N);
  out.resize(n);
  for (std::size_t i = 0; i < n; ++i) to_wire_value(in[i], out[i]);
}
template <typename P, std::size_t N, typename W>
void from_wire_sequence(const std::vector<W>& in, std::array<P, N>& out, std::uint32_t& count) {
  const std::size_t n = std::min<std::size_t>(in.size(), N);
  count = static_cast<std::uint32_t>(n);
  for (std::size_t i = 0; i < n; ++i) from_wire_value(in[i], out[i]);
  for (std::size_t i = n; i < N; ++i) out[i] = P{};
}

// The entries of a field list as conversion statements (the accessors are named as the
// IDL members). A counted array's count is clamped to its bound both ways.
#define CDHD_TO_WIRE_F(TYPE, NAME, DEFAULT, UNIT) to_wire_value(in.NAME, out.NAME());
#define CDHD_TO_WIRE_A(ELEM, NAME, MAX, COUNT, UNIT) \
  to_wire_value(in.NAME, out.NAME());                \
  out.COUNT(std::min<std::uint32_t>(in.COUNT, msg::MAX));
#define CDHD_TO_WIRE_S(ELEM, NAME, MAX, COUNT, UNIT) \
  to_wire_sequence(in.NAME, in.COUNT, out.NAME());
#define CDHD_FROM_WIRE_F(TYPE, NAME, DEFAULT, UNIT) from_wire_value(in.NAME(), out.NAME);
#define CDHD_FROM_WIRE_A(ELEM, NAME, MAX, COUNT, UNIT) \
  from_wire_value(in.NAME(), out.NAME);                \
  out.COUNT = std::min<std::uint32_t>(out.COUNT, msg::MAX);
#define CDHD_FROM_WIRE_S(ELEM, NAME, MAX, COUNT, UNIT) \
  from_wire_sequence(in.NAME(), out.NAME, out.COUNT);
#define CDHD_DEFINE_CONVERSION(NAME)                                         \
  void to_wire_struct(const msg::NAME& in, ::cdhd::NAME& out) {              \
    CDHD_FIELDS_##NAME(CDHD_TO_WIRE_F, CDHD_TO_WIRE_A, CDHD_TO_WIRE_S)       \
  }                                                                          \
  void from_wire_struct(const ::cdhd::NAME& in, msg::NAME& out) {            \
    CDHD_FIELDS_##NAME(CDHD_FROM_WIRE_F, CDHD_FROM_WIRE_A, CDHD_FROM_WIRE_S) \
  }
CDHD_MESSAGES(CDHD_DEFINE_CONVERSION)

}  // namespace

#define CDHD_WIRE_CONVERSION(NAME)                                       \
  void WireTraits<::cdhd::NAME>::to_wire(const Plain& in, Wire& out) {   \
    to_wire_struct(in, out);                                             \
  }                                                                      \
  void WireTraits<::cdhd::NAME>::from_wire(const Wire& in, Plain& out) { \
    from_wire_struct(in, out);                                           \
  }
CDHD_WIRE_CONVERSION(PoseGrasp)
CDHD_WIRE_CONVERSION(ForceCommand)
CDHD_WIRE_CONVERSION(ContactSet)
CDHD_WIRE_CONVERSION(RobotPose)
CDHD_WIRE_CONVERSION(RobotWrench)
CDHD_WIRE_CONVERSION(DeviceStatus)
CDHD_WIRE_CONVERSION(OperatingState)
CDHD_WIRE_CONVERSION(OperatingStateCommand)
CDHD_WIRE_CONVERSION(NodeStatus)

}  // namespace cdhd::common
