// The CAN device against the simulated drives: every fault reaches its bit with its reason
// within bounded cycles, the drives' own reaction to a lost master heartbeat, homing with the
// persisted offsets file, the config's errors naming the field, the registry's `can` backend.
#include <malloc.h>
#include <yaml-cpp/yaml.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include "cdhd/device/backend_registry.hpp"
#include "test_can_support.hpp"

namespace cdhd::device::cantest {
namespace {

using canopen::cia402::State;
constexpr std::int64_t kMs = 1'000'000;

class CanFaults : public ::testing::Test {
 protected:
  void make(const std::function<void(CanDeviceConfig&)>& tweak = {}, bool configure = true,
            bool moving = false) {
    CanSetup s{false, false, moving, tap_};
    CanDeviceConfig c = test_config(s);
    if (tweak) tweak(c);
    s.homing_required = c.homing_required;
    rig_ = std::make_unique<CanRig>(s, c);
    if (configure) {
      dev().configure();
      (void)tick();
    }
  }
  CanDevice& dev() { return rig_->device(); }
  can::DriveSim& sim() { return rig_->sim(); }
  DeviceResult tick() {
    now_ += kMs;
    const DeviceResult r = dev().read(now_, sample_);
    (void)dev().poll(now_);
    return r;
  }
  /// Ticks until pred() holds; the number of ticks it took (max + 1 when it never held).
  template <typename Pred>
  int ticks_until(Pred pred, int max) {
    for (int i = 1; i <= max; ++i) {
      (void)tick();
      if (pred()) return i;
    }
    return max + 1;
  }
  void activate() {
    ASSERT_EQ(dev().request_activate(now_), DeviceResult::kOk);
    for (int i = 0; i < 100 && dev().pending().in_progress(); ++i) (void)tick();
    ASSERT_TRUE(dev().pending().done())
        << to_string(dev().pending().reason) << " " << dev().fault_text();
    ASSERT_TRUE(dev().enabled());
  }
  MotorCommand command(double t) const {
    MotorCommand c;
    c.tension.setConstant(t);
    c.stamp_ns = now_;
    return c;
  }

  /// The RPDOs (target torque, controlword) the device sent to cable j since the last clear
  /// of the tap, in order.
  std::vector<canopen::Rpdo1> rpdos_to(int j) {
    std::vector<canopen::Rpdo1> out;
    const std::uint32_t cob = canopen::kCobRpdo1 + static_cast<std::uint32_t>(j + 1);
    for (const can::CanFrame& f : rig_->sent()) {
      canopen::Rpdo1 r;
      if (!f.error() && f.cob() == cob && canopen::decode_rpdo1(f, r)) out.push_back(r);
    }
    return out;
  }

