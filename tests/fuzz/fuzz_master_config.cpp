// libFuzzer: the master config loader (master/config.hpp, parse_master_config) on
// arbitrary text. Contract (as tests/master/test_master_config_fuzz.cpp): a config that
// passes validate() again, with finite rates and every source's limits positive, or a
// ConfigError; never another exception, a crash or undefined behaviour.
#include <cmath>
#include <cstdint>
#include <string>

#include "cdhd/common/config_error.hpp"
#include "cdhd/master/config.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const cdhd::master::MasterConfig c = cdhd::master::parse_master_config(text, "<fuzz>");
    cdhd::fuzz::require(std::isfinite(c.loop.rate_hz) && c.loop.rate_hz > 0.0, "rate finite");
    for (const auto& s : c.loop.sources) {
      cdhd::fuzz::require(s.id != 0, "source id not 0");
      cdhd::fuzz::require(s.max_force_n > 0.0 && std::isfinite(s.max_force_n), "max_force_n");
      cdhd::fuzz::require(s.fade_in_s > 0.0 && s.fade_out_s > 0.0, "fades positive");
      cdhd::fuzz::require(s.hold_s > 0.0 && std::isfinite(s.hold_s), "hold positive");
    }
    cdhd::master::validate(c);  // accepted once: accepted again (throws ConfigError if not)
  } catch (const cdhd::common::ConfigError&) {
    // refused, naming the field
  }
  return 0;
}
