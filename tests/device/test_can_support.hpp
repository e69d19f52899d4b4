#pragma once
// The CAN device against the simulated drives, in-process (a synchronous in-process bus: the
// drives answer inside the device's send) or over UDP loopback (the drives on their own
// thread): the conformance harness and the fixtures of the CAN fault tests.

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "cdhd/common/clock.hpp"
#include "cdhd/device/can_device.hpp"
#include "cdhd/device/can_drive_sim.hpp"
#ifndef CDHD_DEVICE_CONFORMANCE_FIXTURE_ONLY
#define CDHD_DEVICE_CONFORMANCE_FIXTURE_ONLY
#endif
#include "device_conformance.hpp"
#include "model_fixtures.hpp"

namespace cdhd::device::cantest {

/// A configure-time clock that advances 1 µs per call from just before the conformance
/// suite's first cycle time (1 s): the in-process drives then see one time line.
inline std::int64_t fake_clock() {
  static std::atomic<std::int64_t> t{900'000'000};
  return t.fetch_add(1000) % 100'000'000 + 900'000'000;
}

struct CanSetup {
  bool udp = false;
  bool homing_required = false;
  bool moving = true;  // the operator's hand moves (lissajous) or rests at the centre
  bool tap = false;    // in-process: record every frame the device sends (CanRig::sent())
};

/// The device's end of the bus, recording every frame it sends: what the drives receive.
class TapBus final : public can::CanBus {
 public:
  explicit TapBus(std::unique_ptr<can::CanBus> inner) : inner_(std::move(inner)) {
    sent_.reserve(1 << 16);
  }
  [[nodiscard]] const char* kind() const noexcept override { return inner_->kind(); }
  bool send(const can::CanFrame& f) noexcept override {
    sent_.push_back(f);
    return inner_->send(f);
  }
  void flush() noexcept override { inner_->flush(); }
  bool receive(can::CanFrame& f) noexcept override { return inner_->receive(f); }
  void wait(std::int64_t timeout_ns) noexcept override { inner_->wait(timeout_ns); }
  std::vector<can::CanFrame>& sent() { return sent_; }