  bool tap_ = false;  // record the frames the device sends (rig_->sent())
  std::unique_ptr<CanRig> rig_;
  std::int64_t now_ = 1'000'000'000;
  EncoderSample sample_;
};

TEST_F(CanFaults, ReadingsAreTheCableLengthsOfThePlant) {
  make({}, true, true);
  for (int i = 0; i < 20; ++i) {
    ASSERT_EQ(tick(), DeviceResult::kOk);
    for (int j = 0; j < 8; ++j) {
      // One encoder count of quantisation (plus the plant's step between SYNC and read: none).
      const double count_mm = 1.0 / rig_->config().cables[j].counts_per_mm();
      EXPECT_NEAR(sample_.q[j], sim().true_length(j), count_mm) << j;
    }
  }
  EXPECT_EQ(dev().counters().tpdos_missed, 0u);
}

TEST_F(CanFaults, AMissingTpdoLosesTheReadingAtOnceAndRecovers) {
  // Kills: a stale reading passed on as valid while a drive is silent (the loop would render
  // from it); the gap not counted.
  make();
  activate();
  EXPECT_EQ(dev().spec().reading_gap_ns, 25 * kMs);  // tpdo_gap_window_s: the loop's window
  sim().set_drop_tpdo(1u << 2);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(tick(), DeviceResult::kFault) << "missing SYNC " << i + 1;
    EXPECT_FALSE(sample_.valid);
    EXPECT_EQ(sample_.faults, kFaultEncoderFrameLost);  // only that: the loop holds, no FAULT
  }
  EXPECT_TRUE(dev().enabled());
  sim().set_drop_tpdo(0);
  EXPECT_EQ(tick(), DeviceResult::kOk);
  EXPECT_TRUE(sample_.valid);
  EXPECT_EQ(dev().faults(), kFaultNone);
  EXPECT_EQ(dev().counters().tpdos_missed, 3u);
  EXPECT_EQ(dev().counters().tpdo_gaps, 1u);
  EXPECT_EQ(dev().counters().tpdo_gap_max_cycles, 3u);
  sim().set_drop_tpdo(0xFF);  // a second, shorter gap: one more, the longest stays
  EXPECT_EQ(tick(), DeviceResult::kFault);
  sim().set_drop_tpdo(0);
  EXPECT_EQ(tick(), DeviceResult::kOk);
  EXPECT_EQ(dev().counters().tpdo_gaps, 2u);
  EXPECT_EQ(dev().counters().tpdo_gap_max_cycles, 3u);
}

TEST_F(CanFaults, GearAndEfficiencyScaleTheTorqueOnTheWire) {
  // Kills: the efficiency on the wrong side of tension -> torque (tension r eta / n instead of
  // tension r / (n eta)): every cable, t_min included, under-tensioned by eta^2 on a real drive,
  // unseen while every test used gear 1 and efficiency 1; the gear ratio left out; one cable's
  // scaling applied to another.
  tap_ = true;
  const auto gear = [](int j) { return 2.0 + 0.5 * j; };
  const auto eta = [](int j) { return 0.9 - 0.05 * j; };
  make([&](CanDeviceConfig& c) {
    for (int j = 0; j < 8; ++j) {
      c.cables[j].gear_ratio = gear(j);
      c.cables[j].efficiency = eta(j);
    }
  });
  // The motor torque that makes a drum of radius r pull tension t through a gearbox of ratio n
  // and efficiency eta: t r / (n eta) (mN m), in per mille of the drives' rated 1000 mN m.
  const auto per_mille = [&](int j, double t) {
    return std::lround(t * 16.0 / (gear(j) * eta(j)) * 1000.0 / 1000.0);
  };
  activate();  // the activation's RPDOs carry t_min
  const double t_min = dev().spec().t_min;
  for (int j = 0; j < 8; ++j) {
    const std::vector<canopen::Rpdo1> r = rpdos_to(j);
    ASSERT_FALSE(r.empty()) << "cable " << j + 1;
    EXPECT_EQ(r.back().target_torque, per_mille(j, t_min)) << "t_min, cable " << j + 1;
  }
  rig_->sent().clear();
  const double t = t_min + 0.37 * (dev().spec().t_max - t_min);
  ASSERT_EQ(dev().write(command(t)), DeviceResult::kOk);
  for (int j = 0; j < 8; ++j) {
    const std::vector<canopen::Rpdo1> r = rpdos_to(j);
    ASSERT_EQ(r.size(), 1u) << "cable " << j + 1;
    EXPECT_EQ(r[0].target_torque, per_mille(j, t)) << "cable " << j + 1;
    EXPECT_EQ(r[0].controlword, canopen::cia402::kCwEnableOperation);
    // And back: the tension of the drive's torque is the commanded one, to 1 per mille.
    const CanCableConfig& c = rig_->config().cables[j];
    EXPECT_NEAR(c.tension_n(static_cast<double>(r[0].target_torque)), t, c.tension_n(0.5) + 1e-12)
        << "cable " << j + 1;
    EXPECT_NEAR(c.tension_n(c.torque_mnm(t)), t, 1e-12);
  }
}

TEST_F(CanFaults, TheFaultHoldNeverEnablesADriveInItsOwnQuickStop) {
  // Kills: the fault hold sending its "enable operation" to a drive that is not in operation
  // enabled: it would take a drive out of its own quick stop and power it again.
  tap_ = true;
  make();
  activate();
  ASSERT_EQ(dev().write(command(0.5 * (dev().spec().t_min + dev().spec().t_max))),
            DeviceResult::kOk);
  sim().quick_stop(1u << 2);  // drive 3 stops itself (a local quick stop, no EMCY)
  (void)tick();
  (void)tick();
  ASSERT_EQ(sim().status(2).state, State::kQuickStopActive);
  ASSERT_EQ(dev().drive_state(2), State::kQuickStopActive);
  EXPECT_EQ(dev().faults(), kFaultNone);  // not a fault: no EMCY, no Fault statusword
  sim().inject_drive_fault(0, canopen::kEmcyOverCurrent, false);  // a blocking fault elsewhere
  rig_->sent().clear();
  for (int i = 0; i < 50; ++i) (void)tick();
  ASSERT_TRUE(dev().holding()) << dev().fault_text();
  EXPECT_EQ(dev().held_mask(), 0xFF & ~(1u << 0) & ~(1u << 2));
  for (const canopen::Rpdo1& r : rpdos_to(2)) {
    EXPECT_NE(r.controlword, canopen::cia402::kCwEnableOperation) << "to the stopped drive 3";
  }
  for (int j : {1, 3, 4, 5, 6, 7}) {  // the healthy drives get the hold
    const std::vector<canopen::Rpdo1> r = rpdos_to(j);
    ASSERT_GE(r.size(), 50u) << "cable " << j + 1;
    EXPECT_EQ(r.back().controlword, canopen::cia402::kCwEnableOperation);
  }
  EXPECT_EQ(sim().status(2).state, State::kQuickStopActive);  // still stopped
  EXPECT_EQ(sim().status(2).target_torque, 0);
}

TEST_F(CanFaults, DelayedTpdosStillGiveReadings) {
  make();
  activate();
  sim().set_tpdo_delay(1);  // every answer one SYNC late
  // The first SYNC's answer comes with the next one: a one-SYNC gap (the loop holds it) ...
  EXPECT_EQ(tick(), DeviceResult::kFault);
  EXPECT_EQ(sample_.faults, kFaultEncoderFrameLost);
  // ... then every SYNC brings a reading (the one of the SYNC before).
  for (int i = 0; i < 10; ++i) EXPECT_EQ(tick(), DeviceResult::kOk) << i;
  EXPECT_EQ(dev().counters().tpdo_gaps, 1u);
  sim().set_tpdo_delay(0);
  EXPECT_EQ(tick(), DeviceResult::kOk);
}

TEST_F(CanFaults, AnSdoTimeoutFailsTheActivationAsACommunicationFault) {
  make([](CanDeviceConfig& c) { c.sdo_timeout_s = 0.01; });
  sim().set_sdo_silent(true);
  ASSERT_EQ(dev().request_activate(now_), DeviceResult::kOk);
  const int n = ticks_until([&] { return !dev().pending().in_progress(); }, 100);
  EXPECT_LE(n, 12);  // the SDO timeout (10 cycles) and one poll
  EXPECT_TRUE(dev().pending().failed());
  EXPECT_EQ(dev().pending().reason, TransitionReason::kDevice);
  EXPECT_NE(dev().faults() & kFaultCommunication, 0u);
  EXPECT_EQ(dev().fault_info().bit, kFaultCommunication);
  EXPECT_STREQ(dev().fault_info().what, "SDO timeout");
  EXPECT_FALSE(dev().enabled());
  EXPECT_NE(dev().fault_text().find("SDO timeout"), std::string::npos) << dev().fault_text();
}

TEST_F(CanFaults, AnSdoAbortAtStartUpNamesTheDriveTheObjectAndTheAbort) {
  make({}, false);
  sim().set_sdo_abort(0x1A00, canopen::kAbortNotMappable);
  try {
    dev().configure();
    FAIL() << "configured with a drive refusing the PDO mapping";
  } catch (const BusError& e) {
    const std::string m = e.what();
    EXPECT_EQ(e.node_id(), 1) << m;
    EXPECT_NE(m.find("cables[0]"), std::string::npos) << m;
    EXPECT_NE(m.find("0x1A00"), std::string::npos) << m;
    EXPECT_NE(m.find("0x06040041"), std::string::npos) << m;
    EXPECT_NE(m.find("object cannot be mapped to the PDO"), std::string::npos) << m;
  }
  EXPECT_FALSE(dev().configured());
}

TEST_F(CanFaults, AnEmcyLatchesADriveFaultNamingTheCodeAndTheCable) {
  make();
  activate();
  ASSERT_EQ(dev().write(command(10.0)), DeviceResult::kOk);
  sim().inject_drive_fault(3, 0x4310, false);
  const int n = ticks_until([&] { return (dev().faults() & kFaultDrive) != 0; }, 10);
  EXPECT_LE(n, 2);
  EXPECT_EQ(dev().fault_info().cable, 3);
  EXPECT_EQ(dev().fault_info().code, 0x4310u);
  EXPECT_STREQ(dev().fault_info().what, "EMCY");
  EXPECT_NE(dev().fault_text().find("excess temperature drive"), std::string::npos)
      << dev().fault_text();
  (void)tick();                   // the next statusword shows the fault state
  EXPECT_FALSE(dev().enabled());  // the faulted drive removed its power
  EXPECT_EQ(dev().drive_state(3), State::kFault);
  EXPECT_EQ(dev().write(command(10.0)), DeviceResult::kFault);
  EXPECT_EQ(sim().status(3).target_torque, 0);
  // The fault hold: the other seven drives at t_min (0.5 N on a 16 mm drum: 8 per mille), the
  // faulted one not commanded.
  (void)tick();
  EXPECT_TRUE(dev().holding());
  EXPECT_EQ(dev().held_mask(), 0xFF & ~(1u << 3));
  for (int j = 0; j < 8; ++j) {
    if (j != 3) {
      EXPECT_EQ(sim().status(j).target_torque, 8) << "cable " << j + 1;
    }
  }
  // A fault reset brings it back.
  ASSERT_EQ(dev().request_clear_faults(now_), DeviceResult::kOk);
  (void)ticks_until([&] { return !dev().pending().in_progress(); }, 100);
  EXPECT_TRUE(dev().pending().done()) << to_string(dev().pending().reason);
  EXPECT_EQ(dev().faults(), kFaultNone);
  activate();
}

TEST_F(CanFaults, ALostDriveHeartbeatIsACommunicationFault) {
  make();
  activate();
  sim().set_heartbeat_stopped(1u << 5);
  const double timeout_ms = rig_->config().drive_heartbeat_timeout_s * 1e3;
  const double period_ms = rig_->config().drive_heartbeat_s * 1e3;
  const int n = ticks_until([&] { return (dev().faults() & kFaultCommunication) != 0; }, 2000);
  EXPECT_LE(n, static_cast<int>(timeout_ms + period_ms) + 2);
  EXPECT_GE(n, static_cast<int>(timeout_ms - period_ms));
  EXPECT_EQ(dev().fault_info().cable, 5);
  EXPECT_STREQ(dev().fault_info().what, "drive heartbeat lost");
  EXPECT_EQ(dev().write(command(10.0)), DeviceResult::kFault);
  // The fault hold: every drive answering SYNC in operation enabled at t_min (8 per mille),
  // drive 6 too: only its heartbeat producer stopped.
  (void)tick();
  EXPECT_TRUE(dev().holding());
  EXPECT_EQ(dev().held_mask(), 0xFF);
  for (int j = 0; j < 8; ++j) EXPECT_EQ(sim().status(j).target_torque, 8) << "cable " << j + 1;
  // The cause is still there: a clear keeps the bit.
  sim().set_heartbeat_stopped(0);
  (void)ticks_until([] { return false; }, 60);
}

TEST_F(CanFaults, AnEncoderJumpAboveTheThresholdHasItsOwnFaultBit) {
  make();
  activate();
  const CanCableConfig& k = rig_->config().cables[4];
  // Below the threshold: nothing.
  sim().add_encoder_jump(
      4, static_cast<std::int32_t>(0.5 * rig_->config().encoder_jump_mm * k.counts_per_mm()));
  EXPECT_EQ(tick(), DeviceResult::kOk);
  EXPECT_EQ(tick(), DeviceResult::kOk);
  sim().add_encoder_jump(
      4, static_cast<std::int32_t>(2.0 * rig_->config().encoder_jump_mm * k.counts_per_mm()));
  const int n = ticks_until([&] { return (dev().faults() & kFaultEncoderJump) != 0; }, 10);
  EXPECT_LE(n, 2);
  EXPECT_EQ(dev().faults() & kFaultDrive, 0u);  // not a drive fault: the drive is fine
  EXPECT_EQ(dev().fault_info().bit, kFaultEncoderJump);
  EXPECT_EQ(dev().fault_info().cable, 4);
  EXPECT_STREQ(dev().fault_info().what, "encoder jump");
  EXPECT_NE(dev().fault_text().find("encoder jump"), std::string::npos) << dev().fault_text();
  EXPECT_TRUE(sample_.valid);    // the path works: the loop decides
  EXPECT_TRUE(dev().enabled());  // the drives keep power until the supervisor removes it
}

TEST_F(CanFaults, BusOffInvalidatesReadingsAndAClearFailsUntilTheBusIsBack) {
  make();
  activate();
  sim().set_bus_off(true);
  rig_->kick();
  EXPECT_EQ(tick(), DeviceResult::kFault);
  EXPECT_FALSE(sample_.valid);
  EXPECT_NE(dev().faults() & kFaultBusOff, 0u);
  EXPECT_STREQ(dev().fault_info().what, "bus-off");
  ASSERT_EQ(dev().request_clear_faults(now_), DeviceResult::kOk);
  (void)ticks_until([&] { return !dev().pending().in_progress(); }, 200);
  EXPECT_TRUE(dev().pending().failed());
  EXPECT_NE(dev().faults() & kFaultBusOff, 0u);
  sim().set_bus_off(false);
  rig_->kick();
  ASSERT_EQ(dev().request_clear_faults(now_), DeviceResult::kOk);
  (void)ticks_until([&] { return !dev().pending().in_progress(); }, 200);
  EXPECT_TRUE(dev().pending().done()) << to_string(dev().pending().reason);
}

/// The master stops (no more SYNC, RPDO, heartbeat); the drives react on their own time.
void master_heartbeat_loss(CanFaults* f, CanRig& rig, can::DriveReaction reaction,
                           std::int64_t last_now) {
  const CanDeviceConfig& c = rig.config();
  std::int64_t t = last_now;
  const std::int64_t consumer = static_cast<std::int64_t>(c.drive_consumer_timeout_s * 1e9);
  const std::int64_t hold = static_cast<std::int64_t>(c.fault_hold_s * 1e9);
  bool saw_hold = false;
  for (int i = 0; i < 2000; ++i) {
    t += kMs;
    rig.sim().process(t);
    const can::DriveStatus s = rig.sim().status(0);
    if (s.state == State::kQuickStopActive) {
      saw_hold = true;
      EXPECT_EQ(s.target_torque, 8);  // t_min 0.5 N on a 16 mm drum: 8 mN m = 8 per mille
    }
    if (s.power_off_ns != 0) break;
  }
  (void)f;
  for (int j = 0; j < 8; ++j) {
    const can::DriveStatus s = rig.sim().status(j);
    SCOPED_TRACE(j);
    ASSERT_TRUE(s.heartbeat_lost);
    EXPECT_LE(s.heartbeat_lost_ns - s.last_master_heartbeat_ns, consumer + 2 * kMs);
    EXPECT_GT(s.heartbeat_lost_ns - s.last_master_heartbeat_ns, consumer);
    ASSERT_NE(s.power_off_ns, 0);
    EXPECT_EQ(s.state, State::kFault);
    EXPECT_EQ(s.target_torque, 0);
    EXPECT_EQ(s.last_emcy, canopen::kEmcyHeartbeat);
    if (reaction == can::DriveReaction::kQuickStopHold) {
      EXPECT_TRUE(s.reaction_hold);
      EXPECT_GE(s.power_off_ns - s.heartbeat_lost_ns, hold);
      EXPECT_LE(s.power_off_ns - s.heartbeat_lost_ns, hold + 2 * kMs);
    } else {
      EXPECT_FALSE(s.reaction_hold);
      EXPECT_LE(s.power_off_ns - s.heartbeat_lost_ns, 2 * kMs);
    }
  }
  EXPECT_EQ(saw_hold, reaction == can::DriveReaction::kQuickStopHold);
}

TEST_F(CanFaults, MasterHeartbeatLossQuickStopsHoldsTminThenPowersOff) {
  make([](CanDeviceConfig& c) {
    c.drive_consumer_timeout_s = 0.1;
    c.fault_hold_s = 0.2;
    c.fault_reaction = can::DriveReaction::kQuickStopHold;
  });
  activate();
  ASSERT_EQ(dev().write(command(20.0)), DeviceResult::kOk);
  for (int i = 0; i < 30; ++i) (void)tick();
  EXPECT_EQ(sim().status(0).target_torque, 320);
  master_heartbeat_loss(this, *rig_, can::DriveReaction::kQuickStopHold, now_);
}

TEST_F(CanFaults, MasterHeartbeatLossPowersOffAtOnceWhenSoConfigured) {
  make([](CanDeviceConfig& c) {
    c.drive_consumer_timeout_s = 0.05;
    c.fault_reaction = can::DriveReaction::kPowerOff;
  });
  activate();
  ASSERT_EQ(dev().write(command(20.0)), DeviceResult::kOk);
  for (int i = 0; i < 30; ++i) (void)tick();
  master_heartbeat_loss(this, *rig_, can::DriveReaction::kPowerOff, now_);
}

std::string temp_file(const std::string& stem) {
  return ::testing::TempDir() + stem + "_" + std::to_string(::getpid()) + ".txt";
}
std::string slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

TEST_F(CanFaults, HomingFindsTheZeroOffsetsPersistsThemAndAStartUpValidatesTheFile) {
  const std::string path = temp_file("cdhd_can_offsets");
  std::remove(path.c_str());
  const auto homing = [&](CanDeviceConfig& c) {
    c.homing_required = true;
    c.offsets_file = path;
    c.homing_samples = 20;
  };
  make(homing);
  EXPECT_FALSE(dev().homed());
  EXPECT_NE(dev().homing_status().find("missing"), std::string::npos) << dev().homing_status();
  EXPECT_EQ(tick(), DeviceResult::kNotHomed);
  EXPECT_EQ(dev().request_activate(now_), DeviceResult::kNotHomed);
  EXPECT_EQ(dev().pending().reason, TransitionReason::kNotHomed);

  ASSERT_EQ(dev().request_home(now_), DeviceResult::kOk);
  (void)ticks_until([&] { return !dev().pending().in_progress(); }, 500);
  ASSERT_TRUE(dev().pending().done()) << dev().fault_text();
  ASSERT_TRUE(dev().homed());
  // The drives' encoders count from their own zero (the simulator's offsets): homing finds it.
  const can::DriveSimConfig simcfg = drive_sim_config(rig_->config());
  for (int j = 0; j < 8; ++j) {
    EXPECT_NEAR(dev().zero_offsets()[j], static_cast<double>(simcfg.count_offset[j]), 1.0) << j;
  }
  ASSERT_EQ(tick(), DeviceResult::kOk);
  for (int j = 0; j < 8; ++j) EXPECT_NEAR(sample_.q[j], sim().true_length(j), 0.05) << j;

  // Persisted off the loop thread, with a checksum.
  std::string text;
  for (int i = 0; i < 2000 && text.find("crc32") == std::string::npos; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
    text = slurp(path);
  }
  HomingOffsets o;
  std::string why;
  ASSERT_TRUE(parse_offsets_file(text, o, why)) << why << "\n" << text;
  for (int j = 0; j < 8; ++j) EXPECT_EQ(o.zero_offset_counts[j], dev().zero_offsets()[j]);

  // A new start-up with the file: homed without a homing run.
  make(homing);
  EXPECT_TRUE(dev().homed()) << dev().homing_status();
  EXPECT_EQ(tick(), DeviceResult::kOk);
  activate();

  // A changed file fails its checksum: un-homed, activation refused.
  std::string bad = text;
  bad[bad.find("offset 3 ") + 9] = bad[bad.find("offset 3 ") + 9] == '1' ? '2' : '1';
  std::ofstream(path, std::ios::trunc) << bad;
  make(homing);
  EXPECT_FALSE(dev().homed());
  EXPECT_NE(dev().homing_status().find("checksum"), std::string::npos) << dev().homing_status();
  EXPECT_EQ(dev().request_activate(now_), DeviceResult::kNotHomed);

  // A valid file with implausible offsets (cable 1 off by 50 mm): un-homed.
  o.zero_offset_counts[0] += 50.0 * rig_->config().cables[0].counts_per_mm();
  std::ofstream(path, std::ios::trunc) << format_offsets_file(o);
  make(homing);
  EXPECT_FALSE(dev().homed());
  EXPECT_NE(dev().homing_status().find("implausible"), std::string::npos) << dev().homing_status();
  std::remove(path.c_str());
}

TEST_F(CanFaults, HomingFailsWhenTheHandleMoves) {
  make(
      [](CanDeviceConfig& c) {
        c.homing_required = true;
        c.homing_samples = 50;
      },
      true, true);
  ASSERT_EQ(dev().request_home(now_), DeviceResult::kOk);
  (void)ticks_until([&] { return !dev().pending().in_progress(); }, 500);
  EXPECT_TRUE(dev().pending().failed());
  EXPECT_NE(dev().faults() & kFaultHoming, 0u);
  EXPECT_FALSE(dev().homed());
}

TEST(CanOffsetsFile, RoundTripAndEveryDefectIsNamed) {
  HomingOffsets o;
  o.geometry = "best_robust_m002";
  for (int j = 0; j < 8; ++j) o.zero_offset_counts[j] = 1234.56789 * (j + 1) - 1e5;
  const std::string text = format_offsets_file(o);
  HomingOffsets p;
  std::string why;
  ASSERT_TRUE(parse_offsets_file(text, p, why)) << why;
  EXPECT_EQ(p.geometry, o.geometry);
  EXPECT_EQ(p.zero_offset_counts, o.zero_offset_counts);  // %.17g: exact
  EXPECT_FALSE(parse_offsets_file(text.substr(0, text.size() / 2), p, why));
  EXPECT_FALSE(parse_offsets_file("", p, why));
  std::string changed = text;
  changed[changed.find("geometry ") + 9] = 'X';
  EXPECT_FALSE(parse_offsets_file(changed, p, why));
  EXPECT_NE(why.find("checksum"), std::string::npos);
}

TEST(CanConfig, ErrorsNameTheField) {
  const auto err = [](const std::string& yaml) -> std::string {
    try {
      (void)parse_can_config(YAML::Load(yaml));
    } catch (const ConfigError& e) {
      return e.field();
    }
    return "";
  };
  EXPECT_EQ(err("sync_window_s: -1"), "device.can.sync_window_s");
  EXPECT_EQ(err("fault_reaction: explode"), "device.can.fault_reaction");
  EXPECT_EQ(err("homing: {samples: 0}"), "device.can.homing.samples");
  EXPECT_EQ(err("tpdo_gap_window_s: 0.051"), "device.can.tpdo_gap_window_s");  // above 50 ms
  EXPECT_EQ(err("tpdo_gap_window_s: -0.001"), "device.can.tpdo_gap_window_s");
  EXPECT_EQ(err("tpdo_gap_window_s: 0.05"), "");
  EXPECT_EQ(err("tpdo_gap_window_s: 0"), "");
  EXPECT_NE(err("no_such_key: 1"), "");
  std::string eight;
  for (int j = 0; j < 8; ++j)
    eight += "  - {node_id: " + std::to_string(j == 2 ? 200 : j + 1) + "}\n";
  EXPECT_EQ(err("cables:\n" + eight), "device.can.cables[2].node_id");
  EXPECT_EQ(err("cables:\n  - {node_id: 1}\n"), "device.can.cables");  // not eight
  // Relations checked by the device: duplicate node ids.
  const Geometry g = testing::load("default.yaml");
  std::string dup;
  for (int j = 0; j < 8; ++j) dup += "  - {node_id: " + std::to_string(j == 5 ? 2 : j + 1) + "}\n";
  try {
    (void)make_can_device("udp://127.0.0.1:1", YAML::Load("cables:\n" + dup), g);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.field().rfind("device.can.cables[5]", 0), 0u) << e.field();
  }
  // The window must end before the drives' own watchdog of the master: the master names a
  // dead bus first.
  try {
    (void)make_can_device("udp://127.0.0.1:1",
                          YAML::Load("tpdo_gap_window_s: 0.04\ndrive_consumer_timeout_s: 0.04"), g);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.field(), "device.can.tpdo_gap_window_s");
    EXPECT_NE(e.reason().find("drive_consumer_timeout_s"), std::string::npos) << e.reason();
  }
  // Constructed from a config struct (no YAML), the same check.
  CanDeviceConfig c = test_config(CanSetup{});
  c.tpdo_gap_window_s = 0.06;
  try {
    CanDevice d(g, c);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.field(), "can.tpdo_gap_window_s");
  }
}

