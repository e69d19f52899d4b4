// The simulated device through the Device conformance suite.
#include "cdhd/device/sim_device.hpp"
#include "device_conformance.hpp"
#include "model_fixtures.hpp"

namespace cdhd::device::conformance {
namespace {

class SimHarness final : public Harness {
 public:
  explicit SimHarness(const HarnessOptions& options)
      : device_(testing::load("default.yaml"), config(options)) {}

  Device& device() override { return device_; }
  void inject_faults(std::uint32_t bits) override { device_.inject_faults(bits); }
  void set_persistent_faults(std::uint32_t bits) override { device_.set_persistent_faults(bits); }
  void set_frames_lost(bool lost) override { device_.set_frames_lost(lost); }
  void set_stalled(Transition kind, bool stalled) override { device_.set_stalled(kind, stalled); }
  Vec8 applied_tension() override { return device_.applied_tension(); }
  // The simulator has no per-drive power: every motor stays reachable.
  std::uint8_t unpowered_by(std::uint32_t) override { return 0; }

 private:
  static SimDeviceConfig config(const HarnessOptions& options) {
    SimDeviceConfig c;
    c.motion = SimMotion::kLissajous;  // a moving hand: readings change every cycle
    c.amplitude << 5, 5, 5, 0.02, 0.02, 0.02, 0.02;
    c.frequency_hz.setConstant(0.7);
    c.noise_mm = 0.001;
    c.homing_required = options.homing_required;
    return c;
  }
  SimDevice device_;
};

std::unique_ptr<Harness> make_sim_harness(const HarnessOptions& options) {
  return std::make_unique<SimHarness>(options);
}

INSTANTIATE_TEST_SUITE_P(Sim, DeviceConformance,
                         ::testing::Values(ConformanceBackend{"sim", &make_sim_harness}),
                         conformance_name);

}  // namespace
}  // namespace cdhd::device::conformance
