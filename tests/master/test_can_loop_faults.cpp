// Faults end to end on the CAN device: the haptic loop (HapticLoop + SafetySupervisor) drives
// the `can` backend, whose eight CiA 402 drives are the drive simulator on a synchronous
// in-process bus (one simulated time line: the loop's cycle times are the frames' stamps, so
// nothing here depends on the machine's load). Each fault is switched on in the simulated
// drives while the loop is ENABLED and renders a force (the drives' torques away from t_min);
// the loop must go to FAULT with the fault's reason within its bound and command t_min; every
// drive the device can still reach must apply t_min while the loop holds (read from the
// simulated drives: the torque each commands and its actual torque, not from the device's
// book-keeping), also in the faults in which the device refuses the loop's writes (it holds
// t_min itself); and the drives must be disabled (their CiA 402 state, their target torque)
// once the configured hold time is over, not before.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <memory>
#include <string>

#include "alloc_trap.hpp"
#include "cdhd/device/can_device.hpp"
#include "cdhd/device/can_drive_sim.hpp"
#include "loop_fixture.hpp"

namespace cdhd::master::test {
namespace {

using device::CanDevice;
using device::CanDeviceConfig;
using device::can::DriveSim;
using State402 = device::canopen::cia402::State;

constexpr std::int64_t kPeriodNs = 1'000'000;
constexpr double kLoopHoldS = 0.1;       // loop.fault_hold_s: FAULT holds t_min this long
constexpr int kHoldCycles = 100;         // ... in 1 kHz cycles
constexpr double kDriveHoldS = 0.2;      // the drives' own hold after a lost master heartbeat
constexpr int kTorqueSettleCycles = 20;  // 10 time constants of the drives' torque response
constexpr double kGapWindowS = 0.03;  // device.can.tpdo_gap_window_s: TPDOs missing longer: FAULT
constexpr int kGapWindowCycles = 30;
// The force the operator feels before each fault (N): the drives' torques are then not t_min.
constexpr std::array<double, 7> kWrench{3.0, -2.0, 2.5, 0.0, 0.0, 0.0, 0.0};

// Configure time runs on this clock (1 µs per call), ending well before the loop's first cycle.
std::atomic<std::int64_t> g_clock{0};
std::int64_t configure_clock() {
  return g_clock.fetch_add(1000);
}

CanDeviceConfig can_config() {
  CanDeviceConfig c;
  for (int j = 0; j < 8; ++j) {
    c.cables[j].node_id = j + 1;
    c.cables[j].zero_offset_counts = 1000.0 * (j + 1) - 37.0;
    c.cables[j].max_torque_mnm = 2000.0;
  }
  c.sync_window_s = 0.0;  // the in-process drives answer inside the SYNC's send
  c.tpdo_gap_window_s = kGapWindowS;
  c.sdo_timeout_s = 0.05;
  c.drive_heartbeat_s = 0.05;
  c.drive_heartbeat_timeout_s = 0.25;
  c.drive_consumer_timeout_s = 0.1;
  c.fault_hold_s = kDriveHoldS;
  c.encoder_jump_mm = 5.0;
  c.activate_timeout_s = 0.2;
  c.deactivate_timeout_s = 0.05;
  c.homing_required = false;
  return c;
}

class CanLoopFaults : public ::testing::Test {
 protected:
  void SetUp() override {
    config_ = can_config();
    build();
  }
  /// (Re)builds the drives, the device and the loop from config_.
  void build() {
    loop_.reset();
    device_.reset();
    sim_.reset();
    g_clock.store(500'000'000);
    device::can::DriveSimConfig s = device::drive_sim_config(config_);
    s.plant.motion = device::SimMotion::kLissajous;  // the operator's hand moves a little
    s.plant.amplitude << 3, 3, 3, 0.01, 0.01, 0.01, 0.01;
    s.plant.frequency_hz.setConstant(0.5);
    device::can::InProcessPair pair = device::can::make_in_process_pair(8192);
    sim_bus_ = std::move(pair.b);
    sim_ = std::make_unique<DriveSim>(geometry_, s, *sim_bus_);
    sim_bus_->set_on_delivery([this] { sim_->process(0); });
    device_ = std::make_unique<CanDevice>(geometry_, config_,
                                          CanDevice::Options{std::move(pair.a), &configure_clock});
    device_->configure();
    ASSERT_LT(g_clock.load(), now_) << "configure ran past the loop's start";
    LoopConfig lc;
    lc.fault_hold_s = kLoopHoldS;
    lc.sources.push_back(test_source());
    io_ = std::make_unique<LocalIo>();
    loop_ = std::make_unique<HapticLoop>(lc, *device_, *io_);
  }