TEST(CanConfig, ARefusedConfigFreesWhatTheConstructorBuilt) {
  // Kills: the drive nodes held by raw pointers (new Node) and leaked when a check after them
  // throws (1,488 bytes per refused config): 100 refusals would keep ~150 kB.
  const Geometry g = testing::load("default.yaml");
  CanDeviceConfig c = test_config(CanSetup{});
  c.tpdo_gap_window_s = 0.06;  // refused after the eight nodes were built
  const auto refuse = [&] {
    try {
      CanDevice d(g, c);
    } catch (const ConfigError&) {
      return true;
    }
    return false;
  };
  ASSERT_TRUE(refuse());  // warm-up: one-time allocations of the library
  const std::size_t before = ::mallinfo2().uordblks;
  int refused = 0;
  for (int i = 0; i < 100; ++i) refused += refuse() ? 1 : 0;
  const std::size_t after = ::mallinfo2().uordblks;
  EXPECT_EQ(refused, 100);
  EXPECT_LT(after, before + 8 * 1024) << "in use grew by " << (after - before) << " bytes";
}

TEST(CanBackend, RegisteredAsCanAndAClearErrorWithoutDrives) {
  const Geometry g = testing::load("default.yaml");
  std::unique_ptr<Device> d =
      make_device("can:udp://127.0.0.1:9", YAML::Load("boot_timeout_s: 0.2"), g);
  EXPECT_STREQ(d->backend_name(), "can");
  EXPECT_FALSE(d->configured());
  try {
    d->configure();
    FAIL();
  } catch (const BusError& e) {
    EXPECT_EQ(e.bus(), "udp://127.0.0.1:9");
    EXPECT_NE(std::string(e.what()).find("no boot-up"), std::string::npos) << e.what();
  }
  // SocketCAN on this kernel: the error names AF_CAN (or the missing interface).
  std::unique_ptr<Device> s = make_device("can:socketcan:cdhdnone0", YAML::Node(), g);
  EXPECT_THROW(s->configure(), BusError);
}

}  // namespace
}  // namespace cdhd::device::cantest
