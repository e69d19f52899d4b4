#pragma once
// Conformance suite every Device backend must pass (device_interface.hpp is the contract).
//
// A backend takes part with a harness: it builds the device (not configured) and gives the
// test the hooks a test double of the hardware offers (inject a drive fault, lose frames,
// stall a transition, read back what the motors apply). Instantiate with
//
//   INSTANTIATE_TEST_SUITE_P(Sim, DeviceConformance,
//                            ::testing::Values(ConformanceBackend{"sim", &make_sim_harness}),
//                            conformance_name);
//
// Include this header in one file per test binary (it defines the TEST_Ps); a second file
// of the same binary that only instantiates defines CDHD_DEVICE_CONFORMANCE_FIXTURE_ONLY.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <ostream>
#include <string>

#include "alloc_trap.hpp"
#include "cdhd/device/device_interface.hpp"

namespace cdhd::device::conformance {

struct HarnessOptions {
  bool homing_required = false;
};

/// A backend with the hooks of its hardware's test double.
class Harness {
 public:
  virtual ~Harness() = default;
  /// The device under test, not configured yet.
  virtual Device& device() = 0;
  /// Latches `bits` as the hardware would raise them (a drive fault, a bus-off).
  virtual void inject_faults(std::uint32_t bits) = 0;
  /// The cause of `bits` stays present (0: removed); a fault clear must then fail.
  virtual void set_persistent_faults(std::uint32_t bits) = 0;
  /// Encoder frames stop (true) or arrive again (false).
  virtual void set_frames_lost(bool lost) = 0;
  /// The hardware never completes this transition (true) or behaves again (false).
  virtual void set_stalled(Transition kind, bool stalled) = 0;
  /// The tensions the motors apply now (N), as the hardware double sees them.
  virtual Vec8 applied_tension() = 0;
  /// The motors (bit 0 = cable 1) whose power the hardware double itself removes when
  /// inject_faults(bits) raises these bits (a faulted drive): the device cannot command them.
  virtual std::uint8_t unpowered_by(std::uint32_t bits) = 0;
};

using HarnessFactory = std::unique_ptr<Harness> (*)(const HarnessOptions&);

struct ConformanceBackend {
  std::string name;
  HarnessFactory make = nullptr;
};
inline void PrintTo(const ConformanceBackend& b, std::ostream* os) {
  *os << b.name;
}
inline std::string conformance_name(const ::testing::TestParamInfo<ConformanceBackend>& info) {
  return info.param.name;
}

class DeviceConformance : public ::testing::TestWithParam<ConformanceBackend> {
 protected:
  void SetUp() override { build({}); }

  void build(const HarnessOptions& options) {
    harness_ = GetParam().make(options);
    ASSERT_NE(harness_, nullptr);
    dev_ = &harness_->device();
    ASSERT_FALSE(dev_->configured());
    dev_->configure();
    ASSERT_TRUE(dev_->configured());
    period_ = dev_->spec().read_period_ns;
    ASSERT_GT(period_, 0);
    // A first reading, so the backend has seen a frame.
    tick();
  }

  Device& dev() { return *dev_; }

  /// One cycle as the loop runs it: read, poll. Returns the reading's result.
  DeviceResult tick() {
    now_ += period_;
    const DeviceResult r = dev_->read(now_, sample_);
    (void)dev_->poll(now_);
    return r;
  }

  /// Polls once per period until the transition started by the last request ends, or for
  /// at most `limit_ns` (defaults to the kind's timeout plus ten periods). Returns the result.
  Pending run_transition(std::int64_t limit_ns = -1) {
    const Pending& p = dev_->pending();
    if (limit_ns < 0) limit_ns = dev_->spec().timeout_ns(p.kind) + 10 * period_;
    const std::int64_t end = now_ + limit_ns;
    while (dev_->pending().in_progress() && now_ < end) (void)tick();
    return dev_->pending();
  }

  /// Requests activation and polls it to the end; asserts it succeeded.
  void activate() {
    ASSERT_EQ(dev_->request_activate(now_), DeviceResult::kOk);
    const std::int64_t start = now_;
    const Pending p = run_transition();
    ASSERT_EQ(p.kind, Transition::kActivate);
    ASSERT_EQ(p.state, TransitionState::kDone) << to_string(p.reason);
    EXPECT_LE(now_ - start, dev_->spec().activate_timeout_ns);
    ASSERT_TRUE(dev_->enabled());
  }

