#pragma once
// The master's haptic loop on the simulated device and an in-process LoopIo, enabled, for
// the sample fuzz targets: a fuzzed sample goes where DdsIo would put it, then the loop
// steps and the bounds contract is checked (every cable tension in [t_min, t_max], the
// blended wrench finite and within the configured saturation).
#include <cmath>
#include <memory>
#include <string>

#include "cdhd/device/geometry.hpp"
#include "cdhd/device/sim_device.hpp"
#include "cdhd/master/haptic_loop.hpp"
#include "fuzz_support.hpp"

namespace cdhd::fuzz {

namespace msg = cdhd::common::msg;

struct LoopHarness {
  static constexpr std::int64_t kPeriodNs = 1000000;
  static constexpr std::uint32_t kSourceId = 7;
  static constexpr std::uint32_t kDeviceId = 0x1234;

  LoopHarness()
      : geometry(
            device::load_geometry(std::string(CDHD_SOURCE_DIR) + "/deploy/configs/default.yaml")) {
    master::SourceConfig s;
    s.name = "fuzz";
    s.id = kSourceId;
    s.hold_s = 0.005;
    s.fade_in_s = 0.01;
    config.sources.push_back(s);
    device = std::make_unique<device::SimDevice>(geometry, device::SimDeviceConfig{});
    device->configure();
    io = std::make_unique<master::LocalIo>();
    loop = std::make_unique<master::HapticLoop>(config, *device, *io);
    now = 1000 * kPeriodNs;
    loop->activate(now);
    for (int i = 0; i < 100 && !device->enabled(); ++i) step();
    enable();
  }

  void enable() {
    msg::OperatingStateCommand c;
    c.device_id = kDeviceId;
    c.command = msg::OperatingCommandKind::kEnable;
    (void)io->commands.push(c);
    for (int i = 0; i < 20; ++i) step();
  }

  msg::OperatingStateKind step() {
    now += kPeriodNs;
    const msg::OperatingStateKind s = loop->step(now);
    const auto& t = loop->motor_tensions();
    for (int i = 0; i < 8; ++i) {
      require(std::isfinite(t[i]), "cable tension finite");
      require(t[i] >= geometry.t_min() - 1e-9 && t[i] <= geometry.t_max() + 1e-9,
              "cable tension within [t_min, t_max]");
    }
    const auto& b = loop->sources().blended();
    for (int k = 0; k < 7; ++k) require(std::isfinite(b[k]), "blended wrench finite");
    require(b.head<3>().norm() <= config.sources[0].max_force_n * (1 + 1e-9),
            "blended force within the source's max_force_n");
    return s;
  }

  device::Geometry geometry;
  master::LoopConfig config;
  std::unique_ptr<device::SimDevice> device;
  std::unique_ptr<master::LocalIo> io;
  std::unique_ptr<master::HapticLoop> loop;
  std::int64_t now = 0;
};

}  // namespace cdhd::fuzz
