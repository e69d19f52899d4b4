// Loop core: state machine, fades, validation, blending, scaling, bounds, faults, allocation.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <vector>

#include "alloc_trap.hpp"
#include "cdhd/common/clock.hpp"
#include "loop_fixture.hpp"

namespace cdhd::master::test {
namespace {

using device::Vec7;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

Vec7 model_units(const std::array<double, 7>& w) {
  Vec7 f;
  for (int i = 0; i < 7; ++i) f[i] = i < 3 ? w[i] : 1000.0 * w[i];
  return f;
}

std::vector<LoopEvent> drain(HapticLoop& loop) {
  std::vector<LoopEvent> out;
  LoopEvent e;
  while (loop.events().pop(e)) out.push_back(e);
  return out;
}
int count(const std::vector<LoopEvent>& events, LoopEventKind kind) {
  int n = 0;
  for (const auto& e : events) n += e.kind == kind ? 1 : 0;
  return n;
}

using HapticLoopTest = LoopFixture;

TEST_F(HapticLoopTest, StateMachineTransitionsAndRefusals) {
  build();
  run(5);
  EXPECT_EQ(loop->state(), msg::OperatingStateKind::kDisabled);
  EXPECT_EQ(loop->reason(), msg::StateReason::kStartup);
  EXPECT_TRUE(loop->pose_valid());

  command(msg::OperatingCommandKind::kPause);  // not from DISABLED
  command(msg::OperatingCommandKind::kResume);
  EXPECT_EQ(step(), msg::OperatingStateKind::kDisabled);
  EXPECT_EQ(loop->counters().commands_refused, 2u);

  enable();
  EXPECT_EQ(loop->reason(), msg::StateReason::kCommand);
  command(msg::OperatingCommandKind::kPause);
  EXPECT_EQ(step(), msg::OperatingStateKind::kPaused);
  command(msg::OperatingCommandKind::kResume);
  EXPECT_EQ(step(), msg::OperatingStateKind::kEnabled);
  command(msg::OperatingCommandKind::kDisable);
  EXPECT_EQ(step(), msg::OperatingStateKind::kDisabled);
  command(msg::OperatingCommandKind::kEnable);
  command(msg::OperatingCommandKind::kPause);
  EXPECT_EQ(step(), msg::OperatingStateKind::kPaused);
  command(msg::OperatingCommandKind::kDisable);
  EXPECT_EQ(step(), msg::OperatingStateKind::kDisabled);

  msg::OperatingState published;
  ASSERT_TRUE(io->state.read(published));
  EXPECT_EQ(published.state, msg::OperatingStateKind::kDisabled);
  EXPECT_EQ(published.transitions, loop->counters().transitions);
  const auto events = drain(*loop);
  EXPECT_EQ(count(events, LoopEventKind::kStateChanged), 7);
  EXPECT_EQ(count(events, LoopEventKind::kCommandRefused), 2);
}

TEST_F(HapticLoopTest, PretensionRendersNoWrenchOutsideEnabled) {
  build();
  run(3);
  // DISABLED: the zero-wrench distribution; what the motors render must vanish up to the
  // pose error of DPK on quantised lengths (the tensions are 0.5-1 N).
  const Vec7 rendered = device->rendered_wrench();
  EXPECT_LT(rendered.head<3>().norm(), 1e-3);
  EXPECT_LT(rendered.tail<4>().norm(), 0.05);
  EXPECT_NEAR(loop->tensions().t.minCoeff(), geometry.t_min(), 1e-9);  // one cable at t_min
}

TEST_F(HapticLoopTest, RenderedWrenchEqualsCommandedAtFullWeight) {
  build();
  enable();
  const std::array<double, 7> w{3.0, -2.0, 1.0, 0.05, 0.0, -0.03, 0.02};
  for (int i = 0; i < 400; ++i) {
    send(w);
    (void)step();
  }
  EXPECT_DOUBLE_EQ(loop->sources().state(0).weight, 1.0);
  const Vec7 f = model_units(w);
  EXPECT_LT((loop->requested_wrench() - f).norm(), 1e-9);
  ASSERT_DOUBLE_EQ(loop->force_scale(), 1.0);
  EXPECT_LT((loop->commanded_wrench() - f).norm(), 1e-9);
  // The simulated motors render through the statics of the true pose.
  const Vec7 r = device->rendered_wrench();
  EXPECT_LT((r.head<3>() - f.head<3>()).norm(), 1e-2 * f.head<3>().norm());
  EXPECT_LT((r.tail<4>() - f.tail<4>()).norm(), 1e-2 * f.tail<4>().norm() + 1.0);
}

TEST_F(HapticLoopTest, GainAndSaturationPerSource) {
  LoopConfig cfg;
  SourceConfig s = test_source();
  s.gain = 2.0;
  s.max_force_n = 5.0;
  s.fade_in_s = 0.01;
  cfg.sources.push_back(s);
  build({}, cfg);
  enable();
  for (int i = 0; i < 20; ++i) {
    send({2.0, 0, 0, 0, 0, 0, 0});
    (void)step();
  }
  EXPECT_NEAR(loop->requested_wrench()[0], 4.0, 1e-12);
  for (int i = 0; i < 2; ++i) {
    send({4.0, 3.0, 0, 0, 0, 0, 0});  // gained to |F| = 10: saturated to 5, direction kept
    (void)step();
  }
  EXPECT_NEAR(loop->requested_wrench()[0], 4.0, 1e-12);
  EXPECT_NEAR(loop->requested_wrench()[1], 3.0, 1e-12);
}

TEST_F(HapticLoopTest, InfeasibleWrenchIsScaledNotClipped) {
  LoopConfig cfg;
  SourceConfig s = test_source();
  s.max_force_n = 1000.0;
  s.reject_force_n = 2000.0;
  s.fade_in_s = 0.01;
  cfg.sources.push_back(s);
  build({}, cfg);
  enable();
  const std::array<double, 7> w{0.0, 0.0, 600.0, 0, 0, 0, 0};
  for (int i = 0; i < 20; ++i) {
    send(w);
    (void)step();
  }
  const double scale = loop->force_scale();
  ASSERT_GT(scale, 0.0);
  ASSERT_LT(scale, 1.0);
  EXPECT_GT(loop->counters().scaled_cycles, 0u);
  // Rendered = s f exactly in direction; the limiting cable sits at t_max.
  EXPECT_LT((loop->commanded_wrench() - scale * model_units(w)).norm(), 1e-9);
  EXPECT_NEAR(loop->tensions().t.maxCoeff(), geometry.t_max(), 1e-6);
  EXPECT_GE(loop->tensions().t.minCoeff(), geometry.t_min() - 1e-12);
  const Vec7 r = device->rendered_wrench();
  EXPECT_LT((r.head<3>() - loop->commanded_wrench().head<3>()).norm(), 1e-2 * r.head<3>().norm());
  msg::DeviceStatus st;
  ASSERT_TRUE(io->status.read(st));
  EXPECT_NEAR(st.force_scale, scale, 1e-6);  // published a few cycles earlier
}

TEST_F(HapticLoopTest, MalformedSamplesAreRejectedAndCounted) {
  build();
  enable();
  for (int i = 0; i < 300; ++i) {
    send({1.0, 0, 0, 0, 0, 0, 0});
    (void)step();
  }
  const Vec7 before = loop->requested_wrench();
  (void)drain(*loop);
  const std::array<std::array<double, 7>, 4> bad{{{kNaN, 0, 0, 0, 0, 0, 0},
                                                  {1e6, 0, 0, 0, 0, 0, 0},
                                                  {0, 0, 0, 0, 50.0, 0, 0},
                                                  {0, 0, 0, 0, 0, 0, INFINITY}}};
  for (const auto& w : bad) {
    send(w);
    (void)step();
  }
  EXPECT_EQ(loop->sources().state(0).rejected, 4u);
  EXPECT_LT((loop->requested_wrench() - before).norm(), 1e-12);  // the last good one held
  send({1.0, 0, 0, 0, 0, 0, 0});
  (void)step();
  send({0, 0, 0, 0, 0, kNaN, 0});
  (void)step();
  EXPECT_EQ(loop->sources().state(0).rejected, 5u);
  const auto events = drain(*loop);
  EXPECT_EQ(count(events, LoopEventKind::kSampleRejected), 2);  // once per burst
  ASSERT_FALSE(events.empty());
  EXPECT_EQ(events.front().code, static_cast<std::uint8_t>(RejectCause::kNonFinite));
  EXPECT_TRUE(loop->motor_tensions().allFinite());
}

/// Runs the source to full weight, then records the requested Fx per cycle.
class FadeTest : public LoopFixture {
 protected:
  static constexpr double kF = 4.0;
  void settle() {
    build();
    enable();
    for (int i = 0; i < 300; ++i) {
      send({kF, 0, 0, 0, 0, 0, 0});
      (void)step();
    }
    ASSERT_DOUBLE_EQ(loop->sources().state(0).weight, 1.0);
  }
  // Max per-cycle change of Fx over `cycles` cycles, with `feed` sending or not.
  double max_step(int cycles, bool feed, std::vector<double>* trace = nullptr) {
    double prev = loop->requested_wrench()[0];
    double worst = 0.0;
    for (int i = 0; i < cycles; ++i) {
      if (feed) send({kF, 0, 0, 0, 0, 0, 0});
      (void)step();
      const double fx = loop->requested_wrench()[0];
      worst = std::max(worst, std::abs(fx - prev));
      prev = fx;
      if (trace) trace->push_back(fx);
    }
    return worst;
  }
};

TEST_F(FadeTest, StaleSourceFadesOutWithoutStepAndBackIn) {
  settle();
  const SourceConfig cfg = test_source();
  std::vector<double> trace;
  const double out_step = max_step(100, false, &trace);
  EXPECT_LE(out_step, kF * 0.001 / cfg.fade_out_s + 1e-9);  // slope bound: no step
  // Held while not stale yet, zero after stale + fade time.
  EXPECT_DOUBLE_EQ(trace[2], kF);
  const auto done = static_cast<std::size_t>((cfg.hold_s + cfg.fade_out_s) * 1000.0) + 2;
  EXPECT_DOUBLE_EQ(trace[done], 0.0);
  EXPECT_GT(trace[done - 10], 0.0);  // and not earlier than the fade time allows
  EXPECT_FALSE(loop->sources().healthy(0));

  trace.clear();
  const double in_step = max_step(300, true, &trace);
  EXPECT_LE(in_step, kF * 0.001 / cfg.fade_in_s + 1e-9);
  const auto in_done = static_cast<std::size_t>(cfg.fade_in_s * 1000.0) + 1;
  EXPECT_LT(trace[in_done - 20], kF);
  EXPECT_DOUBLE_EQ(trace[in_done], kF);
  const auto events = drain(*loop);
  EXPECT_GE(count(events, LoopEventKind::kSourceLost), 1);
  EXPECT_GE(count(events, LoopEventKind::kSourceReturned), 2);  // first sample, and return
}

TEST_F(FadeTest, DeadlineMissIsCountedButTheCommandIsHeldThroughTheGap) {
  settle();
  const SourceConfig cfg = test_source();
  io->sources[0].deadline_misses.fetch_add(1);  // the transport reports a missed deadline
  std::vector<double> trace;
  (void)max_step(static_cast<int>(cfg.hold_s * 1000.0) - 1, false,
                 &trace);                            // silent, within the hold
  for (double fx : trace) EXPECT_DOUBLE_EQ(fx, kF);  // held at full force: no dip
  EXPECT_TRUE(loop->sources().healthy(0));
  EXPECT_EQ(loop->sources().state(0).deadline_missed, 1u);  // counted and reported
  EXPECT_EQ(loop->sources().dip_cycles(0), 0u);
  trace.clear();
  (void)max_step(5, false, &trace);  // beyond the hold: now it fades
  EXPECT_LT(trace.back(), kF);
  EXPECT_FALSE(loop->sources().healthy(0));
  EXPECT_GT(loop->sources().dip_cycles(0), 0u);
}

TEST_F(FadeTest, JitteryArrivalsWithinTheHoldNeverDipTheForce) {
  settle();
  // Answers arriving in bursts with gaps of up to 4 ms (hold 5 ms): the force never dips.
  std::vector<double> trace;
  for (int burst = 0; burst < 50; ++burst) {
    (void)max_step(1, true, &trace);
    (void)max_step(burst % 5, false, &trace);
  }
  for (double fx : trace) EXPECT_DOUBLE_EQ(fx, kF);
  EXPECT_EQ(loop->sources().dip_cycles(0), 0u);
  EXPECT_DOUBLE_EQ(loop->sources().max_dip_force_n(), 0.0);
}

TEST_F(FadeTest, AnswersToStaleOrUnknownPosesAreRejected) {
  settle();
  const SourceConfig cfg = test_source();
  const std::uint64_t rejected = loop->sources().state(0).rejected;
  const std::uint64_t old_pose = loop->pose_seq() - 5;
  run(static_cast<int>(cfg.max_pose_age_s * 1000.0) + 5);  // that pose is now too old
  io->send_force(0, force_command({kF, 0, 0, 0, 0, 0, 0}, ++source_seq[0], old_pose), now);
  (void)step();
  EXPECT_EQ(loop->sources().state(0).rejected, rejected + 1);
  // A pose this master never sent (another master's, or from the future).
  io->send_force(0, force_command({kF, 0, 0, 0, 0, 0, 0}, ++source_seq[0], loop->pose_seq() + 1000),
                 now);
  (void)step();
  EXPECT_EQ(loop->sources().state(0).rejected, rejected + 2);
  // An answer to the newest pose is taken.
  send({kF, 0, 0, 0, 0, 0, 0});
  (void)step();
  EXPECT_EQ(loop->sources().state(0).rejected, rejected + 2);
}

TEST_F(FadeTest, StampsFarFromTheMasterClockAreRejected) {
  settle();
  const std::uint64_t rejected = loop->sources().state(0).rejected;
  for (const double offset_s : {-10.0, 10.0, 0.0}) {
    msg::ForceCommand c = force_command({kF, 0, 0, 0, 0, 0, 0}, ++source_seq[0], loop->pose_seq());
    c.header.stamp_ns =
        static_cast<std::uint64_t>(static_cast<double>(common::wire_clock_ns()) + offset_s * 1e9);
    io->send_force(0, c, now);
    (void)step();
  }
  EXPECT_EQ(loop->sources().state(0).rejected, rejected + 2);  // ±10 s out, the on-time one in
}

TEST_F(FadeTest, SequenceGoingBackwardsIsCountedAsAWriterRestart) {
  settle();
  source_seq[0] = 0;  // the source restarted: its sequence begins again
  send({kF, 0, 0, 0, 0, 0, 0});
  (void)step();
  EXPECT_EQ(loop->sources().state(0).writer_restarts, 1u);
  EXPECT_DOUBLE_EQ(loop->requested_wrench()[0], kF);  // its command is used
  EXPECT_EQ(count(drain(*loop), LoopEventKind::kWriterRestarted), 1);
}

// A second writer of the source's id (the DDS layer refuses its samples and reports it):
// the source is held, then faded out, while it writes, even though its owner keeps sending;
// once it stopped for the hold time, the owner fades back in. Never a step. Catches an
// arbiter that ignores SourceLink::competing (the owner's commands go on at full weight, as
// a mix of the two writers did before), and one that cuts the force at once (a step).
TEST_F(FadeTest, ASecondWriterHoldsThenFadesTheSourceAndNeverSteps) {
  settle();
  const SourceConfig cfg = test_source();
  std::vector<double> trace;
  double worst = 0.0;
  for (int i = 0; i < 200; ++i) {  // 200 ms of a competing writer beside the owner
    io->sources[0].competing.fetch_add(1);
    io->sources[0].last_competing_ns.store(now + kPeriodNs);  // seen in this cycle
    worst = std::max(worst, max_step(1, true, &trace));
  }
  EXPECT_LE(worst, kF * 0.001 / cfg.fade_out_s + 1e-9);
  EXPECT_DOUBLE_EQ(trace[static_cast<std::size_t>(cfg.hold_s * 1000.0) - 2], kF);  // held
  EXPECT_DOUBLE_EQ(trace.back(), 0.0);                                             // faded
  EXPECT_EQ(loop->sources().state(0).competing, 200u);  // reported in the status
  EXPECT_FALSE(loop->sources().healthy(0));
  trace.clear();
  worst = max_step(400, true, &trace);  // the second writer is gone: the owner returns
  EXPECT_LE(worst, kF * 0.001 / cfg.fade_in_s + 1e-9);
  EXPECT_DOUBLE_EQ(trace.back(), kF);
  EXPECT_EQ(loop->sources().state(0).writer_restarts, 0u);  // its owner never changed
}

// The id's owner left and another writer took it over (SourceLink::owner_changes, its
// sequence starting again): the old command is held, faded to zero, and only then does the
// new writer's command fade in. Catches taking the new writer's command at the old weight
// (a step from +kF to -kF) and counting its restarted sequence as a backwards jump each time.
TEST_F(FadeTest, ANewOwnerOfTheIdFadesInOnlyAfterTheOldOneFadedOut) {
  settle();
  const SourceConfig cfg = test_source();
  io->sources[0].owner_changes.store(1);
  std::uint64_t seq = 0;
  double prev = loop->requested_wrench()[0];
  double worst = 0.0;
  bool negative = false;  // once the new command shows, the old one never again
  for (int i = 0; i < 600; ++i) {
    io->send_force(0, force_command({-kF, 0, 0, 0, 0, 0, 0}, ++seq, loop->pose_seq()), now + 50000);
    (void)step();
    const double fx = loop->requested_wrench()[0];
    worst = std::max(worst, std::abs(fx - prev));
    if (negative) {
      EXPECT_LE(fx, 0.0) << "cycle " << i;
    }
    negative = negative || fx < 0.0;
    prev = fx;
  }
  EXPECT_LE(worst, kF * 0.001 / std::min(cfg.fade_out_s, cfg.fade_in_s) + 1e-9);
  EXPECT_DOUBLE_EQ(prev, -kF);  // the new owner renders, at full weight
  EXPECT_EQ(loop->sources().state(0).writer_restarts, 1u);
  EXPECT_EQ(count(drain(*loop), LoopEventKind::kWriterRestarted), 0);
}

TEST_F(FadeTest, ALoopStallRestartsTheSourcesSoftly) {
  settle();
  now += 5 * 1000 * kPeriodNs;  // the process was frozen for 5 s
  send({kF, 0, 0, 0, 0, 0, 0});
  (void)step();
  EXPECT_EQ(loop->counters().stalls, 1u);
  EXPECT_LT(loop->requested_wrench()[0], 0.1 * kF);  // no resumption at full force
  std::vector<double> trace;
  const double worst = max_step(600, true, &trace);
  EXPECT_LE(worst, kF * 0.001 / test_source().fade_in_s + 1e-9);  // fades in, no step
  EXPECT_DOUBLE_EQ(trace.back(), kF);
  EXPECT_EQ(loop->sources().dip_cycles(0), 0u);  // a restart's fade-in is not a dip
  EXPECT_EQ(count(drain(*loop), LoopEventKind::kLoopStalled), 1);
}

TEST_F(FadeTest, LostLivelinessFadesEvenWithSamples) {
  settle();
  io->sources[0].alive.store(false);
  const double worst = max_step(80, true);
  EXPECT_LE(worst, kF * 0.001 / test_source().fade_out_s + 1e-9);
  EXPECT_DOUBLE_EQ(loop->requested_wrench()[0], 0.0);
}

TEST_F(HapticLoopTest, OneSourceLostTheOtherStays) {
  LoopConfig cfg;
  cfg.sources = {test_source(1), test_source(2)};
  build({}, cfg);
  enable();
  for (int i = 0; i < 300; ++i) {
    send({1.0, 0, 0, 0, 0, 0, 0}, 0);
    send({0, 2.0, 0, 0, 0, 0, 0}, 1);
    (void)step();
  }
  for (int i = 0; i < 100; ++i) {
    send({0, 2.0, 0, 0, 0, 0, 0}, 1);
    (void)step();
  }
  EXPECT_DOUBLE_EQ(loop->requested_wrench()[0], 0.0);
  EXPECT_DOUBLE_EQ(loop->requested_wrench()[1], 2.0);
}

TEST_F(HapticLoopTest, EnableIsASoftStart) {
  build();
  for (int i = 0; i < 50; ++i) {
    send({5.0, 0, 0, 0, 0, 0, 0});
    (void)step();
  }
  command(msg::OperatingCommandKind::kEnable);
  send({5.0, 0, 0, 0, 0, 0, 0});
  ASSERT_EQ(step(), msg::OperatingStateKind::kEnabled);
  EXPECT_LE(loop->commanded_wrench()[0], 5.0 * 0.001 / test_source().fade_in_s + 1e-9);
}

TEST_F(HapticLoopTest, PresenceLostPausesAndBlocksEnable) {
  build();
  enable();
  device->set_buttons(device::kButtonNone);
  EXPECT_EQ(step(), msg::OperatingStateKind::kPaused);
  EXPECT_EQ(loop->reason(), msg::StateReason::kPresenceLost);
  command(msg::OperatingCommandKind::kResume);
  EXPECT_EQ(step(), msg::OperatingStateKind::kPaused);
  device->set_buttons(device::kButtonPresence);
  command(msg::OperatingCommandKind::kResume);
  EXPECT_EQ(step(), msg::OperatingStateKind::kEnabled);
}

TEST_F(HapticLoopTest, DeviceFaultHoldsPretensionThenPowersOff) {
  LoopConfig cfg;
  cfg.fault_hold_s = 0.1;
  build({}, cfg);
  enable();
  for (int i = 0; i < 300; ++i) {
    send({3.0, 0, 0, 0, 0, 0, 0});
    (void)step();
  }
  device->inject_faults(device::kFaultDrive);
  EXPECT_EQ(step(), msg::OperatingStateKind::kFault);
  EXPECT_EQ(loop->reason(), msg::StateReason::kDeviceFault);
  for (int i = 0; i < 90; ++i) {
    EXPECT_EQ(step(), msg::OperatingStateKind::kFault);
    EXPECT_TRUE((loop->motor_tensions().array() == geometry.t_min()).all());
    EXPECT_TRUE(device->enabled());
  }
  run(20);
  EXPECT_FALSE(device->enabled());
  EXPECT_EQ(count(drain(*loop), LoopEventKind::kDrivesOff), 1);

  command(msg::OperatingCommandKind::kEnable);  // a fault is cleared first
  EXPECT_EQ(step(), msg::OperatingStateKind::kFault);
  command(msg::OperatingCommandKind::kDisable);
  EXPECT_EQ(step(), msg::OperatingStateKind::kFault);
  command(msg::OperatingCommandKind::kClearFault);
  EXPECT_EQ(step(),
            msg::OperatingStateKind::kFault);  // the device resets its faults over a few cycles
  ASSERT_TRUE(step_until(msg::OperatingStateKind::kDisabled));
  for (int i = 0; i < 100 && !device->enabled(); ++i) (void)step();
  EXPECT_TRUE(device->enabled());  // pretension again
  enable();
}

// What <dev>/status says of the passive cables while the loop holds pretension: with a
// solved pose, the tensions the motor cables at t_min give there (the platform's internal
// rows of A^T t vanish: checked against the model's own statics at that pose, not the
// loop's); without one (the estimator's cold start after a stall, lengths no pose explains),
// NaN: not computed. Never 0 N, which read as ten slack cables (t9..t18 were zeroed in every
// hold).
TEST_F(HapticLoopTest, StatusDuringAPretensionHoldNeverShowsSlackPassiveCables) {
  LoopConfig cfg;
  cfg.status_rate_hz = cfg.rate_hz;  // a status every cycle
  build({}, cfg);
  enable();
  run(100);
  msg::DeviceStatus st;
  auto check = [&](const char* when) {
    if (!io->status.read(st)) {
      ADD_FAILURE() << when << ": no status";
      return false;
    }
    for (int j = 0; j < 8; ++j) EXPECT_DOUBLE_EQ(st.tensions[j], geometry.t_min()) << when;
    device::Vec18 t;
    for (int j = 0; j < 18; ++j) t[j] = st.tensions[j];
    if (std::isnan(t[8])) {
      EXPECT_TRUE(t.tail<10>().array().isNaN().all()) << when << ": all passive not computed";
      EXPECT_FALSE(loop->pose_valid()) << when << ": a pose, yet not computed";
      return false;
    }
    EXPECT_TRUE(loop->pose_valid()) << when;
    device::StaticsData d;
    EXPECT_EQ(device::statics(geometry, loop->pose(), cfg.estimator.wrench, d),
              device::Status::kOk);
    const Eigen::Matrix<double, 17, 1> r = d.at * t;
    EXPECT_LT(r.tail<10>().cwiseAbs().maxCoeff(), 1e-6)
        << when << ": passive tensions " << t.tail<10>().transpose()
        << " are not what the motor cables at t_min give";
    return true;
  };
  // A device fault: the fault hold, the pose still solved.
  device->inject_faults(device::kFaultDrive);
  ASSERT_EQ(step(), msg::OperatingStateKind::kFault);
  EXPECT_TRUE(check("fault hold"));
  // A loop stall in the fault hold: the estimator starts cold; every status on the way back
  // is either not computed or right.
  now += 2000 * kPeriodNs;
  bool computed = false;
  for (int i = 0; i < 20 && !computed; ++i) {
    (void)step();
    computed = check("after the stall");
  }
  EXPECT_TRUE(computed) << "the pose came back";
  // Lengths no pose explains (the estimator never solves): not computed, from the start.
  loop.reset();
  build({}, cfg, false);
  device::Vec8 offset = device::Vec8::Zero();
  offset[0] = 40.0;
  offset[7] = -40.0;
  device->set_length_offset(offset);
  for (int i = 0; i < 5; ++i) {
    (void)step();
    EXPECT_FALSE(check("lengths no pose explains"));
  }
}

TEST_F(HapticLoopTest, LostEncoderFramesFault) {
  build();
  enable();
  device->set_frames_lost(true);
  EXPECT_EQ(step(), msg::OperatingStateKind::kFault);
  EXPECT_EQ(loop->reason(), msg::StateReason::kEncoderInvalid);
  EXPECT_FALSE(loop->pose_valid());
  command(msg::OperatingCommandKind::kClearFault);  // frames still lost: refused
  EXPECT_EQ(step(), msg::OperatingStateKind::kFault);
  device->set_frames_lost(false);
  run(2);
  command(msg::OperatingCommandKind::kClearFault);
  EXPECT_TRUE(step_until(msg::OperatingStateKind::kDisabled));
}

TEST_F(HapticLoopTest, ImplausibleEncoderJumpFaults) {
  build();
  enable();
  device::Vec8 offset = device::Vec8::Zero();
  offset[2] = 5.0;  // 5 mm in one cycle = 5 m/s
  device->set_length_offset(offset);
  EXPECT_EQ(step(), msg::OperatingStateKind::kFault);
  EXPECT_EQ(loop->reason(), msg::StateReason::kEncoderJump);
}

TEST_F(HapticLoopTest, DpkNonConvergenceFaults) {
  LoopConfig cfg;
  cfg.estimator.max_cable_speed_mm_s = 1e9;  // isolate the DPK check from the jump check
  build({}, cfg);
  enable();
  device::Vec8 offset = device::Vec8::Zero();
  offset[0] = 40.0;  // lengths no pose can explain
  offset[7] = -40.0;
  device->set_length_offset(offset);
  EXPECT_EQ(step(), msg::OperatingStateKind::kFault);
  EXPECT_EQ(loop->reason(), msg::StateReason::kDpkNotConverged);
  EXPECT_GT(loop->counters().dpk_failures, 0u);
  EXPECT_TRUE((loop->motor_tensions().array() == geometry.t_min()).all());
}

TEST_F(HapticLoopTest, ColdStartOnInconsistentLengthsIsBoundedPerCycleThenFaults) {
  LoopConfig cfg;
  cfg.estimator.cold_iterations_per_cycle = 4;
  cfg.estimator.cold_max_cycles = 25;
  build({}, cfg, false);
  device::Vec8 offset = device::Vec8::Zero();
  offset[0] = 40.0;  // lengths no pose can explain, from the first reading on
  offset[7] = -40.0;
  device->set_length_offset(offset);
  int cycles = 0;
  while (step() != msg::OperatingStateKind::kFault && cycles < 200) {
    ++cycles;
    EXPECT_FALSE(loop->pose_valid());
    EXPECT_LE(loop->estimator().dpk().iterations,
              cfg.estimator.cold_iterations_per_cycle);  // the per-cycle bound
  }
  EXPECT_GE(cycles, 10);  // the budget is spread over cycles, not spent in one
  EXPECT_LE(cycles, cfg.estimator.cold_max_cycles + 5);
  EXPECT_EQ(loop->reason(), msg::StateReason::kDpkNotConverged);
  EXPECT_TRUE((loop->motor_tensions().array() == geometry.t_min()).all());
}

TEST_F(HapticLoopTest, PoseSampleMatchesTheOperatorAndCarriesSeq) {
  device::SimDeviceConfig sim;
  sim.motion = device::SimMotion::kLissajous;
  sim.amplitude << 20, 15, 10, 0.05, 0.05, 0.05, 0.05;
  sim.frequency_hz << 0.5, 0.4, 0.3, 0.2, 0.25, 0.3, 0.35;
  build(sim);
  run(1500);
  msg::PoseGrasp p;
  ASSERT_TRUE(io->pose.read(p));
  EXPECT_EQ(p.header.seq, loop->pose_seq());
  EXPECT_EQ(p.header.seq, loop->counters().poses);
  const Vec7& truth = device->true_pose();
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(p.position[i], truth[i] / 1000.0, 2e-6);
  const Eigen::Quaterniond q(p.orientation[0], p.orientation[1], p.orientation[2],
                             p.orientation[3]);
  EXPECT_NEAR(q.norm(), 1.0, 1e-12);
  const Eigen::AngleAxisd aa(q);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(aa.angle() * aa.axis()[i], truth[3 + i], 1e-4);
  EXPECT_NEAR(p.grasp, truth[6], 1e-4);
  // Velocity against the derivative of the scripted motion (central difference).
  const double t = 1e-9 * static_cast<double>(now - 1001 * kPeriodNs);
  const double h = 1e-4;
  const Vec7 v = (device->scripted_pose(t + h) - device->scripted_pose(t - h)) / (2 * h);
  for (int i = 0; i < 3; ++i)
    EXPECT_NEAR(p.linear_velocity[i], v[i] / 1000.0, 0.1 * std::abs(v[i] / 1000.0) + 1e-3);
  EXPECT_NEAR(p.grasp_rate, v[6], 0.1 * std::abs(v[6]) + 5e-3);
  EXPECT_EQ(p.buttons, device::kButtonPresence);
}

TEST_F(HapticLoopTest, RoundTripFromEchoedSeq) {
  build();
  enable();
  for (int i = 0; i < 100; ++i) {
    send({0.5, 0, 0, 0, 0, 0, 0});  // rx 50 µs after the cycle that published echo_seq
    (void)step();
  }
  const auto& rtt = loop->sources().rtt(0);
  EXPECT_EQ(rtt.count(), 100u);
  EXPECT_EQ(rtt.max(), 50000);  // rx 50 µs after the pose it echoes
  EXPECT_EQ(rtt.min(), 50000);
}

TEST_F(HapticLoopTest, FullCyclesNeverAllocate) {
  device::SimDeviceConfig sim;
  sim.motion = device::SimMotion::kLissajous;
  sim.amplitude << 20, 15, 10, 0.05, 0.05, 0.05, 0.05;
  sim.frequency_hz << 0.5, 0.4, 0.3, 0.2, 0.25, 0.3, 0.35;
  sim.noise_mm = 0.001;
  LoopConfig cfg;
  cfg.sources = {test_source(1), test_source(2)};
  build(sim, cfg);
  enable();
  bool bounds = true;
  std::size_t allocations = 0;
  const std::uint64_t cycles_before = loop->counters().cycles;
  {
    cdhd::test::AllocationTrap trap;
    for (int i = 0; i < 5000; ++i) {
      msg::ForceCommand c = force_command({2.0, 1.0, -1.0, 0.02, 0.01, 0.0, 0.01},
                                          static_cast<std::uint64_t>(i + 1), loop->pose_seq());
      if (i % 97 == 0) c.force[1] = kNaN;  // rejections and their events
      io->send_force(0, c, now);
      if (i % 1000 < 500) io->send_force(1, c, now);  // source 2 comes and goes: fades
      msg::OperatingStateCommand cmd;
      cmd.command =
          i % 1000 == 700 ? msg::OperatingCommandKind::kPause : msg::OperatingCommandKind::kResume;
      if (i % 1000 == 700 || i % 1000 == 800) (void)loop->commands().push(cmd);
      now += kPeriodNs;
      (void)loop->step(now);
      bounds = bounds && device::tensions_in_bounds(loop->motor_tensions(), geometry.t_min(),
                                                    geometry.t_max());
      LoopEvent e;
      while (loop->events().pop(e)) {
      }
    }
    allocations = trap.count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_TRUE(bounds);
  EXPECT_EQ(loop->counters().cycles, cycles_before + 5000u);
  EXPECT_GT(loop->sources().state(0).rejected, 0u);
  EXPECT_EQ(loop->state(), msg::OperatingStateKind::kEnabled);
}

TEST(LoopConfigTest, ValidationNamesTheField) {
  LoopConfig cfg;
  cfg.sources = {test_source(1), test_source(1)};
  try {
    validate(cfg);
    FAIL() << "duplicate id accepted";
  } catch (const common::ConfigError& e) {
    EXPECT_EQ(e.field(), "sources[1].name");
  }
  cfg.sources = {test_source(1)};
  cfg.sources[0].fade_out_s = 0.0;
  try {
    validate(cfg);
    FAIL() << "zero fade accepted";
  } catch (const common::ConfigError& e) {
    EXPECT_EQ(e.field(), "sources[0].fade_out_s");
  }
  cfg.sources[0].fade_out_s = 0.05;
  cfg.rate_hz = 50000;
  EXPECT_THROW(validate(cfg), common::ConfigError);
}

}  // namespace
}  // namespace cdhd::master::test
