// libFuzzer: the sim backend's config section (device/sim_device.hpp, parse_sim_config) on
// arbitrary YAML. Text that is not YAML at all is yaml-cpp's to refuse (YAML::Exception
// before our code runs); a YAML document gives a config with finite, positive timing, or a
// ConfigError; never another exception, a crash or undefined behaviour. An accepted
// config must also construct a SimDevice on the default geometry (make_sim_device).
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdint>
#include <string>

#include "cdhd/common/config_error.hpp"
#include "cdhd/device/geometry.hpp"
#include "cdhd/device/sim_device.hpp"
#include "fuzz_support.hpp"

namespace {
const cdhd::device::Geometry& geometry() {
  static const cdhd::device::Geometry g =
      cdhd::device::load_geometry(std::string(CDHD_SOURCE_DIR) + "/deploy/configs/default.yaml");
  return g;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  YAML::Node node;
  try {
    node = YAML::Load(text);
  } catch (const YAML::Exception&) {
    return 0;  // not YAML: never reaches the loader
  }
  try {
    const cdhd::device::SimDeviceConfig c = cdhd::device::parse_sim_config(node, "device.sim");
    cdhd::fuzz::require(std::isfinite(c.period_s) && c.period_s > 0.0, "period positive");
    cdhd::fuzz::require(c.encoder_resolution_mm > 0.0, "encoder resolution positive");
    for (int k = 0; k < 7; ++k) {
      cdhd::fuzz::require(std::isfinite(c.amplitude[k]) && std::isfinite(c.frequency_hz[k]),
                          "motion finite");
    }
    auto dev = cdhd::device::make_sim_device(node, geometry(), "device.sim");
    cdhd::fuzz::require(dev != nullptr, "an accepted config makes a device");
  } catch (const cdhd::common::ConfigError&) {
    // refused, naming the field
  }
  return 0;
}
