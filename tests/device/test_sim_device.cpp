// Simulated device: lengths from IPK with quantisation and seeded noise; rendered wrench from
// the commanded tensions through the statics; command checks; its lifecycle timing; scripted
// faults; config errors. (The Device contract itself: test_sim_device_conformance.cpp.)
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <numbers>
#include <string>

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

struct SimError {
  std::string field, reason;
};

/// The error of parsing `yaml` as the device.sim section, or {"<accepted>"}.
SimError sim_error(const std::string& yaml) {
  try {
    (void)parse_sim_config(YAML::Load(yaml));
  } catch (const ConfigError& e) {
    return {e.field(), e.reason()};
  }
  return {"<accepted>", ""};
}

bool has(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

TEST(SimDeviceConfigTest, ReadsEveryKeyInFileUnits) {
  const SimDeviceConfig c = parse_sim_config(YAML::Load(R"(
motion: lissajous
centre: [1, 2, 3, 10, 20, 30, 25]
amplitude: [20, 15, 10, 3, 3, 3, 3]
frequency_hz: [0.5, 0.4, 0.3, 0.2, 0.25, 0.3, 0.35]
phase_deg: [0, 90, 180, -90, 0, 0, 45]
presence: false
clutch: true
encoder_resolution_mm: 0.002
noise_mm: 0.0005
seed: 7
period_s: 0.002
max_tension_rate_n_s: 1000
homing_required: true
homing_time_s: 0.5
activate_polls: 4
deactivate_polls: 2
clear_faults_polls: 3
activate_timeout_s: 0.1
deactivate_timeout_s: 0.2
homing_timeout_s: 2
clear_faults_timeout_s: 0.3
inject:
  - {at_s: 1, fault: drive}
  - {at_s: 2, fault: frame_lost, duration_s: 0.01}
  - {at_s: 3, fault: frame_lost}
)"));
  constexpr double kDeg = std::numbers::pi / 180.0;
  EXPECT_EQ(c.motion, SimMotion::kLissajous);
  EXPECT_FALSE(c.centre_from_geometry);
  EXPECT_DOUBLE_EQ(c.centre[2], 3.0);
  EXPECT_NEAR(c.centre[6], 25 * kDeg, 1e-12);
  EXPECT_NEAR(c.amplitude[3], 3 * kDeg, 1e-12);
  EXPECT_DOUBLE_EQ(c.frequency_hz[6], 0.35);
  EXPECT_NEAR(c.phase[1], 90 * kDeg, 1e-12);
  EXPECT_NEAR(c.phase[3], -90 * kDeg, 1e-12);
  EXPECT_EQ(c.buttons, kButtonClutch);
  EXPECT_DOUBLE_EQ(c.encoder_resolution_mm, 0.002);
  EXPECT_EQ(c.seed, 7u);
  EXPECT_DOUBLE_EQ(c.period_s, 0.002);
  EXPECT_TRUE(c.homing_required);
  EXPECT_EQ(c.activate_polls, 4);
  EXPECT_EQ(c.clear_faults_polls, 3);
  EXPECT_DOUBLE_EQ(c.homing_timeout_s, 2.0);
  ASSERT_EQ(c.inject.size(), 3u);
  EXPECT_EQ(c.inject[0].faults, kFaultDrive);
  EXPECT_DOUBLE_EQ(c.inject[1].frames_lost_s, 0.01);
  EXPECT_DOUBLE_EQ(c.inject[2].frames_lost_s, 0.001);  // the default loss
  // A null section and an empty mapping are the defaults; centre then comes from the geometry.
  EXPECT_TRUE(parse_sim_config(YAML::Node()).centre_from_geometry);
  EXPECT_TRUE(parse_sim_config(YAML::Load("{}")).centre_from_geometry);
  EXPECT_EQ(parse_sim_config(YAML::Load("{}")).motion, SimMotion::kHold);
}

TEST(SimDeviceConfigTest, EveryNumberHasARangeAndErrorsNameTheFullPath) {
  SimError e = sim_error("noise_mm: 11");
  EXPECT_EQ(e.field, "device.sim.noise_mm");
  EXPECT_EQ(e.reason, "must be in [0, 10] mm, not 11");
  e = sim_error("noise_mm: .nan");
  EXPECT_EQ(e.field, "device.sim.noise_mm");
  EXPECT_TRUE(has(e.reason, "finite")) << e.reason;
  e = sim_error("amplitude: [1, 2, 3, 4, 5, 6, 91]");
  EXPECT_EQ(e.field, "device.sim.amplitude[6]");
  EXPECT_TRUE(has(e.reason, "[0, 90] deg")) << e.reason;
  e = sim_error("centre: [0, 0, 0, 0, 0, 0, 1e300]");
  EXPECT_EQ(e.field, "device.sim.centre[6]");
  e = sim_error("frequency_hz: [0, 0, 0, 0, 0, 0, 101]");
  EXPECT_EQ(e.field, "device.sim.frequency_hz[6]");
  e = sim_error("period_s: 0");
  EXPECT_EQ(e.field, "device.sim.period_s");
  e = sim_error("activate_polls: 2.5");
  EXPECT_EQ(e.field, "device.sim.activate_polls");
  EXPECT_TRUE(has(e.reason, "integer")) << e.reason;
  e = sim_error("seed: -1");
  EXPECT_EQ(e.field, "device.sim.seed");
  e = sim_error("inject: [{at_s: 1, fault: drive}, {at_s: 1e9, fault: drive}]");
  EXPECT_EQ(e.field, "device.sim.inject[1].at_s");
  e = sim_error("inject: [{at_s: 1, fault: drive, duration_s: 1}]");
  EXPECT_EQ(e.field, "device.sim.inject[0].duration_s");
  EXPECT_EQ(e.reason, "only for fault: frame_lost");
  e = sim_error("inject: [{at_s: 1, fault: frame_lost, duration_s: 61}]");
  EXPECT_EQ(e.field, "device.sim.inject[0].duration_s");
  e = sim_error("motion: lisajous");
  EXPECT_EQ(e.field, "device.sim.motion");
  EXPECT_TRUE(has(e.reason, "did you mean 'lissajous'")) << e.reason;
  e = sim_error("noise_mm: 0.1\nnoise_mm: 0.2\n");
  EXPECT_EQ(e.field, "device.sim.noise_mm");
  EXPECT_TRUE(has(e.reason, "duplicate key")) << e.reason;
  e = sim_error("nois_mm: 0.1");
  EXPECT_EQ(e.field, "device.sim.nois_mm");
  EXPECT_TRUE(has(e.reason, "did you mean 'noise_mm'")) << e.reason;
  e = sim_error("presence: yes");
  EXPECT_EQ(e.field, "device.sim.presence");
  EXPECT_EQ(sim_error("noise_mm: 10").field, "<accepted>");
  // Another prefix names the fields under it.
  try {
    (void)parse_sim_config(YAML::Load("noise_mm: -1"), "rig.sim");
    FAIL();
  } catch (const ConfigError& err) {
    EXPECT_EQ(err.field(), "rig.sim.noise_mm");
  }
}

TEST(SimDeviceConfigTest, KeysTableListsEveryKeyWithItsRange) {
  const std::string t = sim_config_keys();
  for (const char* key : {"motion",
                          "centre",
                          "amplitude",
                          "frequency_hz",
                          "phase_deg",
                          "presence",
                          "clutch",
                          "encoder_resolution_mm",
                          "noise_mm",
                          "seed",
                          "period_s",
                          "max_tension_rate_n_s",
                          "homing_required",
                          "homing_time_s",
                          "activate_polls",
                          "deactivate_polls",
                          "clear_faults_polls",
                          "activate_timeout_s",
                          "deactivate_timeout_s",
                          "homing_timeout_s",
                          "clear_faults_timeout_s",
                          "inject",
                          "inject[].at_s",
                          "inject[].fault",
                          "inject[].duration_s"}) {
    EXPECT_TRUE(has(t, "| device.sim." + std::string(key) + " ")) << key << "\n" << t;
  }
  EXPECT_TRUE(has(t, "| [0, 10] ")) << t;
}

TEST(SimDeviceConfigTest, DocsListTheKeysAsTheParserStatesThem) {
  std::ifstream in(std::string(CDHD_SOURCE_DIR) + "/docs/config.md");
  const std::string doc{std::istreambuf_iterator<char>(in), {}};
  const std::string begin = "<!-- sim keys: begin -->\n", end = "<!-- sim keys: end -->";
  const auto b = doc.find(begin), e = doc.find(end);
  if (b == std::string::npos || e == std::string::npos) {
    GTEST_SKIP() << "docs/config.md has no sim keys table yet: paste device::sim_config_keys() "
                    "between '<!-- sim keys: begin -->' and '<!-- sim keys: end -->'";
  }
  EXPECT_EQ(doc.substr(b + begin.size(), e - b - begin.size()), sim_config_keys())
      << "paste device::sim_config_keys() into docs/config.md";
}

}  // namespace
}  // namespace cdhd::device