  /// The loop starts (powering the drives to pretension) and is enabled.
  void power_and_enable() {
    loop_->activate(now_);
    for (int i = 0; i < 300 && !device_->enabled(); ++i) step();
    ASSERT_TRUE(device_->enabled()) << device_->fault_text();
    for (int j = 0; j < 8; ++j) ASSERT_EQ(sim_->status(j).state, State402::kOperationEnabled);
    run(20);  // a valid pose
    msg::OperatingStateCommand c;
    c.command = msg::OperatingCommandKind::kEnable;
    ASSERT_TRUE(loop_->commands().push(c));
    step();
    ASSERT_EQ(loop_->state(), msg::OperatingStateKind::kEnabled);
    run(50);
    ASSERT_EQ(loop_->state(), msg::OperatingStateKind::kEnabled) << device_->fault_text();
    // A force source renders kWrench (faded in over its 0.2 s).
    rendering_ = true;
    run(300);
    ASSERT_EQ(loop_->state(), msg::OperatingStateKind::kEnabled) << device_->fault_text();
    // The precondition of every hold check below: some drive's torque is far from t_min.
    double away = 0.0;
    for (int j = 0; j < 8; ++j) {
      away = std::max(away, std::abs(drive_tension(j) - geometry_.t_min()));
    }
    ASSERT_GT(away, 0.5) << "the force did not move the drives' torques away from t_min";
    for (int j = 0; j < 8; ++j) before_fault_[j] = sim_->status(j).target_torque;
  }