  MotorCommand command(double t) const {
    MotorCommand c;
    c.tension.setConstant(t);
    c.stamp_ns = now_;
    return c;
  }
  double t_mid() const { return 0.5 * (dev_->spec().t_min + dev_->spec().t_max); }

  /// The fault hold: every motor the fault left powered applies t_min, the others nothing.
  void expect_fault_hold(std::uint32_t bits, const char* when) {
    const std::uint8_t off = harness_->unpowered_by(bits);
    const Vec8 t = harness_->applied_tension();
    for (int j = 0; j < 8; ++j) {
      if ((off & (1u << j)) != 0) {
        EXPECT_EQ(t[j], 0.0) << when << ", cable " << j + 1 << " (unpowered by the fault)";
      } else {
        EXPECT_EQ(t[j], dev_->spec().t_min) << when << ", cable " << j + 1;
      }
    }
  }

  std::unique_ptr<Harness> harness_;
  Device* dev_ = nullptr;
  std::int64_t period_ = 0;
  std::int64_t now_ = 1'000'000'000;
  EncoderSample sample_;
};

}  // namespace cdhd::device::conformance

#ifndef CDHD_DEVICE_CONFORMANCE_FIXTURE_ONLY
namespace cdhd::device::conformance {

TEST_P(DeviceConformance, SpecIsConsistentWithTheGeometry) {
  const DeviceSpec& s = dev().spec();
  EXPECT_EQ(s.t_min, dev().geometry().t_min());
  EXPECT_EQ(s.t_max, dev().geometry().t_max());
  EXPECT_LT(s.t_min, s.t_max);
  EXPECT_GT(s.max_tension_rate_n_s, 0.0);
  EXPECT_GT(s.encoder_resolution_mm, 0.0);
  EXPECT_GT(s.read_period_ns, 0);
  EXPECT_GT(s.write_period_ns, 0);
  for (Transition t : {Transition::kActivate, Transition::kDeactivate, Transition::kHome,
                       Transition::kClearFaults}) {
    EXPECT_GT(s.timeout_ns(t), 0) << to_string(t);
  }
  EXPECT_EQ(dev().pending().state, TransitionState::kIdle);
  EXPECT_FALSE(dev().enabled());
  EXPECT_EQ(dev().homed(), !s.homing_required);
  EXPECT_STRNE(dev().backend_name(), "");
}

TEST_P(DeviceConformance, ReadingsAreValidWhileDisabled) {
  for (int i = 0; i < 5; ++i) {
    ASSERT_EQ(tick(), DeviceResult::kOk);
    EXPECT_TRUE(sample_.valid);
    EXPECT_TRUE(sample_.q.allFinite());
    EXPECT_GT(sample_.q.minCoeff(), 0.0);  // cable lengths
    EXPECT_EQ(sample_.stamp_ns, now_);
    EXPECT_EQ(sample_.faults, kFaultNone);
  }
  EXPECT_FALSE(dev().enabled());
}

TEST_P(DeviceConformance, RefusesNonFiniteAndOutOfRangeTensionsAndNeverAppliesThem) {
  const DeviceSpec& s = dev().spec();
  const double bad[] = {std::nan(""),
                        std::numeric_limits<double>::infinity(),
                        -std::numeric_limits<double>::infinity(),
                        s.t_max + 1e-6 * s.t_max + 1e-9,
                        s.t_min - 1e-3,
                        -1.0};
  // Disabled: refused first (not "not enabled"), and latched.
  for (double v : bad) {
    MotorCommand c = command(t_mid());
    c.tension[5] = v;
    EXPECT_EQ(dev().write(c), DeviceResult::kRejected) << v;
  }
  EXPECT_NE(dev().faults() & kFaultCommandRejected, 0u);
  ASSERT_EQ(dev().request_clear_faults(now_), DeviceResult::kOk);
  ASSERT_TRUE(run_transition().done());
  EXPECT_EQ(dev().faults(), kFaultNone);

  activate();
  const MotorCommand good = command(t_mid());
  ASSERT_EQ(dev().write(good), DeviceResult::kOk);
  EXPECT_EQ(harness_->applied_tension(), good.tension);
  for (int cable = 0; cable < 8; ++cable) {
    for (double v : bad) {
      MotorCommand c = command(t_mid() + 1.0);
      c.tension[cable] = v;
      EXPECT_EQ(dev().write(c), DeviceResult::kRejected) << "cable " << cable << " " << v;
      EXPECT_EQ(harness_->applied_tension(), good.tension) << "cable " << cable << " " << v;
    }
  }
  EXPECT_NE(dev().faults() & kFaultCommandRejected, 0u);
  (void)tick();
  EXPECT_NE(sample_.faults & kFaultCommandRejected, 0u);  // reported, latched
  EXPECT_TRUE(dev().enabled());                           // the decision is the loop's
  // The bounds themselves are commands.
  EXPECT_EQ(dev().write(command(s.t_min)), DeviceResult::kOk);
  EXPECT_EQ(dev().write(command(s.t_max)), DeviceResult::kOk);
  EXPECT_EQ(harness_->applied_tension(), command(s.t_max).tension);
}

TEST_P(DeviceConformance, ActivationTakesPollingAndCommandsWaitForIt) {
  ASSERT_EQ(dev().request_activate(now_), DeviceResult::kOk);
  const Pending p = dev().pending();
  ASSERT_EQ(p.kind, Transition::kActivate);
  if (p.in_progress()) {
    EXPECT_FALSE(dev().enabled());
    const Vec8 before = harness_->applied_tension();
    EXPECT_EQ(dev().write(command(t_mid())), DeviceResult::kNotEnabled);
    EXPECT_EQ(harness_->applied_tension(), before);
    EXPECT_EQ(p.deadline_ns - p.started_ns, dev().spec().activate_timeout_ns);
  }
  const std::int64_t start = now_;
  const Pending done = run_transition();
  ASSERT_TRUE(done.done()) << to_string(done.reason);
  EXPECT_LE(now_ - start, dev().spec().activate_timeout_ns);
  EXPECT_GT(done.seq, 0u);
  EXPECT_TRUE(dev().enabled());
  // The drives start at pretension.
  EXPECT_TRUE((harness_->applied_tension().array() == dev().spec().t_min).all());
  ASSERT_EQ(dev().write(command(t_mid())), DeviceResult::kOk);
  EXPECT_EQ(harness_->applied_tension(), command(t_mid()).tension);
  // Activating again is done at once.
  ASSERT_EQ(dev().request_activate(now_), DeviceResult::kOk);
  EXPECT_TRUE(run_transition(period_).done());
}

TEST_P(DeviceConformance, DeactivationRemovesPower) {
  activate();
  ASSERT_EQ(dev().write(command(t_mid())), DeviceResult::kOk);
  ASSERT_EQ(dev().request_deactivate(now_), DeviceResult::kOk);
  const std::int64_t start = now_;
  const Pending p = run_transition();
  ASSERT_EQ(p.kind, Transition::kDeactivate);
  ASSERT_TRUE(p.done()) << to_string(p.reason);
  EXPECT_LE(now_ - start, dev().spec().deactivate_timeout_ns);
  EXPECT_FALSE(dev().enabled());
  const Vec8 before = harness_->applied_tension();
  EXPECT_EQ(dev().write(command(t_mid() + 1.0)), DeviceResult::kNotEnabled);
  EXPECT_EQ(harness_->applied_tension(), before);
  EXPECT_EQ(tick(), DeviceResult::kOk);  // lengths stay readable
  EXPECT_TRUE(sample_.valid);
}

TEST_P(DeviceConformance, DeactivationPreemptsARunningActivation) {
  harness_->set_stalled(Transition::kActivate, true);
  ASSERT_EQ(dev().request_activate(now_), DeviceResult::kOk);
  (void)tick();
  ASSERT_TRUE(dev().pending().in_progress());
  EXPECT_EQ(dev().request_activate(now_), DeviceResult::kBusy);
  EXPECT_EQ(dev().request_clear_faults(now_), DeviceResult::kBusy);
  EXPECT_EQ(dev().pending().kind, Transition::kActivate);
  ASSERT_EQ(dev().request_deactivate(now_), DeviceResult::kOk);
  EXPECT_EQ(dev().pending().kind, Transition::kDeactivate);
  harness_->set_stalled(Transition::kActivate, false);
  ASSERT_TRUE(run_transition().done());
  for (int i = 0; i < 20; ++i) (void)tick();
  EXPECT_FALSE(dev().enabled());  // the aborted activation does not complete later
}

TEST_P(DeviceConformance, HomingRequiredRefusesActivationUntilHomed) {
  build({.homing_required = true});
  const DeviceSpec& s = dev().spec();
  ASSERT_TRUE(s.homing_required);
  EXPECT_FALSE(dev().homed());
  EXPECT_EQ(tick(), DeviceResult::kNotHomed);
  EXPECT_FALSE(sample_.valid);  // uncalibrated lengths are not lengths

  EXPECT_EQ(dev().request_activate(now_), DeviceResult::kNotHomed);
  EXPECT_TRUE(dev().pending().failed());
  EXPECT_EQ(dev().pending().reason, TransitionReason::kNotHomed);
  for (int i = 0; i < 10; ++i) (void)tick();
  EXPECT_FALSE(dev().enabled());

  ASSERT_EQ(dev().request_home(now_), DeviceResult::kOk);
  const std::int64_t start = now_;
  const Pending p = run_transition();
  ASSERT_EQ(p.kind, Transition::kHome);
  ASSERT_TRUE(p.done()) << to_string(p.reason);
  EXPECT_LE(now_ - start, s.homing_timeout_ns);
  EXPECT_TRUE(dev().homed());
  EXPECT_EQ(tick(), DeviceResult::kOk);
  EXPECT_TRUE(sample_.valid);
  activate();
  // No homing while the loop has the drives enabled.
  EXPECT_EQ(dev().request_home(now_), DeviceResult::kRejected);
  EXPECT_EQ(dev().pending().reason, TransitionReason::kEnabled);
  EXPECT_TRUE(dev().homed());
}

TEST_P(DeviceConformance, ClearFaultsAfterAnInjectedDriveFault) {
  activate();
  ASSERT_EQ(dev().write(command(t_mid())), DeviceResult::kOk);
  harness_->inject_faults(kFaultDrive);
  EXPECT_NE(dev().faults() & kFaultDrive, 0u);
  // In fault: readings keep the encoder path, the result says fault.
  EXPECT_EQ(tick(), DeviceResult::kFault);
  EXPECT_TRUE(sample_.valid);
  EXPECT_TRUE(sample_.q.allFinite());
  EXPECT_NE(sample_.faults & kFaultDrive, 0u);
  // Commands do not reach the motors, which the device holds at t_min; activation is refused.
  expect_fault_hold(kFaultDrive, "drive fault");
  EXPECT_EQ(dev().write(command(t_mid() + 1.0)), DeviceResult::kFault);
  expect_fault_hold(kFaultDrive, "drive fault, a command refused");
  // The bit is latched: it stays without a clear.
  for (int i = 0; i < 10; ++i) (void)tick();
  EXPECT_NE(dev().faults() & kFaultDrive, 0u);

  ASSERT_EQ(dev().request_deactivate(now_), DeviceResult::kOk);
  ASSERT_TRUE(run_transition().done());
  EXPECT_EQ(dev().request_activate(now_), DeviceResult::kFault);
  EXPECT_EQ(dev().pending().reason, TransitionReason::kFault);

  ASSERT_EQ(dev().request_clear_faults(now_), DeviceResult::kOk);
  const std::int64_t start = now_;
  const Pending p = run_transition();
  ASSERT_EQ(p.kind, Transition::kClearFaults);
  ASSERT_TRUE(p.done()) << to_string(p.reason);
  EXPECT_LE(now_ - start, dev().spec().clear_faults_timeout_ns);
  EXPECT_EQ(dev().faults(), kFaultNone);
  EXPECT_EQ(tick(), DeviceResult::kOk);
  activate();
  EXPECT_EQ(dev().write(command(t_mid())), DeviceResult::kOk);
}

// The fault hold (device_interface.hpp): in a blocking fault the device holds every motor it
// can reach at t_min, whatever the loop sends, until it is deactivated; never in a fault while
// the drives are off.
TEST_P(DeviceConformance, BlockingFaultsHoldTMinUntilDeactivated) {
  bool fresh = true;  // SetUp built the first device
  for (std::uint32_t bit : {kFaultDrive, kFaultBusOff}) {
    SCOPED_TRACE(fault_name(bit));
    if (!fresh) build({});
    fresh = false;
    ASSERT_NO_FATAL_FAILURE(activate());
    const MotorCommand high = command(t_mid());
    ASSERT_EQ(dev().write(high), DeviceResult::kOk);
    ASSERT_EQ(harness_->applied_tension(), high.tension);  // the loop's command, not t_min
    harness_->inject_faults(bit);
    (void)tick();
    expect_fault_hold(bit, "the first cycle");
    // The loop's commands are refused and do not end the hold: it stays at t_min.
    for (int i = 0; i < 20; ++i) {
      EXPECT_EQ(dev().write(command(t_mid() + 0.5 * i)), DeviceResult::kFault);
      (void)tick();
    }
    expect_fault_hold(bit, "20 cycles on");
    EXPECT_NE(dev().faults() & bit, 0u);
    // Deactivated: power is removed, the hold is over.
    ASSERT_EQ(dev().request_deactivate(now_), DeviceResult::kOk);
    ASSERT_TRUE(run_transition().done());
    EXPECT_FALSE(dev().enabled());
    const Vec8 off = harness_->applied_tension();
    for (int i = 0; i < 10; ++i) (void)tick();
    EXPECT_EQ(harness_->applied_tension(), off);
    EXPECT_FALSE(dev().enabled());
  }
}

TEST_P(DeviceConformance, AFaultWhileTheDrivesAreOffPowersNothing) {
  const Vec8 before = harness_->applied_tension();
  harness_->inject_faults(kFaultDrive);
  for (int i = 0; i < 10; ++i) (void)tick();
  EXPECT_FALSE(dev().enabled());
  EXPECT_EQ(harness_->applied_tension(), before);
  // Nor after a deactivation.
  ASSERT_EQ(dev().request_clear_faults(now_), DeviceResult::kOk);
  ASSERT_TRUE(run_transition().done());
  activate();
  ASSERT_EQ(dev().write(command(t_mid())), DeviceResult::kOk);
  ASSERT_EQ(dev().request_deactivate(now_), DeviceResult::kOk);
  ASSERT_TRUE(run_transition().done());
  const Vec8 off = harness_->applied_tension();
  harness_->inject_faults(kFaultBusOff);
  for (int i = 0; i < 10; ++i) (void)tick();
  EXPECT_FALSE(dev().enabled());
  EXPECT_EQ(harness_->applied_tension(), off);
}

TEST_P(DeviceConformance, ClearFailsWhileTheCauseRemains) {
  harness_->set_persistent_faults(kFaultDrive);
  ASSERT_EQ(dev().request_clear_faults(now_), DeviceResult::kOk);
  const Pending p = run_transition();
  ASSERT_TRUE(p.failed());
  EXPECT_EQ(p.reason, TransitionReason::kFaultsRemain);
  EXPECT_NE(dev().faults() & kFaultDrive, 0u);
  harness_->set_persistent_faults(kFaultNone);
  EXPECT_NE(dev().faults() & kFaultDrive, 0u);  // still latched until cleared
  ASSERT_EQ(dev().request_clear_faults(now_), DeviceResult::kOk);
  ASSERT_TRUE(run_transition().done());
  EXPECT_EQ(dev().faults(), kFaultNone);
}

TEST_P(DeviceConformance, BusOffInvalidatesReadings) {
  activate();
  ASSERT_EQ(dev().write(command(t_mid())), DeviceResult::kOk);
  harness_->inject_faults(kFaultBusOff);
  EXPECT_EQ(tick(), DeviceResult::kFault);
  EXPECT_FALSE(sample_.valid);
  EXPECT_NE(sample_.faults & kFaultBusOff, 0u);
  EXPECT_EQ(dev().write(command(t_mid())), DeviceResult::kFault);
  // The bus came back (the double's bus-off is a pulse): the device holds t_min.
  (void)tick();
  expect_fault_hold(kFaultBusOff, "after a bus-off");
  ASSERT_EQ(dev().request_clear_faults(now_), DeviceResult::kOk);
  ASSERT_TRUE(run_transition().done());
  EXPECT_EQ(tick(), DeviceResult::kOk);
  EXPECT_TRUE(sample_.valid);
}

TEST_P(DeviceConformance, LostFramesInvalidateReadingsAndRecoverByThemselves) {
  activate();
  ASSERT_EQ(tick(), DeviceResult::kOk);
  harness_->set_frames_lost(true);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(tick(), DeviceResult::kFault);
    EXPECT_FALSE(sample_.valid);
    EXPECT_NE(sample_.faults & kFaultEncoderFrameLost, 0u);
    EXPECT_NE(dev().faults() & kFaultEncoderFrameLost, 0u);
  }
  EXPECT_TRUE(dev().enabled());  // reported only: the loop decides
  harness_->set_frames_lost(false);
  // Frames return: valid again without a fault clear (within a few periods).
  DeviceResult r = DeviceResult::kFault;
  for (int i = 0; i < 5 && r != DeviceResult::kOk; ++i) r = tick();
  EXPECT_EQ(r, DeviceResult::kOk);
  EXPECT_TRUE(sample_.valid);
  EXPECT_EQ(sample_.faults & kFaultEncoderFrameLost, 0u);
  EXPECT_EQ(dev().faults(), kFaultNone);
}

