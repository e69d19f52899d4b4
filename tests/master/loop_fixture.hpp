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
  s.stale_after_s = 0.005;
  return s;
}

class LoopFixture : public ::testing::Test {
 protected:
  static constexpr std::int64_t kPeriodNs = 1000000;  // 1 kHz

  void build(const device::SimDeviceConfig& sim = {}, LoopConfig config = {}) {
    if (config.sources.empty()) config.sources.push_back(test_source());
    device = std::make_unique<device::SimDevice>(geometry, sim);
    io = std::make_unique<LocalIo>();
    loop = std::make_unique<HapticLoop>(config, *device, *io);
    now = 1000 * kPeriodNs;
    loop->activate(now);
  }

  /// One cycle, checking the bounds contract on the way.
  OperatingState step() {
    now += kPeriodNs;
    const OperatingState s = loop->step(now);
    const auto& t = loop->motor_tensions();
    for (int i = 0; i < 8; ++i) {
      EXPECT_GE(t[i], geometry.t_min()) << "cable " << i + 1 << " in " << to_string(s);
      EXPECT_LE(t[i], geometry.t_max()) << "cable " << i + 1 << " in " << to_string(s);
    }
    return s;
  }
  void run(int cycles) {
    for (int i = 0; i < cycles; ++i) (void)step();
  }

  /// A force source answering the last pose with `wrench` (SI).
  void send(const std::array<double, 7>& wrench, int source = 0) {
    ForceCommand c;
    c.seq = ++source_seq[source];
    c.echo_seq = loop->pose_seq();
    c.stamp_ns = now;
    c.rx_ns = now + 50000;
    c.wrench = wrench;
    io->send_force(source, c);
  }
  void command(StateCommandKind kind) {
    StateCommand c;
    c.kind = kind;
    c.stamp_ns = now;
    ASSERT_TRUE(loop->commands().push(c));
  }
  void enable() {
    command(StateCommandKind::kEnable);
    ASSERT_EQ(step(), OperatingState::kEnabled);
  }

  device::Geometry geometry = default_geometry();
  std::unique_ptr<device::SimDevice> device;
  std::unique_ptr<LocalIo> io;
  std::unique_ptr<HapticLoop> loop;
  std::int64_t now = 0;
  std::array<std::uint64_t, kMaxSources> source_seq{};
};

}  // namespace cdhd::master::test
