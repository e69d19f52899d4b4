// libFuzzer: arbitrary bytes as a received <dev>/measured_cp sample at a force source.
// Deserialised with the generated cdhd::PoseGraspPubSubType, converted to the plain type,
// and answered as cdhd-echo does (remote/echo_node.hpp: a foreign device id is ignored;
// echo_wrench gives a non-finite pose zero force). The answer must be finite, within the
// echo's max_force, and answer exactly that pose (pose_seq, pose_stamp_ns).
#include <cmath>
#include <cstdint>

#include "cdhd/common/dds_types.hpp"
#include "cdhd/remote/echo_node.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const cdhd::remote::EchoConfig config = [] {
    cdhd::remote::EchoConfig c;
    c.stiffness = 200.0;
    c.damping = 2.0;
    c.max_force = 5.0;
    c.torque = {0.01, 0.0, -0.01};
    c.validate();
    return c;
  }();
  using Traits = cdhd::common::WireTraits<::cdhd::PoseGrasp>;
  ::cdhd::PoseGrasp wire;
  if (!cdhd::fuzz::deserialize<Traits::PubSub>(data, size, wire)) return 0;
  Traits::Plain pose;
  Traits::from_wire(wire, pose);
  const std::uint32_t device_id = cdhd::common::msg::device_id_for(config.device);
  if (size > 0 && (data[0] & 1) != 0) pose.device_id = device_id;
  if (pose.device_id != device_id) return 0;  // EchoNode::answer ignores a foreign device
  cdhd::common::msg::ForceCommand out;
  cdhd::remote::echo_wrench(config, pose, out);
  double norm2 = 0.0;
  for (const double f : out.force) {
    cdhd::fuzz::require(std::isfinite(f), "answer force finite");
    norm2 += f * f;
  }
  cdhd::fuzz::require(std::sqrt(norm2) <= config.max_force * (1 + 1e-9),
                      "answer force within max_force");
  for (const double m : out.torque) cdhd::fuzz::require(std::isfinite(m), "torque finite");
  cdhd::fuzz::require(std::isfinite(out.grasp_moment), "grasp moment finite");
  cdhd::fuzz::require(out.pose_seq == pose.header.seq && out.pose_stamp_ns == pose.header.stamp_ns,
                      "the answer names the pose it answers");
  cdhd::fuzz::require(out.source_id == config.source_id, "the answer carries our source id");
  return 0;
}