// The guard rules' order (backend_rules.hpp), where two rules meet: every backend answers the
// same. Kills: the fault and not-enabled checks of write() swapped in one backend (they had
// drifted: one checked fault first, the other not-enabled first).
TEST_P(DeviceConformance, AFaultedDeviceThatIsNotEnabledSaysFault) {
  harness_->inject_faults(kFaultDrive);
  ASSERT_FALSE(dev().enabled());
  ASSERT_NE(dev().faults() & kFaultDrive, 0u);
  const Vec8 before = harness_->applied_tension();
  EXPECT_EQ(dev().write(command(t_mid())), DeviceResult::kFault);
  EXPECT_EQ(harness_->applied_tension(), before);
  // A tension out of bounds is refused before the state matters.
  MotorCommand bad = command(t_mid());
  bad.tension[0] = std::nan("");
  EXPECT_EQ(dev().write(bad), DeviceResult::kRejected);
  EXPECT_EQ(harness_->applied_tension(), before);
}

// The requests' rules (TransitionTracker::admit, applied by BackendBase for every backend),
// where two meet. Kills: activation checking homed before the blocking faults (an un-homed
// device whose drive is in fault would answer "not homed" and hide the fault), and homing
// checking the fault before "enabled" (the loop's drives would be told of a fault it already
// holds instead of being refused for being enabled).
TEST_P(DeviceConformance, RequestsWhereTwoRulesMeetAnswerByTheFirst) {
  build({.homing_required = true});
  ASSERT_FALSE(dev().homed());
  harness_->inject_faults(kFaultDrive);
  EXPECT_EQ(dev().request_activate(now_), DeviceResult::kFault);
  EXPECT_EQ(dev().pending().reason, TransitionReason::kFault);
  ASSERT_EQ(dev().request_clear_faults(now_), DeviceResult::kOk);
  ASSERT_TRUE(run_transition().done());
  ASSERT_EQ(dev().request_home(now_), DeviceResult::kOk);
  ASSERT_TRUE(run_transition().done());
  activate();
  harness_->inject_faults(kFaultDrive);
  (void)tick();
  ASSERT_NE(dev().faults() & kFaultDrive, 0u);
  if (dev().enabled()) {  // a backend whose drive in fault keeps power
    EXPECT_EQ(dev().request_home(now_), DeviceResult::kRejected);
    EXPECT_EQ(dev().pending().reason, TransitionReason::kEnabled);
  } else {
    EXPECT_EQ(dev().request_home(now_), DeviceResult::kFault);
    EXPECT_EQ(dev().pending().reason, TransitionReason::kFault);
  }
  // A deactivation is never refused, also in fault and while the drives are enabled.
  EXPECT_EQ(dev().request_deactivate(now_), DeviceResult::kOk);
}

