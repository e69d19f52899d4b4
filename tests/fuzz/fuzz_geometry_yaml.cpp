// libFuzzer: the device geometry loader (device/geometry.hpp, parse_geometry) on arbitrary
// text. Contract (as tests/device's config tests): a Geometry whose every value is finite,
// or a ConfigError; never another exception, a crash or undefined behaviour.
#include <cmath>
#include <cstdint>
#include <string>

#include "cdhd/common/config_error.hpp"
#include "cdhd/device/geometry.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const cdhd::device::Geometry g = cdhd::device::parse_geometry(text, "<fuzz>");
    cdhd::fuzz::require(std::isfinite(g.t_min()) && std::isfinite(g.t_max()),
                        "tension limits finite");
    cdhd::fuzz::require(g.t_min() > 0.0 && g.t_min() < g.t_max(), "0 < t_min < t_max");
    for (int j = 0; j < 8; ++j) {
      for (int k = 0; k < 3; ++k) {
        cdhd::fuzz::require(std::isfinite(g.anchor(j)[k]), "anchors finite");
      }
    }
    cdhd::fuzz::require(std::isfinite(g.h()) && std::isfinite(g.gz()) && g.m() > 0.0,
                        "derived constants finite");
    for (const double l : g.passive_lengths()) {
      cdhd::fuzz::require(std::isfinite(l), "passive lengths finite");
    }
  } catch (const cdhd::common::ConfigError&) {
    // refused, naming the field: the expected outcome for most inputs
  }
  return 0;
}
