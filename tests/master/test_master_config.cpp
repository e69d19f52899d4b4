// Master YAML config: the shipped file loads; bad input names the field.
#include <gtest/gtest.h>

#include <numbers>
#include <string>

#include "cdhd/device/sim_device.hpp"
#include "cdhd/master/config.hpp"

namespace cdhd::master {
namespace {

/// The field a config error names when loading `yaml` and building its device, or "<accepted>".
std::string field_of(const std::string& yaml) {
  try {
    const MasterConfig c = parse_master_config(yaml);
    (void)make_device(c, load_master_geometry(c));
  } catch (const common::ConfigError& e) {
    return e.field();
  }
  return "<accepted>";
}

TEST(MasterConfigTest, ShippedConfigLoadsAndBuildsTheSimulatedDevice) {
  const MasterConfig c = load_master_config(shipped_master_config());
  EXPECT_EQ(c.loop.rate_hz, 1000.0);
  ASSERT_EQ(c.loop.sources.size(), 2u);
  EXPECT_EQ(c.loop.sources[0].name, "echo");
  EXPECT_EQ(c.loop.sources[0].id, 1u);
  EXPECT_EQ(c.device_backend, "sim");
  ASSERT_EQ(c.backend_sections.count("sim"), 1u);
  const device::SimDeviceConfig sim = device::parse_sim_config(c.backend_sections.at("sim"));
  EXPECT_EQ(sim.motion, device::SimMotion::kLissajous);
  EXPECT_NEAR(sim.amplitude[3], 3.0 * std::numbers::pi / 180.0, 1e-12);  // degrees in YAML
  const device::Geometry g = load_master_geometry(c);
  const auto dev = make_device(c, g);
  EXPECT_STREQ(dev->backend_name(), "sim");
}

TEST(MasterConfigTest, ErrorsNameTheField) {
  EXPECT_EQ(field_of("loop: {rat_hz: 1000}"), "loop.rat_hz");
  EXPECT_EQ(field_of("loop: {rate_hz: fast}"), "loop.rate_hz");
  EXPECT_EQ(field_of("loop: {rate_hz: 20}"), "loop.rate_hz");
  EXPECT_EQ(field_of("device: {sim: {motion: spiral}}"), "device.sim.motion");
  EXPECT_EQ(field_of("device: {sim: {amplitude: [1, 2]}}"), "device.sim.amplitude");
  EXPECT_EQ(field_of("sources: [{id: 3}]"), "sources[0].name");
  EXPECT_EQ(field_of("sources: [{name: a, id: 3, fade_in_s: -1}]"), "sources[0].fade_in_s");
  EXPECT_EQ(field_of("sources: [{name: a, id: 3}, {name: b, id: 3}]"), "sources[1].id");
  EXPECT_EQ(field_of("realtime: {priority: 120}"), "realtime.priority");
  EXPECT_EQ(field_of("realtime: {spin_us: 900}"), "realtime.spin_us");
  EXPECT_EQ(field_of("realtime: {spin_us: 50}"), "<accepted>");
  EXPECT_EQ(field_of("colour: blue"), "colour");
  EXPECT_EQ(field_of("device: {backend: sim, simm: {}}"), "device.simm");
  EXPECT_EQ(field_of("loop: {rate_hz: 4000}"), "<accepted>");
  MasterConfig c;
  c.device_backend = "nosuch";
  EXPECT_THROW((void)make_device(c, device::load_geometry(device::shipped_config("default.yaml"))),
               common::ConfigError);
}

}  // namespace
}  // namespace cdhd::master