// Kills: read() checking homed before the invalidating faults (an un-homed device with lost
// frames saying "not homed" hides that the encoder path is gone).
TEST_P(DeviceConformance, LostFramesOnAnUnhomedDeviceSayFault) {
  build({.homing_required = true});
  ASSERT_FALSE(dev().homed());
  harness_->set_frames_lost(true);
  EXPECT_EQ(tick(), DeviceResult::kFault);
  EXPECT_FALSE(sample_.valid);
  EXPECT_NE(sample_.faults & kFaultEncoderFrameLost, 0u);
  harness_->set_frames_lost(false);
  DeviceResult r = DeviceResult::kFault;
  for (int i = 0; i < 5 && r == DeviceResult::kFault; ++i) r = tick();
  EXPECT_EQ(r, DeviceResult::kNotHomed);
}

TEST_P(DeviceConformance, StalledTransitionsTimeOut) {
  build({.homing_required = true});
  struct Case {
    Transition kind;
    DeviceResult (Device::*request)(std::int64_t) noexcept;
  };
  // Home first (while stalled it must time out), then the others on a homed device.
  const Case cases[] = {{Transition::kHome, &Device::request_home},
                        {Transition::kActivate, &Device::request_activate},
                        {Transition::kClearFaults, &Device::request_clear_faults},
                        {Transition::kDeactivate, &Device::request_deactivate}};
  for (const Case& c : cases) {
    SCOPED_TRACE(to_string(c.kind));
    if (c.kind == Transition::kActivate) {
      harness_->set_stalled(Transition::kHome, false);
      ASSERT_EQ(dev().request_clear_faults(now_), DeviceResult::kOk);  // the homing fault
      ASSERT_TRUE(run_transition().done());
      ASSERT_EQ(dev().request_home(now_), DeviceResult::kOk);
      ASSERT_TRUE(run_transition().done());
    }
    harness_->set_stalled(c.kind, true);
    ASSERT_EQ((dev().*c.request)(now_), DeviceResult::kOk);
    const std::int64_t timeout = dev().spec().timeout_ns(c.kind);
    const std::int64_t start = now_;
    // Still running just before the deadline...
    while (now_ + period_ <= start + timeout) (void)tick();
    EXPECT_TRUE(dev().pending().in_progress());
    // ...failed once past it.
    const Pending p = run_transition(10 * period_);
    EXPECT_EQ(p.kind, c.kind);
    EXPECT_TRUE(p.failed());
    EXPECT_EQ(p.reason, TransitionReason::kTimeout);
    EXPECT_GT(p.finished_ns, start + timeout);
    harness_->set_stalled(c.kind, false);
    if (c.kind == Transition::kHome) {
      EXPECT_FALSE(dev().homed());
      EXPECT_NE(dev().faults() & kFaultHoming, 0u);
    }
    if (c.kind == Transition::kActivate) {
      EXPECT_FALSE(dev().enabled());
    }
  }
}