 private:
  std::unique_ptr<can::CanBus> inner_;
  std::vector<can::CanFrame> sent_;
};

/// The device config of the tests: exact torque scaling (drum radius 16 mm, gear 1, rated
/// torque 1000 mN m: 1 per mille = 1/16 N), distinct encoder offsets per cable.
inline CanDeviceConfig test_config(const CanSetup& s) {
  CanDeviceConfig c;
  for (int j = 0; j < 8; ++j) {
    c.cables[j].node_id = j + 1;
    c.cables[j].drum_radius_mm = 16.0;
    c.cables[j].counts_per_rev = 4096.0;
    c.cables[j].gear_ratio = 1.0;
    c.cables[j].efficiency = 1.0;
    c.cables[j].zero_offset_counts = 1000.0 * (j + 1) - 37.0;
    c.cables[j].max_torque_mnm = 2000.0;
  }
  c.sync_window_s = s.udp ? 0.1 : 0.0;
  c.sdo_timeout_s = 0.2;
  c.boot_timeout_s = 5.0;
  c.master_heartbeat_s = 0.01;
  c.drive_heartbeat_s = 0.05;
  // Over UDP the drives run on wall-clock time while the suite's cycles run faster than it.
  c.drive_heartbeat_timeout_s = s.udp ? 0.0 : 0.25;
  c.drive_consumer_timeout_s = s.udp ? 5.0 : 0.1;
  c.activate_timeout_s = 0.05;
  c.deactivate_timeout_s = 0.05;
  c.homing_timeout_s = s.udp ? 0.02 : 0.1;
  c.clear_faults_timeout_s = 0.05;
  c.homing_samples = 5;
  c.fault_reset_polls = 5;
  c.homing_required = s.homing_required;
  return c;
}

inline can::DriveSimConfig test_sim_config(const CanDeviceConfig& c, bool moving) {
  can::DriveSimConfig d = drive_sim_config(c);
  if (moving) {
    d.plant.motion = SimMotion::kLissajous;
    d.plant.amplitude << 5, 5, 5, 0.02, 0.02, 0.02, 0.02;
    d.plant.frequency_hz.setConstant(0.7);
  }
  return d;
}

/// The device and its eight drives on one bus.
class CanRig {
 public:
  explicit CanRig(const CanSetup& s, CanDeviceConfig cfg)
      : setup_(s), geometry_(testing::load("default.yaml")), config_(std::move(cfg)) {
    const can::DriveSimConfig simcfg = test_sim_config(config_, s.moving);
    if (!s.udp) {
      can::InProcessPair pair = can::make_in_process_pair(8192);
      sim_bus_ = std::move(pair.b);
      sim_ = std::make_unique<can::DriveSim>(geometry_, simcfg, *sim_bus_);
      static_cast<can::InProcessBus*>(sim_bus_.get())->set_on_delivery([this] {
        sim_->process(0);
      });
      std::unique_ptr<can::CanBus> end = std::move(pair.a);
      if (s.tap) {
        auto tap = std::make_unique<TapBus>(std::move(end));
        tap_ = tap.get();
        end = std::move(tap);
      }
      device_ = std::make_unique<CanDevice>(geometry_, config_,
                                            CanDevice::Options{std::move(end), &fake_clock});
    } else {
      sim_bus_ = can::open_can_bus("udp-listen://127.0.0.1:0");
      sim_ = std::make_unique<can::DriveSim>(geometry_, simcfg, *sim_bus_);
      const std::uint16_t port = sim_bus_->local_port();
      thread_ = std::thread([this] {
        while (!stop_.load()) {
          sim_->process(common::monotonic_ns());
          sim_bus_->wait(200'000);
        }
      });
      device_ = std::make_unique<CanDevice>(
          geometry_, config_,
          CanDevice::Options{can::open_can_bus("udp://127.0.0.1:" + std::to_string(port)),
                             nullptr});
    }
  }
  ~CanRig() {
    stop_.store(true);
    if (thread_.joinable()) thread_.join();
    device_.reset();
  }
  CanDevice& device() { return *device_; }
  can::DriveSim& sim() { return *sim_; }
  const CanDeviceConfig& config() const { return config_; }
  bool udp() const { return setup_.udp; }
  /// The frames the device sent so far (CanSetup::tap, in-process only).
  std::vector<can::CanFrame>& sent() { return tap_->sent(); }

  /// Lets the drives act on a switched fault (in-process: at once; over UDP: their thread).
  void kick() {
    if (!setup_.udp) sim_->process(0);
  }
  /// Until `pred` holds (the device handling what arrived meanwhile), at most 5 s.
  template <typename Pred>
  bool until(Pred pred) {
    for (int i = 0; i < 5000; ++i) {
      kick();
      device_->service();
      if (pred()) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    return false;
  }
  /// The tensions the drives command (their RPDO targets), after the drives handled every
  /// RPDO the device sent.
  Vec8 applied_tension() {
    if (setup_.udp) {
      const std::uint64_t sent = device_->counters().rpdos;
      for (int i = 0; i < 5000 && sim_->rpdos() < sent; ++i)
        std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    Vec8 t;
    for (int j = 0; j < 8; ++j) {
      const double mnm = sim_->status(j).target_torque * 1000.0 / 1000.0;  // rated 1000 mN m
      t[j] = config_.cables[j].tension_n(mnm);
    }
    return t;
  }

 private:
  CanSetup setup_;
  Geometry geometry_;
  CanDeviceConfig config_;
  std::unique_ptr<can::CanBus> sim_bus_;
  std::unique_ptr<can::DriveSim> sim_;
  std::unique_ptr<CanDevice> device_;
  TapBus* tap_ = nullptr;  // owned by device_
  std::thread thread_;
  std::atomic<bool> stop_{false};
};

/// The conformance harness: the suite's hooks as faults of the simulated drives.
class CanHarness final : public conformance::Harness {
 public:
  CanHarness(const conformance::HarnessOptions& o, bool udp)
      : rig_(CanSetup{udp, o.homing_required, !o.homing_required},
             test_config(CanSetup{udp, o.homing_required, !o.homing_required})) {}

  Device& device() override { return rig_.device(); }
  void inject_faults(std::uint32_t bits) override {
    if (bits & kFaultDrive) rig_.sim().inject_drive_fault(0, canopen::kEmcyOverCurrent, false);
    if (bits & kFaultBusOff) rig_.sim().pulse_bus_off();
    EXPECT_TRUE(rig_.until([&] { return (rig_.device().faults() & bits) == bits; }))
        << "the device did not see the injected fault bits " << bits;
  }
  void set_persistent_faults(std::uint32_t bits) override {
    if (bits & kFaultDrive) {
      rig_.sim().inject_drive_fault(0, canopen::kEmcyOverCurrent, true);
      EXPECT_TRUE(rig_.until([&] { return (rig_.device().faults() & kFaultDrive) != 0; }));
    }
    if (bits == 0) rig_.sim().clear_fault_causes();
  }
  void set_frames_lost(bool lost) override {
    lost_ = lost;
    rig_.sim().set_drop_tpdo(lost_ || stall_home_ || stall_deact_ ? 0xFF : 0);
  }
  void set_stalled(Transition kind, bool stalled) override {
    switch (kind) {
      case Transition::kActivate:
        rig_.sim().set_ignore_power_up(stalled);
        break;
      case Transition::kDeactivate:
        rig_.sim().set_ignore_power_down(stalled);
        stall_deact_ = stalled;  // and no statusword confirms it
        rig_.sim().set_drop_tpdo(lost_ || stall_home_ || stall_deact_ ? 0xFF : 0);
        break;
      case Transition::kHome:
        stall_home_ = stalled;  // no readings: homing collects nothing
        rig_.sim().set_drop_tpdo(lost_ || stall_home_ || stall_deact_ ? 0xFF : 0);
        break;
      case Transition::kClearFaults:
        rig_.sim().set_sdo_silent(stalled);
        rig_.sim().set_ignore_fault_reset(stalled);
        break;
      case Transition::kNone:
        break;
    }
  }
  Vec8 applied_tension() override { return rig_.applied_tension(); }
  // inject_faults(kFaultDrive) faults drive 1 (cable 1): it removes its own power.
  std::uint8_t unpowered_by(std::uint32_t bits) override { return (bits & kFaultDrive) ? 1 : 0; }

 private:
  CanRig rig_;
  bool lost_ = false;
  bool stall_home_ = false;
  bool stall_deact_ = false;
};

}  // namespace cdhd::device::cantest
