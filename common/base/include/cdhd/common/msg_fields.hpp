#pragma once
// One field list per message: the only place, besides the IDL (idl/*.idl, the wire format),
// where a message's members are written out. Each list is an X-macro; from it come
//   - the plain struct (messages.hpp: fixed size, trivially copyable, used in the 1 kHz loop),
//   - the wire conversion (common/dds/src/dds_types.cpp: the generated types have accessors
//     named as the IDL members, `wire.NAME()`, so the macro writes each copy),
//   - the JSON form (msg_json.hpp, through msg::Fields<T>::each below).
// The build extracts every IDL struct's member names in order (idl/idl_fields.py, run by
// idl/CMakeLists.txt) and dds_types.cpp static_asserts that each list names the same members
// in the same order, and that every IDL struct has a list: a member added to the IDL and
// forgotten here fails the build, and so does one here the IDL lacks.
//
// Why an X-macro and not a generator writing the structs from the IDL: the plain struct
// keeps what the IDL cannot say (defaults, enum class types of the plain vocabulary, the
// JSON unit, the count of a bounded sequence) next to the member it belongs to, the code
// stays readable C++ in the source tree, and fastddsgen 2.3 has no custom templates.
//
// Entries (a list takes the three callbacks F, A, S and uses those it needs):
//   F(TYPE, NAME, DEFAULT, UNIT)          one IDL member of a plain type
//   A(ELEM, NAME, MAX, COUNT, UNIT)       an IDL array ELEM NAME[MAX] whose first COUNT entries
//                                         are valid; COUNT is an IDL member listed before it
//   S(ELEM, NAME, MAX, COUNT, UNIT)       an IDL sequence<ELEM, MAX>: in the plain struct an
//                                         array of MAX and a std::uint32_t COUNT (plain only)
// UNIT names a tag of msg::unit below: the JSON key is NAME followed by the unit's suffix
// ("position" in m -> "position_m"; SI units: m, rad, N, N*m, s). `flat` writes a nested
// struct's members into its parent's JSON object (the header: "stamp_ns", "seq"); `wrench`
// writes a 7-DOF wrench as {"force_n", "moment_nm", "grasp_moment_nm"}.
// Commas inside a TYPE or DEFAULT need an alias or a constant (messages.hpp has them).

#include <array>
#include <cstddef>
#include <string_view>
#include <type_traits>