TEST_P(DeviceConformance, RequestsBeforeConfigureAreRefused) {
  harness_ = GetParam().make({});
  Device& d = harness_->device();
  EXPECT_EQ(d.request_activate(now_), DeviceResult::kNotConfigured);
  EXPECT_EQ(d.pending().reason, TransitionReason::kNotConfigured);
  EXPECT_EQ(d.request_home(now_), DeviceResult::kNotConfigured);
  EXPECT_FALSE(d.enabled());
  MotorCommand c;
  c.tension.setConstant(0.5 * (d.spec().t_min + d.spec().t_max));
  EXPECT_NE(d.write(c), DeviceResult::kOk);
  dev_ = &d;  // TearDown-free fixture: keep the pointer valid
}

TEST_P(DeviceConformance, CycleCallsAndRequestsNeverAllocate) {
  build({.homing_required = true});
  const MotorCommand good = command(t_mid());
  MotorCommand bad = good;
  bad.tension[2] = std::nan("");
  std::size_t allocations = 0;
  int results = 0;
  {
    cdhd::test::AllocationTrap trap;
    results += dev().request_activate(now_) == DeviceResult::kNotHomed;
    results += dev().request_home(now_) == DeviceResult::kOk;
    for (int i = 0; i < 2000 && !dev().homed(); ++i) (void)tick();
    results += dev().request_activate(now_) == DeviceResult::kOk;
    for (int i = 0; i < 100 && !dev().enabled(); ++i) (void)tick();
    for (int i = 0; i < 200; ++i) {
      now_ += period_;
      results += dev().read(now_, sample_) == DeviceResult::kOk;
      results += dev().write(good) == DeviceResult::kOk;
      (void)dev().poll(now_);
      (void)dev().pending();
      (void)dev().faults();
    }
    results += dev().write(bad) == DeviceResult::kRejected;
    harness_->inject_faults(kFaultDrive);
    results += tick() == DeviceResult::kFault;
    results += dev().request_deactivate(now_) == DeviceResult::kOk;
    (void)run_transition();
    results += dev().request_clear_faults(now_) == DeviceResult::kOk;
    (void)run_transition();
    results += dev().faults() == kFaultNone;
    allocations = trap.count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(results, 3 + 400 + 5);
  EXPECT_TRUE(dev().homed());
}

}  // namespace cdhd::device::conformance
#endif  // CDHD_DEVICE_CONFORMANCE_FIXTURE_ONLY
