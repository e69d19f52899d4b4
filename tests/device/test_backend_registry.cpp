// Device backends by URI: the built-in simulator, its config section, unknown backends,
// registration of another backend.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <string>

#include "cdhd/device/backend_registry.hpp"
#include "cdhd/device/sim_device.hpp"
#include "model_fixtures.hpp"

namespace cdhd::device {
namespace {

Geometry geometry() {
  return testing::load("default.yaml");
}

std::string error_field(const std::string& uri, const std::string& yaml) {
  try {
    (void)make_device(uri, YAML::Load(yaml), geometry());
  } catch (const ConfigError& e) {
    return e.field();
  }
  return "<no error>";
}

TEST(BackendRegistry, UriSplitsAtTheFirstColon) {
  EXPECT_EQ(parse_device_uri("sim").backend, "sim");
  EXPECT_EQ(parse_device_uri("sim").address, "");
  const DeviceUri u = parse_device_uri("can:udp://127.0.0.1:5000");
  EXPECT_EQ(u.backend, "can");
  EXPECT_EQ(u.address, "udp://127.0.0.1:5000");
  EXPECT_EQ(parse_device_uri("can:socketcan:can0").address, "socketcan:can0");
  EXPECT_THROW((void)parse_device_uri(":can0"), ConfigError);
  EXPECT_THROW((void)parse_device_uri(""), ConfigError);
}

TEST(BackendRegistry, SimIsBuiltInAndReadsItsSection) {
  const YAML::Node section = YAML::Load(R"(
motion: lissajous
amplitude: [10, 0, 0, 0, 0, 0, 0]
frequency_hz: [1, 0, 0, 0, 0, 0, 0]
encoder_resolution_mm: 0.01
homing_required: true
homing_time_s: 0.3
homing_timeout_s: 2.0
activate_polls: 5
period_s: 0.0005
presence: false
clutch: true
)");
  const Geometry g = geometry();
  auto dev = make_device("sim", section, g);
  ASSERT_NE(dev, nullptr);
  EXPECT_STREQ(dev->backend_name(), "sim");
  EXPECT_FALSE(dev->configured());
  const DeviceSpec& s = dev->spec();
  EXPECT_TRUE(s.homing_required);
  EXPECT_EQ(s.homing_timeout_ns, 2000000000);
  EXPECT_EQ(s.read_period_ns, 500000);
  EXPECT_DOUBLE_EQ(s.encoder_resolution_mm, 0.01);
  EXPECT_EQ(s.t_max, g.t_max());
  auto* sim = dynamic_cast<SimDevice*>(dev.get());
  ASSERT_NE(sim, nullptr);
  dev->configure();
  EXPECT_FALSE(dev->homed());
  EncoderSample e;
  (void)dev->read(0, e);
  EXPECT_EQ(e.buttons, kButtonClutch);
  EXPECT_EQ(kButtonClutch, common::msg::kButtonClutch);
  (void)dev->read(250000000, e);  // a quarter period: x at centre + amplitude
  EXPECT_NEAR(sim->true_pose()[0], centre_pose(g)[0] + 10.0, 1e-9);
}

TEST(BackendRegistry, SimDefaultsNeedNoSectionAndNoHoming) {
  auto dev = make_device("sim", YAML::Node(), geometry());
  dev->configure();
  EXPECT_FALSE(dev->spec().homing_required);
  EXPECT_TRUE(dev->homed());
}

TEST(BackendRegistry, SimErrorsNameTheField) {
  EXPECT_EQ(error_field("sim", "noise_mm: -1"), "device.sim.noise_mm");
  EXPECT_EQ(error_field("sim", "noise_mm: lots"), "device.sim.noise_mm");
  EXPECT_EQ(error_field("sim", "encoder_resolution_mm: 0"), "device.sim.encoder_resolution_mm");
  EXPECT_EQ(error_field("sim", "bogus: 1"), "device.sim.bogus");
  EXPECT_EQ(error_field("sim", "motion: circle"), "device.sim.motion");
  EXPECT_EQ(error_field("sim", "amplitude: [1, 2]"), "device.sim.amplitude");
  EXPECT_EQ(error_field("sim", "activate_polls: 0"), "device.sim.activate_polls");
  EXPECT_EQ(error_field("sim", "homing_time_s: 3\nhoming_timeout_s: 2"),
            "device.sim.homing_timeout_s");
  EXPECT_EQ(error_field("sim", "inject: [{at_s: 1, fault: fire}]"), "device.sim.inject[0].fault");
  EXPECT_EQ(error_field("sim", "inject: [{fault: drive}]"), "device.sim.inject[0].at_s");
  EXPECT_EQ(error_field("sim", "inject: [{at_s: 1, fault: drive}, {at_s: -1, fault: drive}]"),
            "device.sim.inject[1].at_s");
  EXPECT_EQ(error_field("sim", "[1, 2]"), "device.sim");
  EXPECT_EQ(error_field("sim:extra", ""), "device.backend");
  EXPECT_EQ(error_field("sim", "noise_mm: 0.01"), "<no error>");
}

TEST(BackendRegistry, UnknownBackendListsTheRegisteredOnes) {
  try {
    (void)make_device("canx:socketcan:can0", YAML::Node(), geometry());
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.field(), "device.backend");
    EXPECT_NE(e.reason().find("'canx'"), std::string::npos) << e.reason();
    EXPECT_NE(e.reason().find("sim"), std::string::npos) << e.reason();
  }
}

TEST(BackendRegistry, RegisteredBackendGetsAddressSectionAndField) {
  std::string address, field;
  double gain = 0.0;
  register_backend("fake", [&](const BackendContext& c) -> std::unique_ptr<Device> {
    address = c.address;
    field = c.field;
    gain = c.config["gain"].as<double>();
    return make_sim_device(YAML::Node(), c.geometry, c.field);
  });
  const auto names = registered_backends();
  EXPECT_NE(std::find(names.begin(), names.end(), "fake"), names.end());
  EXPECT_NE(std::find(names.begin(), names.end(), "sim"), names.end());
  EXPECT_THROW(register_backend("fake", [](const BackendContext&) { return nullptr; }),
               std::invalid_argument);
  EXPECT_THROW(register_backend("a:b", [](const BackendContext&) { return nullptr; }),
               std::invalid_argument);
  auto dev = make_device("fake:udp://127.0.0.1:5000", YAML::Load("gain: 2.5"), geometry());
  EXPECT_NE(dev, nullptr);
  EXPECT_EQ(address, "udp://127.0.0.1:5000");
  EXPECT_EQ(field, "device.fake");
  EXPECT_EQ(gain, 2.5);
  EXPECT_TRUE(unregister_backend("fake"));
  EXPECT_FALSE(unregister_backend("fake"));
  EXPECT_THROW((void)make_device("fake", YAML::Node(), geometry()), ConfigError);
}

TEST(BackendRegistry, FactoryReturningNothingIsAnError) {
  register_backend("empty", [](const BackendContext&) { return nullptr; });
  EXPECT_THROW((void)make_device("empty", YAML::Node(), geometry()), ConfigError);
  EXPECT_TRUE(unregister_backend("empty"));
}

}  // namespace
}  // namespace cdhd::device
