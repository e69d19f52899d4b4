// The CAN device through the Device conformance suite, against the simulated CiA 402 drives:
// in-process (synchronous in-process bus) and over CAN-over-UDP on loopback.
#include "test_can_support.hpp"

namespace cdhd::device::conformance {
namespace {

std::unique_ptr<Harness> make_can_inproc(const HarnessOptions& o) {
  return std::make_unique<cantest::CanHarness>(o, false);
}
std::unique_ptr<Harness> make_can_udp(const HarnessOptions& o) {
  return std::make_unique<cantest::CanHarness>(o, true);
}

INSTANTIATE_TEST_SUITE_P(Can, DeviceConformance,
                         ::testing::Values(ConformanceBackend{"can_inproc", &make_can_inproc},
                                           ConformanceBackend{"can_udp", &make_can_udp}),
                         conformance_name);

}  // namespace
}  // namespace cdhd::device::conformance
