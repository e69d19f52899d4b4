// The loop drives the device lifecycle: activation, homing and fault reset are requests whose
// results it polls; commands complete or are refused with them, never block a cycle.
#include <gtest/gtest.h>

#include "loop_fixture.hpp"

namespace cdhd::master::test {
namespace {

using Kind = msg::OperatingStateKind;
using Command = msg::OperatingCommandKind;

class LoopLifecycleTest : public LoopFixture {
 protected:
  static int count(HapticLoop& l, LoopEventKind kind) {
    int n = 0;
    LoopEvent e;
    while (l.events().pop(e)) n += e.kind == kind ? 1 : 0;
    return n;
  }
};

TEST_F(LoopLifecycleTest, EnableDuringPowerUpCompletesWhenTheDrivesAreOn) {
  device::SimDeviceConfig sim;
  sim.activate_polls = 20;
  build(sim, {}, false);
  ASSERT_EQ(step(), Kind::kDisabled);  // a pose first
  command(Command::kEnable);
  int cycles = 0;
  while (step() != Kind::kEnabled && cycles < 100) ++cycles;
  EXPECT_GE(cycles, 15);  // not before the activation completed
  EXPECT_LT(cycles, 100);
  EXPECT_TRUE(device->enabled());
  EXPECT_EQ(loop->counters().commands_refused, 0u);
}

TEST_F(LoopLifecycleTest, HomingRequiredKeepsTheDeviceUnpoweredUntilHomed) {
  device::SimDeviceConfig sim;
  sim.homing_required = true;
  sim.homing_time_s = 0.05;
  build(sim, {}, false);
  run(20);
  EXPECT_EQ(loop->state(), Kind::kDisabled);  // not homed: no pose, but no fault either
  EXPECT_FALSE(loop->pose_valid());
  EXPECT_FALSE(device->enabled());
  msg::OperatingState st;
  ASSERT_TRUE(io->state.read(st));
  EXPECT_FALSE(st.homed);

  command(Command::kEnable);  // no pose: refused
  EXPECT_EQ(step(), Kind::kDisabled);
  EXPECT_EQ(loop->counters().commands_refused, 1u);

  command(Command::kHome);
  run(30);
  EXPECT_FALSE(device->homed());  // homing takes 50 ms
  run(40);
  EXPECT_TRUE(device->homed());
  EXPECT_EQ(loop->reason(), msg::StateReason::kHomed);
  ASSERT_TRUE(io->state.read(st));
  EXPECT_TRUE(st.homed);
  for (int i = 0; i < 100 && !device->enabled(); ++i) (void)step();
  EXPECT_TRUE(device->enabled());  // powered after homing
  EXPECT_TRUE(loop->pose_valid());
  enable();
}

TEST_F(LoopLifecycleTest, HomeIsRefusedWhileRenderingAndRehomesWhenDisabled) {
  build();
  enable();
  command(Command::kHome);
  EXPECT_EQ(step(), Kind::kEnabled);
  EXPECT_EQ(loop->counters().commands_refused, 1u);
  command(Command::kDisable);
  EXPECT_EQ(step(), Kind::kDisabled);
  command(Command::kHome);  // powered: the drives go off, home, and power up again
  for (int i = 0; i < 400 && loop->reason() != msg::StateReason::kHomed; ++i) (void)step();
  EXPECT_EQ(loop->reason(), msg::StateReason::kHomed);
  for (int i = 0; i < 100 && !device->enabled(); ++i) (void)step();
  EXPECT_TRUE(device->enabled());
  EXPECT_EQ(loop->counters().commands_refused, 1u);
}

TEST_F(LoopLifecycleTest, AStalledActivationIsAFaultNotAHang) {
  device::SimDeviceConfig sim;
  sim.activate_timeout_s = 0.05;
  build(sim, {}, false);
  device->set_stalled(device::Transition::kActivate, true);
  // The activation requested at start-up never completes: its timeout (50 ms) makes it fail.
  EXPECT_TRUE(step_until(Kind::kFault, 200));
  EXPECT_EQ(loop->reason(), msg::StateReason::kDeviceFault);
  EXPECT_FALSE(device->enabled());
}

TEST_F(LoopLifecycleTest, APowerUpThatStallsAfterAFaultClearIsAFault) {
  LoopConfig cfg;
  cfg.fault_hold_s = 0.01;
  device::SimDeviceConfig sim;
  sim.activate_timeout_s = 0.05;  // 50 cycles
  build(sim, cfg);
  enable();
  device->inject_faults(device::kFaultDrive);
  ASSERT_EQ(step(), Kind::kFault);
  run(30);  // drives off after the hold
  EXPECT_FALSE(device->enabled());
  command(Command::kClearFault);
  ASSERT_TRUE(step_until(Kind::kDisabled));
  device->set_stalled(device::Transition::kActivate, true);  // the power-up after the clear stalls
  ASSERT_TRUE(step_until(Kind::kFault, 200));
  EXPECT_EQ(loop->reason(), msg::StateReason::kDeviceFault);
}

TEST_F(LoopLifecycleTest, UnsupportedCommandIsRefusedAndCountedNotDropped) {
  build();
  (void)count(*loop, LoopEventKind::kCommandUnsupported);
  msg::OperatingStateCommand c;
  c.command = static_cast<Command>(42);  // a value no loop knows (from a foreign peer)
  ASSERT_TRUE(loop->commands().push(c));
  EXPECT_EQ(step(), Kind::kDisabled);
  EXPECT_EQ(loop->counters().commands, 1u);
  EXPECT_EQ(loop->counters().commands_refused, 1u);
  EXPECT_EQ(count(*loop, LoopEventKind::kCommandUnsupported), 1);
}

/// A LocalIo whose transport reports another master on the device.
class SecondMasterIo final : public LoopIo {
 public:
  explicit SecondMasterIo(LocalIo& inner) : inner_(inner) {}
  std::uint64_t post_pose(const msg::PoseGrasp& p) noexcept override { return inner_.post_pose(p); }
  void post_state(const msg::OperatingState& s) noexcept override { inner_.post_state(s); }
  void post_status(const msg::DeviceStatus& s) noexcept override { inner_.post_status(s); }
  bool read_force(int i, ReceivedForce& out) noexcept override { return inner_.read_force(i, out); }
  SourceLink link(int i) noexcept override { return inner_.link(i); }
  bool pop_command(msg::OperatingStateCommand& out) noexcept override {
    return inner_.pop_command(out);
  }
  bool foreign_master() noexcept override { return other.load(); }
  std::atomic<bool> other{false};