namespace cdhd::common::msg {

/// JSON units of the field lists: each tag's suffix ends the member's key.
namespace unit {
// clang-format off
struct none   { static constexpr std::string_view suffix = ""; };
struct flat   { static constexpr std::string_view suffix = ""; };  // members into the parent
struct m      { static constexpr std::string_view suffix = "_m"; };
struct m_s    { static constexpr std::string_view suffix = "_m_s"; };
struct rad    { static constexpr std::string_view suffix = "_rad"; };
struct rad_s  { static constexpr std::string_view suffix = "_rad_s"; };
struct n      { static constexpr std::string_view suffix = "_n"; };
struct nm     { static constexpr std::string_view suffix = "_nm"; };
struct wxyz   { static constexpr std::string_view suffix = "_wxyz"; };  // unit quaternion
struct wrench { static constexpr std::string_view suffix = ""; };  // {force_n, moment_nm, ...}
// clang-format on
}  // namespace unit

// clang-format off
#define CDHD_FIELDS_SampleHeader(F, A, S)                                                     \
  F(std::uint64_t, stamp_ns, 0, none)  /* CLOCK_REALTIME ns; set by the Writer when left 0 */ \
  F(std::uint64_t, seq, 0, none)       /* set by the Writer (1, 2, 3, ...) */

#define CDHD_FIELDS_PoseGrasp(F, A, S)                                  \
  F(SampleHeader, header, {}, flat)                                     \
  F(std::uint32_t, device_id, 0, none)                                  \
  F(Vec3, position, {}, m)                                              \
  F(Quat, orientation, kIdentityQuat, wxyz)                             \
  F(Vec3, linear_velocity, {}, m_s)                                     \
  F(Vec3, angular_velocity, {}, rad_s)                                  \
  F(double, grasp, 0.0, rad)                                            \
  F(double, grasp_rate, 0.0, rad_s)                                     \
  F(std::uint32_t, buttons, 0, none)  /* kButton* bits */

#define CDHD_FIELDS_ForceCommand(F, A, S)                                                   \
  F(std::uint32_t, source_id, 0, none)                                                      \
  F(SampleHeader, header, {}, flat)                                                         \
  F(std::uint64_t, pose_seq, 0, none)                                                       \
  F(std::uint64_t, pose_stamp_ns, 0, none)                                                  \
  F(std::uint64_t, origin_stamp_ns, 0, none) /* through a robot: the pose its state answers */ \
  F(Vec3, force, {}, n)                                                                     \
  F(Vec3, torque, {}, nm)                                                                   \
  F(double, grasp_moment, 0.0, nm)

#define CDHD_FIELDS_Contact(F, A, S)      \
  F(std::uint32_t, object_id, 0, none)    \
  F(Vec3, point, {}, m)                   \
  F(Vec3, normal, {}, none)  /* unit */   \
  F(double, depth, 0.0, m)                \
  F(Vec3, force, {}, n)

#define CDHD_FIELDS_ContactSet(F, A, S)   \
  F(SampleHeader, header, {}, flat)       \
  F(std::uint32_t, source_id, 0, none)    \
  S(Contact, contacts, kMaxContacts, count, none)

#define CDHD_FIELDS_RobotPose(F, A, S)                                                    \
  F(SampleHeader, header, {}, flat)                                                       \
  F(std::uint32_t, robot_id, 0, none)                                                     \
  F(Vec3, position, {}, m)                                                                \
  F(Quat, orientation, kIdentityQuat, wxyz)                                               \
  F(double, jaw, 0.0, rad)                                                                \
  F(std::uint64_t, command_seq, 0, none)      /* measured_cp: servo_cp last applied (0) */ \
  F(std::uint64_t, command_stamp_ns, 0, none) /* measured_cp: its stamp */

#define CDHD_FIELDS_RobotWrench(F, A, S)                                               \
  F(SampleHeader, header, {}, flat)                                                    \
  F(std::uint32_t, robot_id, 0, none)                                                  \
  F(Vec3, force, {}, n)                                                                \
  F(Vec3, torque, {}, nm)                                                              \
  F(double, jaw_effort, 0.0, nm)                                                       \
  F(std::uint64_t, command_seq, 0, none)      /* seq of the servo_cp last applied (0) */ \
  F(std::uint64_t, command_stamp_ns, 0, none) /* its stamp */

#define CDHD_FIELDS_SourceState(F, A, S)                                                  \
  F(std::uint32_t, source_id, 0, none)                                                    \
  F(SourceMode, mode, SourceMode::kUnused, none)                                          \
  F(double, weight, 0.0, none)           /* fade weight in [0, 1] */                      \
  F(std::uint64_t, received, 0, none)    /* samples received (accepted + rejected) */     \
  F(std::uint64_t, accepted, 0, none)                                                     \
  F(std::uint64_t, rejected, 0, none)    /* non-finite or out-of-range */                 \
  F(std::uint64_t, superseded, 0, none)  /* a newer one came within the same cycle */     \
  F(std::uint64_t, lost, 0, none)        /* missing from the source's sequence */         \
  F(std::uint64_t, deadline_missed, 0, none) /* counted; the hold decides */              \
  F(std::uint64_t, writer_restarts, 0, none) /* the source's sequence went backwards */   \
  F(std::uint64_t, competing, 0, none)   /* samples of a second writer of this id */      \
  F(double, round_trip_us, 0.0, none)    /* last pose -> force round trip */

#define CDHD_FIELDS_LoopTiming(F, A, S)                                                    \
  F(double, rate_hz, 0.0, none)                                                            \
  F(std::uint64_t, cycles, 0, none)                                                        \
  F(std::uint64_t, overruns, 0, none)         /* cycles that ended after their period */   \
  F(std::uint64_t, skipped_periods, 0, none)  /* periods lost to overruns or stalls */     \
  F(double, period_jitter_p50_us, 0.0, none)  /* |actual - nominal period| since start */  \
  F(double, period_jitter_p99_us, 0.0, none)                                               \
  F(double, period_jitter_max_us, 0.0, none)                                               \
  F(double, cycle_time_max_us, 0.0, none)     /* computation time per cycle */

#define CDHD_FIELDS_LoopCounters(F, A, S)                                                    \
  F(std::uint64_t, cycles, 0, none)                                                          \
  F(std::uint64_t, poses, 0, none)                                                           \
  F(std::uint64_t, rejected_samples, 0, none)       /* all sources */                        \
  F(std::uint64_t, deadline_misses, 0, none)        /* all sources */                        \
  F(std::uint64_t, liveliness_lost, 0, none)        /* all sources */                        \
  F(std::uint64_t, scaled_cycles, 0, none)          /* cycles whose wrench was scaled */     \
  F(std::uint64_t, dpk_cold, 0, none)               /* cold starts of the DPK */             \
  F(std::uint64_t, dpk_failures, 0, none)           /* the DPK did not converge */           \
  F(std::uint64_t, distribution_failures, 0, none)  /* no distribution: pretension held */   \
  F(std::uint64_t, encoder_faults, 0, none)         /* invalid readings, implausible jumps */ \
  F(std::uint64_t, device_faults, 0, none)          /* cycles the device reported a fault */ \
  F(std::uint64_t, device_write_errors, 0, none)                                             \
  F(std::uint64_t, transitions, 0, none)                                                     \
  F(std::uint64_t, commands, 0, none)                                                        \
  F(std::uint64_t, commands_refused, 0, none)       /* refused in the state, or unsupported */ \
  F(std::uint64_t, stalls, 0, none)                 /* gaps of > stall_periods */            \
  F(std::uint64_t, events_dropped, 0, none)         /* log events lost (log full) */       \
  F(std::uint64_t, refused_unknown_instances, 0, none) /* servo_cf of unconfigured ids */

#define CDHD_FIELDS_DeviceStatus(F, A, S)                                                   \
  F(SampleHeader, header, {}, flat)                                                         \
  F(std::uint32_t, device_id, 0, none)                                                      \
  F(OperatingStateKind, state, OperatingStateKind::kDisabled, none)                         \
  F(StateReason, reason, StateReason::kStartup, none)                                       \
  F(std::uint32_t, device_faults, 0, none)          /* device::DeviceFault bits */          \
  F(CableLengths, cable_lengths, {}, m)                                                     \
  F(Tensions, tensions, {}, n)                      /* as commanded */                      \
  F(double, force_scale, 1.0, none)  /* s of the rendered wrench s*f (1: fully rendered) */ \
  F(Wrench7, wrench, {}, wrench)     /* rendered wrench s*f */                              \
  F(Wrench7, requested, {}, wrench)  /* blended wrench f before scaling */                  \
  F(std::uint32_t, dpk_iterations, 0, none)                                                 \
  F(double, dpk_residual, 0.0, m)                                                           \
  F(std::uint32_t, source_count, 0, none)                                                   \
  A(SourceState, sources, kMaxForceSources, source_count, none)                             \
  F(LoopTiming, timing, {}, none)                                                           \
  F(LoopCounters, counters, {}, none)

#define CDHD_FIELDS_OperatingState(F, A, S)                                     \
  F(SampleHeader, header, {}, flat)                                             \
  F(std::uint32_t, device_id, 0, none)                                          \
  F(OperatingStateKind, state, OperatingStateKind::kDisabled, none)             \
  F(bool, homed, false, none)                                                   \
  F(StateReason, reason_code, StateReason::kStartup, none)                      \
  F(std::uint32_t, device_faults, 0, none)                                      \
  F(std::uint64_t, transitions, 0, none)                                        \
  F(ReasonText, reason, {}, none)  /* NUL-terminated, at most kReasonLength chars */

#define CDHD_FIELDS_OperatingStateCommand(F, A, S)                          \
  F(SampleHeader, header, {}, flat)                                         \
  F(std::uint32_t, device_id, 0, none)                                      \
  F(std::uint32_t, issuer_id, 0, none)                                      \
  F(OperatingCommandKind, command, OperatingCommandKind::kDisable, none)

#define CDHD_FIELDS_NodeStatus(F, A, S)                                 \
  F(SampleHeader, header, {}, flat)                                     \
  F(std::uint32_t, node_id, 0, none)                                    \
  F(NodeKind, kind, NodeKind::kOther, none)                             \
  F(NodeState, state, NodeState::kStarting, none)                       \
  F(std::uint32_t, flags, 0, none)  /* kNode* bits */                   \
  F(std::uint64_t, cycles, 0, none)                                     \
  F(std::uint64_t, overruns, 0, none)                                   \
  F(std::uint64_t, received, 0, none)                                   \
  F(std::uint64_t, lost, 0, none)                                       \
  F(std::uint64_t, rejected, 0, none)                                   \
  F(std::uint64_t, deadline_missed, 0, none)                            \
  F(double, round_trip_p50_us, 0.0, none)                               \
  F(double, round_trip_p99_us, 0.0, none)                               \
  F(Vec3, force, {}, n)                                                 \
  F(double, grasp_moment, 0.0, nm)                                      \
  F(ReasonText, reason, {}, none)

/// Every message with a field list, nested ones included (X(NAME) per message). Each must be
/// an IDL struct, and every IDL struct must be here (dds_types.cpp checks both).
#define CDHD_MESSAGES(X)                                                                   \
  X(SampleHeader) X(SourceState) X(LoopTiming) X(LoopCounters) X(DeviceStatus)             \
  X(OperatingState) X(OperatingStateCommand) X(PoseGrasp) X(ForceCommand) X(Contact)       \
  X(ContactSet) X(NodeStatus) X(RobotPose) X(RobotWrench)
// clang-format on

// The plain members of a list (messages.hpp: `CDHD_FIELDS_X(CDHD_MSG_DECLARE_F, _A, _S)`).
#define CDHD_MSG_DECLARE_F(TYPE, NAME, DEFAULT, UNIT) TYPE NAME = DEFAULT;
#define CDHD_MSG_DECLARE_A(ELEM, NAME, MAX, COUNT, UNIT) std::array<ELEM, MAX> NAME{};
#define CDHD_MSG_DECLARE_S(ELEM, NAME, MAX, COUNT, UNIT) \
  std::uint32_t COUNT = 0; /* valid entries of NAME */   \
  std::array<ELEM, MAX> NAME{};

// The members' names as one string literal, "a,b,c," (compared with the IDL's).
#define CDHD_MSG_NAME_F(TYPE, NAME, DEFAULT, UNIT) #NAME ","
#define CDHD_MSG_NAME_A(ELEM, NAME, MAX, COUNT, UNIT) #NAME ","
#define CDHD_MSG_NAME_S(ELEM, NAME, MAX, COUNT, UNIT) #NAME ","

/// Walks the members of a message (specialised for every message in messages.hpp):
///   v.field(key_base, unit_tag, member)       F entries, and the COUNT of an S entry
///   v.counted(key_base, unit_tag, array, count) A and S entries (count: the COUNT member)
/// `key_base` is the member's name; the JSON key is key_base + unit_tag.suffix.
template <typename T>
struct Fields;

/// A type with a field list (every plain message, and the structs nested in one).
template <typename T>
concept Message = requires {
  Fields<T>::kName;
};

/// std::array<T, N>: what the generic walkers over the lists (the wire conversion, the JSON
/// form, the tests) recurse into element by element.
template <typename T>
struct IsArray : std::false_type {};
template <typename T, std::size_t N>
struct IsArray<std::array<T, N>> : std::true_type {};

#define CDHD_MSG_VISIT_F(TYPE, NAME, DEFAULT, UNIT) v.field(#NAME, unit::UNIT{}, s.NAME);
#define CDHD_MSG_VISIT_A(ELEM, NAME, MAX, COUNT, UNIT) \
  v.counted(#NAME, unit::UNIT{}, s.NAME, s.COUNT);
#define CDHD_MSG_VISIT_S(ELEM, NAME, MAX, COUNT, UNIT) \
  v.field(#COUNT, unit::none{}, s.COUNT);              \
  v.counted(#NAME, unit::UNIT{}, s.NAME, s.COUNT);

/// The struct NAME from its list, with ==, and its Fields<NAME>. The optional second
/// argument: more members (functions).
// clang-format off
#define CDHD_MSG_STRUCT(NAME, ...)                                                    \
  struct NAME {                                                                       \
    CDHD_FIELDS_##NAME(CDHD_MSG_DECLARE_F, CDHD_MSG_DECLARE_A, CDHD_MSG_DECLARE_S)    \
    __VA_ARGS__                                                                       \
    friend bool operator==(const NAME&, const NAME&) = default;                       \
  };                                                                                  \
  template <>                                                                         \
  struct Fields<NAME> {                                                               \
    static constexpr std::string_view kName = #NAME;                                  \
    static constexpr std::string_view kMembers =                                      \
        CDHD_FIELDS_##NAME(CDHD_MSG_NAME_F, CDHD_MSG_NAME_A, CDHD_MSG_NAME_S);        \
    template <typename Self, typename Visitor>                                        \
    static void each(Self& s, Visitor&& v) {                                          \
      CDHD_FIELDS_##NAME(CDHD_MSG_VISIT_F, CDHD_MSG_VISIT_A, CDHD_MSG_VISIT_S)        \
    }                                                                                 \
  };
// clang-format on

}  // namespace cdhd::common::msg
