#pragma once
// Shared set-up of the master tests: the shipped default geometry, a simulated device and a
// haptic loop on an in-process LoopIo, stepped with a simulated clock.

#include <gtest/gtest.h>

#include <memory>

#include "cdhd/device/geometry.hpp"
#include "cdhd/device/sim_device.hpp"
#include "cdhd/master/haptic_loop.hpp"

namespace cdhd::master::test {

inline device::Geometry default_geometry() {
  return device::load_geometry(device::shipped_config("default.yaml"));
}

inline SourceConfig test_source(std::uint32_t id = 7) {
  SourceConfig s;
  s.name = "test" + std::to_string(id);
  s.id = id;
  s.fade_out_s = 0.05;
  s.fade_in_s = 0.2;
  s.hold_s = 0.005;
  return s;
}

/// A servo_cf sample carrying the SI wrench [F (N), M (N*m), τρ (N*m)].
inline msg::ForceCommand force_command(const std::array<double, 7>& wrench, std::uint64_t seq,
                                       std::uint64_t pose_seq) {
  msg::ForceCommand c;
  c.header.seq = seq;
  c.pose_seq = pose_seq;
  for (int i = 0; i < 3; ++i) {
    c.force[i] = wrench[i];
    c.torque[i] = wrench[3 + i];
  }
  c.grasp_moment = wrench[6];
  return c;
}

class LoopFixture : public ::testing::Test {
 protected:
  static constexpr std::int64_t kPeriodNs = 1000000;  // 1 kHz

  /// `power_up`: step until the simulated drives are powered (pretension), as after start-up.
  void build(const device::SimDeviceConfig& sim = {}, LoopConfig config = {},
             bool power_up = true) {
    if (config.sources.empty()) config.sources.push_back(test_source());
    device = std::make_unique<device::SimDevice>(geometry, sim);
    device->configure();
    io = std::make_unique<LocalIo>();
    loop = std::make_unique<HapticLoop>(config, *device, *io);
    now = 1000 * kPeriodNs;
    loop->activate(now);
    if (!power_up) return;
    // The drives take a few cycles to power up (pretension): the loop polls the activation.
    for (int i = 0; i < 100 && !device->enabled(); ++i) (void)step();
    ASSERT_TRUE(device->enabled()) << "the simulated drives did not power up";
  }

  /// One cycle, checking the bounds contract on the way.
  msg::OperatingStateKind step() {
    now += kPeriodNs;
    const msg::OperatingStateKind s = loop->step(now);
    const auto& t = loop->motor_tensions();
    for (int i = 0; i < 8; ++i) {
      EXPECT_GE(t[i], geometry.t_min()) << "cable " << i + 1 << " in " << msg::to_string(s);
      EXPECT_LE(t[i], geometry.t_max()) << "cable " << i + 1 << " in " << msg::to_string(s);
    }
    return s;
  }
  /// Steps until the loop is in `state` (device transitions take a few cycles); false when it
  /// is not there within `max_cycles`.
  bool step_until(msg::OperatingStateKind state, int max_cycles = 100) {
    for (int i = 0; i < max_cycles; ++i) {
      if (step() == state) return true;
    }
    return false;
  }
  void run(int cycles) {
    for (int i = 0; i < cycles; ++i) (void)step();
  }

  /// A force source answering the last pose with `wrench` (SI).
  void send(const std::array<double, 7>& wrench, int source = 0) {
    io->send_force(source, force_command(wrench, ++source_seq[source], loop->pose_seq()),
                   now + 50000);
  }
  void command(msg::OperatingCommandKind kind) {
    msg::OperatingStateCommand c;
    c.command = kind;
    ASSERT_TRUE(loop->commands().push(c));
  }
  void enable() {
    command(msg::OperatingCommandKind::kEnable);
    ASSERT_EQ(step(), msg::OperatingStateKind::kEnabled);
  }

  device::Geometry geometry = default_geometry();
  std::unique_ptr<device::SimDevice> device;
  std::unique_ptr<LocalIo> io;
  std::unique_ptr<HapticLoop> loop;
  std::int64_t now = 0;
  std::array<std::uint64_t, kMaxSources> source_seq{};
};

}  // namespace cdhd::master::test
