// Simulated device: lengths from IPK with quantisation and seeded noise; rendered wrench from
// the commanded tensions through the statics; command checks; its lifecycle timing; scripted
// faults; config errors. (The Device contract itself: test_sim_device_conformance.cpp.)
#include <gtest/gtest.h>

#include <cmath>

#include "cdhd/device/model.hpp"
#include "cdhd/device/sim_device.hpp"
#include "model_fixtures.hpp"

namespace cdhd::device {
namespace {

Geometry default_geometry() {
  return testing::load("default.yaml");
}

/// Configures and activates `dev` by polling one period at a time; returns the polls it took.
int enable(SimDevice& dev, std::int64_t& now) {
  if (!dev.configured()) dev.configure();
  EXPECT_EQ(dev.request_activate(now), DeviceResult::kOk);
  int polls = 0;
  while (dev.pending().in_progress() && polls < 1000) {
    now += 1000000;
    (void)dev.poll(now);
    ++polls;
  }
  EXPECT_TRUE(dev.enabled());
  return polls;
}

TEST(SimDeviceTest, LengthsAreQuantisedIpkOfTheTruePose) {
  const Geometry g = default_geometry();
  SimDeviceConfig cfg;
  cfg.encoder_resolution_mm = 0.01;
  SimDevice dev(g, cfg);
  dev.configure();
  EncoderSample s;
  ASSERT_EQ(dev.read(1000, s), DeviceResult::kOk);
  ASSERT_TRUE(s.valid);
  IpkResult k;
  ASSERT_EQ(ipk(g, centre_pose(g), k), Status::kOk);
  for (int j = 0; j < 8; ++j) {
    EXPECT_NEAR(s.q[j], k.q[j], 0.005 + 1e-12);
    const double counts = s.q[j] / 0.01;
    EXPECT_NEAR(counts, std::round(counts), 1e-6);
  }
  EXPECT_EQ(s.stamp_ns, 1000);
  EXPECT_EQ(s.buttons, kButtonPresence);
}

TEST(SimDeviceTest, NoiseIsSeeded) {
  const Geometry g = default_geometry();
  SimDeviceConfig cfg;
  cfg.noise_mm = 0.05;
  cfg.seed = 42;
  SimDevice a(g, cfg), b(g, cfg);
  cfg.seed = 43;
  SimDevice c(g, cfg);
  a.configure();
  b.configure();
  c.configure();
  EncoderSample sa, sb, sc;
  double spread = 0.0;
  for (int i = 0; i < 50; ++i) {
    (void)a.read(i, sa);
    (void)b.read(i, sb);
    (void)c.read(i, sc);
    EXPECT_EQ(sa.q, sb.q);
    spread += (sa.q - sc.q).norm();
    EXPECT_LT((sa.q - a.true_lengths()).cwiseAbs().maxCoeff(), 0.05 * 6);
  }
  EXPECT_GT(spread, 0.0);
}

TEST(SimDeviceTest, ScriptedMotionFollowsTheLissajous) {
  const Geometry g = default_geometry();
  SimDeviceConfig cfg;
  cfg.motion = SimMotion::kLissajous;
  cfg.amplitude << 10, 0, 0, 0, 0, 0, 0;
  cfg.frequency_hz << 1.0, 0, 0, 0, 0, 0, 0;
  SimDevice dev(g, cfg);
  dev.configure();
  EncoderSample s;
  (void)dev.read(0, s);
  (void)dev.read(250000000, s);  // a quarter period later
  EXPECT_NEAR(dev.true_pose()[0], centre_pose(g)[0] + 10.0, 1e-9);
  EXPECT_NEAR(dev.true_pose()[1], centre_pose(g)[1], 1e-12);
}

TEST(SimDeviceTest, RenderedWrenchIsTheStaticsOfTheCommandedTensions) {
  // Distribute a wrench with the full 17x18 A^T at the true pose, command only the eight
  // active tensions: the device's reduced map A_p^T must render the same wrench.
  const Geometry g = default_geometry();
  SimDevice dev(g, {});
  std::int64_t now = 0;
  dev.configure();
  EncoderSample s;
  (void)dev.read(now, s);
  enable(dev, now);
  StaticsData d;
  ASSERT_EQ(statics(g, dev.true_pose(), WrenchDefinition::kWholeHand, d), Status::kOk);
  Vec7 f;
  f << 2.0, -1.0, 3.0, 40.0, -20.0, 10.0, 15.0;
  Tensions t;
  ASSERT_EQ(distribute(d.at, d.ns, f, g.t_min(), g.t_max(), t), Status::kOk);
  MotorCommand cmd;
  cmd.tension = t.t.head<8>();
  ASSERT_EQ(dev.write(cmd), DeviceResult::kOk);
  const Vec7 expected = t.scale * f;
  EXPECT_LT((dev.rendered_wrench() - expected).norm(), 1e-6 * (1.0 + expected.norm()));
  EXPECT_EQ(dev.applied_tension(), cmd.tension);
}

TEST(SimDeviceTest, RefusesUncheckedCommands) {
  const Geometry g = default_geometry();
  SimDevice dev(g, {});
  std::int64_t now = 0;
  dev.configure();
  EncoderSample s;
  (void)dev.read(now, s);
  MotorCommand cmd;
  cmd.tension.setConstant(g.t_min());
  EXPECT_EQ(dev.write(cmd), DeviceResult::kNotEnabled);
  enable(dev, now);
  EXPECT_EQ(dev.write(cmd), DeviceResult::kOk);
  cmd.tension[3] = std::nan("");
  EXPECT_EQ(dev.write(cmd), DeviceResult::kRejected);
  cmd.tension[3] = g.t_max() + 1.0;
  EXPECT_EQ(dev.write(cmd), DeviceResult::kRejected);
  cmd.tension[3] = g.t_min() - 0.1;
  EXPECT_EQ(dev.write(cmd), DeviceResult::kRejected);
  EXPECT_EQ(dev.commands_rejected(), 3u);
  EXPECT_TRUE((dev.applied_tension().array() == g.t_min()).all());
  EXPECT_NE(dev.faults() & kFaultCommandRejected, 0u);
}

TEST(SimDeviceTest, ActivationTakesTheConfiguredPolls) {
  const Geometry g = default_geometry();
  for (int polls : {1, 3, 7}) {
    SimDeviceConfig cfg;
    cfg.activate_polls = polls;
    SimDevice dev(g, cfg);
    std::int64_t now = 0;
    EXPECT_EQ(enable(dev, now), polls);
  }
}

TEST(SimDeviceTest, HomingTakesTheConfiguredTime) {
  SimDeviceConfig cfg;
  cfg.homing_required = true;
  cfg.homing_time_s = 0.05;
  SimDevice dev(default_geometry(), cfg);
  dev.configure();
  ASSERT_EQ(dev.request_home(0), DeviceResult::kOk);
  std::int64_t now = 0;
  while (dev.pending().in_progress()) {
    now += 1000000;
    (void)dev.poll(now);
  }
  EXPECT_TRUE(dev.pending().done());
  EXPECT_TRUE(dev.homed());
  EXPECT_EQ(dev.pending().finished_ns, 50000000);
}

TEST(SimDeviceTest, ScriptedFaultsFireAtTheirTime) {
  SimDeviceConfig cfg;
  cfg.inject.push_back({0.010, kFaultNone, 0.003});  // frames lost for 3 ms from 10 ms
  cfg.inject.push_back({0.005, kFaultDrive, 0.0});   // out of order on purpose
  SimDevice dev(default_geometry(), cfg);
  dev.configure();
  EncoderSample s;
  std::uint32_t seen_at_4ms = 0, seen_at_6ms = 0;
  int lost = 0;
  for (int ms = 0; ms <= 20; ++ms) {
    (void)dev.read(ms * 1000000, s);
    if (ms == 4) seen_at_4ms = s.faults;
    if (ms == 6) seen_at_6ms = s.faults;
    lost += (s.faults & kFaultEncoderFrameLost) != 0;
  }
  EXPECT_EQ(seen_at_4ms, kFaultNone);
  EXPECT_EQ(seen_at_6ms, kFaultDrive);
  EXPECT_EQ(lost, 3);  // 10, 11, 12 ms
  EXPECT_TRUE(s.valid);
  EXPECT_EQ(dev.faults(), kFaultDrive);  // latched
}

TEST(SimDeviceTest, ConfigErrorsNameTheField) {
  const Geometry g = default_geometry();
  SimDeviceConfig cfg;
  cfg.encoder_resolution_mm = 0.0;
  try {
    SimDevice dev(g, cfg);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.field(), "sim.encoder_resolution_mm");
  }
  cfg = {};
  cfg.motion = SimMotion::kLissajous;
  cfg.amplitude << 0, 0, 0, 0, 0, 0, 3.0;  // ρ swings far beyond where the platform closes
  cfg.frequency_hz.setConstant(0.3);
  EXPECT_THROW(SimDevice(g, cfg), ConfigError);
}

}  // namespace
}  // namespace cdhd::device
