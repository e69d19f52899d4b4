// libFuzzer: arbitrary bytes as a received <dev>/servo_cf sample. Deserialised with the
// generated cdhd::ForceCommandPubSubType (as a Fast DDS DataReader does), converted to the
// plain type (WireTraits::from_wire, the only conversion), routed by source id as DdsIo's
// keyed reader does, and validated by the master's SourceArbiter inside a running, enabled
// HapticLoop (non-finite or out-of-range wrenches and stale answers rejected and counted).
// The loop then steps: every cable stays in [t_min, t_max], the blended wrench stays finite
// and saturated. A crash, a sanitizer report or a violated bound fails.
#include <cstdint>

#include "cdhd/common/dds_types.hpp"
#include "loop_harness.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static cdhd::fuzz::LoopHarness h;
  using Traits = cdhd::common::WireTraits<::cdhd::ForceCommand>;
  ::cdhd::ForceCommand wire;
  if (!cdhd::fuzz::deserialize<Traits::PubSub>(data, size, wire)) return 0;
  Traits::Plain c;
  Traits::from_wire(wire, c);
  // Half the inputs answer the newest pose, so the later checks (range, skew) are reached.
  if (size > 0 && (data[0] & 1) != 0) {
    cdhd::fuzz::msg::PoseGrasp p;
    if (h.io->pose.read(p)) {
      c.pose_seq = p.header.seq;
      c.source_id = cdhd::fuzz::LoopHarness::kSourceId;
    }
  }
  const int index = h.loop->sources().index_of(c.source_id);
  if (index >= 0) h.io->send_force(index, c, h.now);  // an unknown key is dropped by DdsIo
  for (int i = 0; i < 3; ++i) (void)h.step();
  if (h.loop->state() != cdhd::fuzz::msg::OperatingStateKind::kEnabled) h.enable();
  return 0;
}