  void step() {
    now_ += kPeriodNs;
    if (rendering_) {
      io_->send_force(0, force_command(kWrench, ++force_seq_, loop_->pose_seq()), now_);
    }
    (void)loop_->step(now_);
  }
  void run(int n) {
    for (int i = 0; i < n; ++i) step();
  }
  /// Steps until FAULT; the cycles it took (-1: not within max_cycles).
  int cycles_to_fault(int max_cycles) {
    for (int i = 1; i <= max_cycles; ++i) {
      step();
      if (loop_->state() == msg::OperatingStateKind::kFault) return i;
    }
    return -1;
  }
  /// The published operating state agrees with the loop: FAULT, `why`, the device's bits.
  void expect_published_fault(msg::StateReason why, std::uint32_t bit) {
    EXPECT_EQ(loop_->reason(), why) << msg::to_string(loop_->reason());
    msg::OperatingState s;
    ASSERT_TRUE(io_->state.read(s));
    EXPECT_EQ(s.state, msg::OperatingStateKind::kFault);
    EXPECT_EQ(s.reason_code, why);
    EXPECT_EQ(std::string(s.reason_view()), msg::to_string(why));
    if (bit != 0) {
      EXPECT_NE(s.device_faults & bit, 0u) << "published bits " << s.device_faults;
      EXPECT_NE(device_->faults() & bit, 0u) << device_->fault_text();
    }
  }
  /// Powered and enabled, then the bus goes off: FAULT in the next cycle, published.
  void bus_off_to_fault() {
    ASSERT_NO_FATAL_FAILURE(power_and_enable());
    sim_->set_bus_off(true);
    const int n = cycles_to_fault(5);
    ASSERT_GE(n, 1);
    EXPECT_LE(n, 1);
    expect_published_fault(msg::StateReason::kDeviceFault, device::kFaultBusOff);
  }
  /// The loop commands t_min on every cable.
  void expect_t_min_commanded() {
    for (int j = 0; j < 8; ++j) EXPECT_DOUBLE_EQ(loop_->motor_tensions()[j], geometry_.t_min());
  }
  /// The torque a drive commands now (per mille of the rated 1000 mN m; 0 without power) as a
  /// tension (N).
  double drive_tension(int j) const {
    return config_.cables[j].tension_n(static_cast<double>(sim_->status(j).target_torque));
  }
  /// The drive's actual torque (its first-order response) as a tension (N).
  double drive_actual_tension(int j) const {
    return config_.cables[j].tension_n(static_cast<double>(sim_->status(j).actual_torque));
  }
  /// One per mille of torque is 1/16 N here: the drives apply t_min to that resolution. With
  /// `settled` the actual torque too (the response had kTorqueSettleCycles).
  void expect_drives_hold_t_min(const char* when, std::uint8_t mask = 0xFF, bool settled = false) {
    for (int j = 0; j < 8; ++j) {
      if ((mask & (1u << j)) == 0) continue;
      EXPECT_EQ(sim_->status(j).state, State402::kOperationEnabled) << when << ", cable " << j + 1;
      EXPECT_NEAR(drive_tension(j), geometry_.t_min(), 1.0 / 16.0) << when << ", cable " << j + 1;
      if (settled) {
        EXPECT_NEAR(drive_actual_tension(j), geometry_.t_min(), 1.0 / 16.0)
            << when << " (actual torque), cable " << j + 1;
      }
    }
  }
  bool drives_disabled() const {
    for (int j = 0; j < 8; ++j) {
      const device::can::DriveStatus s = sim_->status(j);
      if (s.state == State402::kOperationEnabled || s.state == State402::kQuickStopActive ||
          s.target_torque != 0) {
        return false;
      }
    }
    return true;
  }
  /// In FAULT since `since` cycles: until the hold time is over the `powered_mask` drives keep
  /// power and apply t_min (their actual torque too once settled, kTorqueSettleCycles after
  /// `settle_from`), then every drive is disabled within the deactivation time.
  void expect_disabled_after_hold(int since, std::uint8_t powered_mask, int settle_from = 0) {
    for (int i = since; i < kHoldCycles - 1; ++i) {
      step();
      expect_t_min_commanded();
      ASSERT_EQ(loop_->state(), msg::OperatingStateKind::kFault);
      ASSERT_NO_FATAL_FAILURE(expect_drives_hold_t_min("while the loop holds", powered_mask,
                                                       i + 1 - settle_from >= kTorqueSettleCycles));
      if (HasFailure()) return;  // one report, not a hundred
    }
    for (int j = 0; j < 8; ++j) {
      if ((powered_mask & (1u << j)) != 0) {
        EXPECT_EQ(sim_->status(j).state, State402::kOperationEnabled)
            << "cable " << j + 1 << " lost power before the hold time";
      }
    }
    int n = 0;
    while (!drives_disabled() && n < 60) {
      step();
      ++n;
    }
    EXPECT_TRUE(drives_disabled())
        << "the drives are not disabled " << n << " cycles after the hold";
    EXPECT_LE(n, 2 + static_cast<int>(config_.deactivate_timeout_s * 1000.0));
    for (int j = 0; j < 8; ++j) EXPECT_EQ(sim_->status(j).target_torque, 0) << "cable " << j + 1;
    EXPECT_EQ(loop_->state(), msg::OperatingStateKind::kFault);  // until a clear
  }

