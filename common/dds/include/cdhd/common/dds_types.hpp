#pragma once
// The one place where the stack's plain message types (cdhd/common/messages.hpp) meet the
// generated wire types (fastddsgen, idl/*.idl). The generated classes have accessors and
// user-declared copy operations, so they are not trivially copyable and cannot go through
// LatestValue; every node works with the plain types and the DDS layer converts at its edge.
// Conversion is real-time safe (no heap) except for ContactSet, OperatingState and NodeStatus on
// the wire side (std::vector / fixed_string assignments: done on DDS threads only).

#include <cdhd/idl/common.h>
#include <cdhd/idl/device.h>
#include <cdhd/idl/devicePubSubTypes.h>
#include <cdhd/idl/haptic.h>
#include <cdhd/idl/hapticPubSubTypes.h>
#include <cdhd/idl/node.h>
#include <cdhd/idl/nodePubSubTypes.h>
#include <cdhd/idl/robot.h>
#include <cdhd/idl/robotPubSubTypes.h>

#include <cstdint>

#include "cdhd/common/messages.hpp"

namespace cdhd::common {

/// Binds a generated wire type to its PubSubType and its plain mirror.
/// Specialised below for every topic type: Wire = ::cdhd::X, Plain = msg::X.
template <typename Wire>
struct WireTraits;

#define CDHD_WIRE_TRAITS(NAME, KEYED)                  \
  template <>                                          \
  struct WireTraits<::cdhd::NAME> {                    \
    using Wire = ::cdhd::NAME;                         \
    using PubSub = ::cdhd::NAME##PubSubType;           \
    using Plain = msg::NAME;                           \
    static constexpr bool kKeyed = KEYED;              \
    static void to_wire(const Plain& in, Wire& out);   \
    static void from_wire(const Wire& in, Plain& out); \
  }

CDHD_WIRE_TRAITS(PoseGrasp, false);
CDHD_WIRE_TRAITS(ForceCommand, true);
CDHD_WIRE_TRAITS(ContactSet, false);
CDHD_WIRE_TRAITS(RobotPose, false);
CDHD_WIRE_TRAITS(RobotWrench, false);
CDHD_WIRE_TRAITS(DeviceStatus, false);
CDHD_WIRE_TRAITS(OperatingState, false);
CDHD_WIRE_TRAITS(OperatingStateCommand, false);
CDHD_WIRE_TRAITS(NodeStatus, false);

#undef CDHD_WIRE_TRAITS

/// Key of a keyed plain sample (the force source id).
inline std::uint32_t sample_key(const msg::ForceCommand& s) noexcept {
  return s.source_id;
}

}  // namespace cdhd::common