 private:
  LocalIo& inner_;
};

TEST_F(LoopLifecycleTest, ASecondMasterFaultsAnEnabledLoopAndBlocksEnable) {
  device = std::make_unique<device::SimDevice>(geometry, device::SimDeviceConfig{});
  device->configure();
  io = std::make_unique<LocalIo>();
  SecondMasterIo two(*io);
  LoopConfig cfg;
  cfg.sources.push_back(test_source());
  loop = std::make_unique<HapticLoop>(cfg, *device, two);
  now = 1000 * kPeriodNs;
  loop->activate(now);
  for (int i = 0; i < 100 && !device->enabled(); ++i) (void)step();
  enable();
  two.other = true;  // another master appears on this device's topics
  EXPECT_EQ(step(), Kind::kFault);
  EXPECT_EQ(loop->reason(), msg::StateReason::kSecondMaster);
  command(Command::kClearFault);
  ASSERT_TRUE(step_until(Kind::kDisabled));
  command(Command::kEnable);  // still there: refused
  run(5);
  EXPECT_EQ(loop->state(), Kind::kDisabled);
  EXPECT_GE(loop->counters().commands_refused, 1u);
  two.other = false;  // gone: the operator may enable again
  command(Command::kEnable);
  EXPECT_TRUE(step_until(Kind::kEnabled));
}

}  // namespace
}  // namespace cdhd::master::test