  /// Steps `cycles` cycles while every drive's TPDO is dropped (a stalled drive simulator):
  /// each cycle the loop commands t_min and every drive applies it. Returns the cycle (1-based)
  /// that went to FAULT, or -1.
  int run_without_tpdos(int cycles) {
    sim_->set_drop_tpdo(0xFF);
    int fault_at = -1;
    for (int i = 1; i <= cycles; ++i) {
      step();
      if (fault_at < 0 && loop_->state() == msg::OperatingStateKind::kFault) fault_at = i;
      expect_t_min_commanded();
      expect_drives_hold_t_min("TPDOs missing");
      if (HasFailure()) break;
    }
    sim_->set_drop_tpdo(0);
    return fault_at;
  }
  int drain_count(LoopEventKind kind, int* code = nullptr) {
    LoopEvent e;
    int n = 0;
    while (loop_->events().pop(e)) {
      if (e.kind != kind) continue;
      ++n;
      if (code != nullptr) *code = e.code;
    }
    return n;
  }

  device::Geometry geometry_ = default_geometry();
  CanDeviceConfig config_;
  std::unique_ptr<device::can::InProcessBus> sim_bus_;
  std::unique_ptr<DriveSim> sim_;
  std::unique_ptr<CanDevice> device_;
  std::unique_ptr<LocalIo> io_;
  std::unique_ptr<HapticLoop> loop_;
  std::int64_t now_ = 1'000'000'000;
  bool rendering_ = false;
  std::uint64_t force_seq_ = 0;
  std::array<std::int16_t, 8> before_fault_{};  // the drives' torques while rendering (per mille)
};

TEST_F(CanLoopFaults, DriveFaultWithEmcy) {
  ASSERT_NO_FATAL_FAILURE(power_and_enable());
  sim_->inject_drive_fault(3, device::canopen::kEmcyOverCurrent, false);
  const int n = cycles_to_fault(5);
  ASSERT_GE(n, 1);
  EXPECT_LE(n, 1);  // the EMCY arrives with the next SYNC's answers
  expect_published_fault(msg::StateReason::kDeviceFault, device::kFaultDrive);
  EXPECT_EQ(device_->fault_info().cable, 3);
  EXPECT_EQ(device_->fault_info().code, device::canopen::kEmcyOverCurrent);
  EXPECT_NE(device_->fault_text().find("EMCY 0x2310"), std::string::npos) << device_->fault_text();
  expect_t_min_commanded();
  // The faulted drive removed its power; the device refuses the loop's writes and holds the
  // other seven at t_min itself, from the FAULT cycle on, until the hold is over.
  EXPECT_EQ(sim_->status(3).state, State402::kFault);
  EXPECT_EQ(sim_->status(3).target_torque, 0);
  const std::uint8_t healthy = 0xFF & ~(1u << 3);
  expect_drives_hold_t_min("the FAULT cycle", healthy);
  expect_disabled_after_hold(0, healthy);
}

// A TPDO gap within tpdo_gap_window_s (30 ms here): t_min from the first missed frame, no
// FAULT, then the rendering fades in again as after a loop stall. Kills: the reading kept
// valid on stale TPDOs (no t_min during the gap); the fade after the gap left out (a step from
// t_min to the full rendering); a FAULT on a short gap (the old 3-frame rule).
class CanLoopTpdoGap : public CanLoopFaults, public ::testing::WithParamInterface<int> {};

TEST_P(CanLoopTpdoGap, HoldsTminThenFadesInWithoutAStep) {
  const int gap_ms = GetParam();
  ASSERT_NO_FATAL_FAILURE(power_and_enable());
  const auto force = [&] { return loop_->commanded_wrench().head<3>().norm(); };
  const double rendered = force();
  ASSERT_GT(rendered, 3.0);  // |kWrench|, faded in
  (void)drain_count(LoopEventKind::kReadingGap);
  EXPECT_EQ(run_without_tpdos(gap_ms), -1) << msg::to_string(loop_->reason());
  ASSERT_EQ(loop_->state(), msg::OperatingStateKind::kEnabled);
  EXPECT_EQ(force(), 0.0);  // nothing rendered during the gap
  EXPECT_GE(device_->counters().tpdo_gap_max_cycles, static_cast<std::uint64_t>(gap_ms));
  // Frames are back: the force fades in from zero over the sources' fade (0.2 s), no step
  // (the tensions go from t_min to the pretension distribution first, as after any hold).
  double largest_step = 0.0;
  double prev = force();
  for (int i = 0; i < 400; ++i) {
    step();
    ASSERT_EQ(loop_->state(), msg::OperatingStateKind::kEnabled) << msg::to_string(loop_->reason());
    largest_step = std::max(largest_step, std::abs(force() - prev));
    prev = force();
  }
  EXPECT_LT(largest_step, 0.05 * rendered) << "a force step after a " << gap_ms << " ms gap";
  EXPECT_NEAR(force(), rendered, 0.1 * rendered) << "the force did not come back";
  EXPECT_EQ(loop_->reading_gaps(), 1u);
  int cycles = 0;
  EXPECT_EQ(drain_count(LoopEventKind::kReadingGap, &cycles), 1);
  EXPECT_EQ(cycles, gap_ms);
}

INSTANTIATE_TEST_SUITE_P(Drops, CanLoopTpdoGap, ::testing::Values(1, 5, 20),
                         [](const ::testing::TestParamInfo<int>& p) {
                           return std::to_string(p.param) + "ms";
                         });

TEST_F(CanLoopFaults, TpdoGapBeyondTheWindowIsAFault) {
  // Kills: a gap never ending in FAULT, or one cycle early or late.
  ASSERT_NO_FATAL_FAILURE(power_and_enable());
  EXPECT_EQ(run_without_tpdos(kGapWindowCycles), -1);  // 30 missed frames: still held
  sim_->set_drop_tpdo(0xFF);                           // a 50 ms drop
  step();
  EXPECT_EQ(loop_->state(), msg::OperatingStateKind::kFault);  // the 31st
  expect_published_fault(msg::StateReason::kEncoderInvalid, device::kFaultEncoderFrameLost);
  expect_t_min_commanded();
  EXPECT_EQ(run_without_tpdos(50 - kGapWindowCycles - 1), 1);  // FAULT from its first cycle
  EXPECT_EQ(loop_->reading_gaps(), 0u);                        // not a held gap
  // Writes still reach the drives: they apply t_min while the loop holds, then power off.
  expect_disabled_after_hold(50 - kGapWindowCycles - 1, 0xFF);
}

TEST_F(CanLoopFaults, TpdoGapWindowZeroFaultsOnTheFirstMissedFrame) {
  // Kills: the window not taken from the device (a fixed tolerance in the loop).
  config_.tpdo_gap_window_s = 0.0;
  build();
  ASSERT_NO_FATAL_FAILURE(power_and_enable());
  sim_->set_drop_tpdo(1u << 5);
  const int n = cycles_to_fault(10);
  EXPECT_EQ(n, 1);
  expect_published_fault(msg::StateReason::kEncoderInvalid, device::kFaultEncoderFrameLost);
  expect_t_min_commanded();
  sim_->set_drop_tpdo(0);
  run(3);
  expect_drives_hold_t_min("holding after a lost TPDO");
  expect_disabled_after_hold(3, 0xFF);
}

TEST_F(CanLoopFaults, DriveHeartbeatLoss) {
  ASSERT_NO_FATAL_FAILURE(power_and_enable());
  sim_->set_heartbeat_stopped(1u << 2);  // drive 3's heartbeat producer stops
  // The drives' last heartbeat was at most one period ago: lost after the timeout, at most one
  // heartbeat period later.
  const int bound =
      static_cast<int>((config_.drive_heartbeat_timeout_s + config_.drive_heartbeat_s) * 1000.0) +
      2;
  const int n = cycles_to_fault(bound + 50);
  ASSERT_GE(n, 1);
  EXPECT_GT(n, static_cast<int>(config_.drive_heartbeat_timeout_s * 1000.0) -
                   static_cast<int>(config_.drive_heartbeat_s * 1000.0));
  EXPECT_LE(n, bound);
  expect_published_fault(msg::StateReason::kDeviceFault, device::kFaultCommunication);
  EXPECT_STREQ(device_->fault_info().what, "drive heartbeat lost");
  EXPECT_EQ(device_->fault_info().cable, 2);
  expect_t_min_commanded();
  // The loop's writes are refused; the device holds every drive that answers SYNC in operation
  // enabled at t_min: the seven healthy ones and drive 3, which still listens (only its
  // heartbeat stopped).
  expect_drives_hold_t_min("the FAULT cycle");
  expect_disabled_after_hold(0, 0xFF);
}

TEST_F(CanLoopFaults, EncoderJumpHasItsOwnReason) {
  ASSERT_NO_FATAL_FAILURE(power_and_enable());
  const double jump_mm = 2.0 * config_.encoder_jump_mm;
  sim_->add_encoder_jump(6, static_cast<std::int32_t>(jump_mm * config_.cables[6].counts_per_mm()));
  const int n = cycles_to_fault(5);
  ASSERT_GE(n, 1);
  EXPECT_LE(n, 1);
  expect_published_fault(msg::StateReason::kEncoderJump, device::kFaultEncoderJump);
  EXPECT_EQ(device_->faults() & device::kFaultDrive, 0u);  // not reported as a drive fault
  EXPECT_EQ(device_->fault_info().cable, 6);
  expect_t_min_commanded();
  run(3);
  expect_drives_hold_t_min("holding after an encoder jump");
  expect_disabled_after_hold(3, 0xFF);
}

TEST_F(CanLoopFaults, EncoderStepsBelowTheDeviceThreshold) {
  ASSERT_NO_FATAL_FAILURE(power_and_enable());
  const auto counts = [&](double mm) {
    return static_cast<std::int32_t>(mm * config_.cables[6].counts_per_mm());
  };
  // 1 mm in one cycle: below the loop estimator's cable speed bound (2000 mm/s: 2 mm per
  // cycle) and the device's 5 mm: no fault.
  sim_->add_encoder_jump(6, counts(1.0));
  run(20);
  EXPECT_EQ(loop_->state(), msg::OperatingStateKind::kEnabled) << msg::to_string(loop_->reason());
  EXPECT_EQ(device_->faults(), 0u) << device_->fault_text();
  // 3.5 mm: the device passes it (below encoder_jump_mm), the estimator's bound does not: the
  // same reason, without the device's bit.
  sim_->add_encoder_jump(6, counts(3.5));
  const int n = cycles_to_fault(5);
  ASSERT_GE(n, 1);
  EXPECT_LE(n, 1);
  EXPECT_EQ(loop_->reason(), msg::StateReason::kEncoderJump);
  EXPECT_EQ(device_->faults() & device::kFaultEncoderJump, 0u) << device_->fault_text();
}

TEST_F(CanLoopFaults, BusOffThenTheDrivesReactOnTheirOwn) {
  ASSERT_NO_FATAL_FAILURE(bus_off_to_fault());
  expect_t_min_commanded();
  // Nothing reaches the drives any more, not even the master's heartbeat: each drive's own
  // reaction (quick stop, hold t_min for the drives' hold time, power off) ends with them
  // disabled, within the consumer timeout plus the hold time.
  const int bound = static_cast<int>((config_.drive_consumer_timeout_s + kDriveHoldS) * 1000.0) + 5;
  int k = 0;
  bool held = false;
  while (!drives_disabled() && k < bound + 100) {
    step();
    ++k;
    expect_t_min_commanded();
    const device::can::DriveStatus s = sim_->status(0);
    if (s.state == State402::kQuickStopActive) {
      held = true;
      for (int j = 0; j < 8; ++j) {
        EXPECT_NEAR(drive_tension(j), geometry_.t_min(), 1.0 / 16.0) << "hold, cable " << j + 1;
      }
    }
  }
  EXPECT_TRUE(drives_disabled());
  EXPECT_TRUE(held) << "the drives did not hold t_min before powering off";
  EXPECT_GE(k, static_cast<int>((config_.drive_consumer_timeout_s + kDriveHoldS) * 1000.0) - 5);
  EXPECT_LE(k, bound);
  for (int j = 0; j < 8; ++j) {
    EXPECT_TRUE(sim_->status(j).heartbeat_lost) << "cable " << j + 1;
    EXPECT_EQ(sim_->status(j).state, State402::kFault) << "cable " << j + 1;
  }
  EXPECT_EQ(loop_->state(), msg::OperatingStateKind::kFault);
}

TEST_F(CanLoopFaults, BusOffRecoveredWhileTheLoopHolds) {
  ASSERT_NO_FATAL_FAILURE(bus_off_to_fault());
  // While the bus is off nothing reaches the drives: they keep the torque they had.
  constexpr int kOffCycles = 20;  // well inside the drives' 100 ms heartbeat consumer
  for (int i = 0; i < kOffCycles; ++i) {
    step();
    for (int j = 0; j < 8; ++j) {
      ASSERT_EQ(sim_->status(j).target_torque, before_fault_[j]) << "bus off, cable " << j + 1;
    }
  }
  // The controller restarts: the device's hold reaches every drive within two cycles (the
  // restart, then a SYNC whose TPDOs tell each drive's state).
  sim_->set_bus_off(false);
  int k = 0;
  bool all_held = false;
  while (!all_held && k < 5) {
    step();
    ++k;
    all_held = true;
    for (int j = 0; j < 8; ++j) {
      all_held = all_held && std::abs(drive_tension(j) - geometry_.t_min()) <= 1.0 / 16.0;
    }
  }
  EXPECT_TRUE(all_held) << "the drives do not hold t_min " << k << " cycles after the restart";
  EXPECT_LE(k, 2);
  EXPECT_NE(device_->faults() & device::kFaultBusOff, 0u);  // latched until a clear
  for (int j = 0; j < 8; ++j) EXPECT_FALSE(sim_->status(j).heartbeat_lost) << "cable " << j + 1;
  expect_disabled_after_hold(kOffCycles + k, 0xFF, kOffCycles + k);
}

TEST_F(CanLoopFaults, SdoTimeoutWhilePoweringUp) {
  // The loop's start powers the drives: CST mode over SDO first, which gets no answer.
  sim_->set_sdo_silent(true);
  loop_->activate(now_);
  const int timeout = static_cast<int>(config_.sdo_timeout_s * 1000.0);
  const int n = cycles_to_fault(timeout + 50);
  ASSERT_GE(n, 1);
  EXPECT_GE(n, timeout - 1);
  EXPECT_LE(n, timeout + 2);  // the timeout plus one cycle
  expect_published_fault(msg::StateReason::kDeviceFault, device::kFaultCommunication);
  EXPECT_STREQ(device_->fault_info().what, "SDO timeout");
  EXPECT_NE(device_->fault_text().find("SDO timeout"), std::string::npos) << device_->fault_text();
  expect_t_min_commanded();
  EXPECT_FALSE(device_->enabled());
  run(kHoldCycles + 10);
  EXPECT_TRUE(drives_disabled());  // never powered: the activation was abandoned
  EXPECT_EQ(loop_->state(), msg::OperatingStateKind::kFault);
}

TEST_F(CanLoopFaults, LoopCyclesOnTheCanDeviceWithoutAllocating) {
  ASSERT_NO_FATAL_FAILURE(power_and_enable());
  std::size_t allocations = 0;
  {
    cdhd::test::AllocationTrap trap;
    for (int i = 0; i < 200; ++i) step();
    sim_->inject_drive_fault(2, device::canopen::kEmcyOverCurrent, false);  // FAULT, hold, off
    for (int i = 0; i < kHoldCycles + 20; ++i) step();
    allocations = trap.count();
  }
  EXPECT_EQ(loop_->state(), msg::OperatingStateKind::kFault);
  EXPECT_TRUE(drives_disabled());
  EXPECT_EQ(allocations, 0u);
}

}  // namespace
}  // namespace cdhd::master::test
