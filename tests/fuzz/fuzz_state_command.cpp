// libFuzzer: arbitrary bytes as a received <dev>/state_command sample. Deserialised with the
// generated cdhd::OperatingStateCommandPubSubType, converted to the plain type, filtered by
// device id as DdsIo::pop_command does, and applied by the master's haptic loop (its safety
// supervisor: unknown command codes refused, transitions only where allowed). The loop then
// steps: every cable stays in [t_min, t_max] in whatever state the command led to.
#include <cstdint>

#include "cdhd/common/dds_types.hpp"
#include "loop_harness.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static cdhd::fuzz::LoopHarness h;
  using Traits = cdhd::common::WireTraits<::cdhd::OperatingStateCommand>;
  ::cdhd::OperatingStateCommand wire;
  if (!cdhd::fuzz::deserialize<Traits::PubSub>(data, size, wire)) return 0;
  Traits::Plain c;
  Traits::from_wire(wire, c);
  // Half the inputs carry this device's id, so the supervisor sees them.
  if (size > 0 && (data[0] & 1) != 0) c.device_id = cdhd::fuzz::LoopHarness::kDeviceId;
  if (c.device_id == cdhd::fuzz::LoopHarness::kDeviceId) (void)h.io->commands.push(c);
  for (int i = 0; i < 5; ++i) (void)h.step();
  return 0;
}
