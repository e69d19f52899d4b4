// Fuzz-style check of the master config loader: the shipped deploy/master/master.yaml is
// mutated several hundred times (deterministically): a key deleted, duplicated or misspelt,
// a value replaced by nan/inf/1e300/-1/a text/a list or by each stated bound and just beyond,
// the text truncated or a byte changed. Each mutant goes through the whole loading path
// (parse_master_config, the geometry, make_device with the sim section) and must either
// give a config whose every value lies inside its stated range (master_config_keys(),
// deploy/master/master.yaml) -- in particular no fade shorter and no stale age below its
// minimum -- or be refused with a ConfigError; never another exception, and never a silent
// acceptance of a value outside its range, a duplicate or a misspelt key.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <numbers>
#include <random>
#include <regex>
#include <string>
#include <vector>

#include "cdhd/device/sim_device.hpp"
#include "cdhd/master/config.hpp"
#include "yaml_text_mutation.hpp"

namespace cdhd::master {
namespace {

using cdhd::test::in;
using cdhd::test::is_key_line;
using cdhd::test::joined;
using cdhd::test::lines_of;
using cdhd::test::numbers_in;
using cdhd::test::read_file;
using cdhd::test::scalar_values_in;

constexpr double kDeg = std::numbers::pi / 180.0;

/// The stated ranges, written out again independently of the schema; "" if every value is
/// inside, else the first key out of range.
std::string first_out_of_range(const MasterConfig& c) {
  const LoopConfig& l = c.loop;
  if (!in(l.rate_hz, 100, 4000)) return "loop.rate_hz";
  const double period = 1.0 / l.rate_hz;
  if (!in(l.status_rate_hz, 1, l.rate_hz)) return "loop.status_rate_hz";
  if (!in(l.fault_hold_s, 0, 60)) return "loop.fault_hold_s";
  if (!in(l.estimator.max_cable_speed_mm_s, 1, 10000)) return "loop.max_cable_speed_mm_s";
  if (!in(l.estimator.max_dpk_residual_mm, 0.001, 5)) return "loop.max_dpk_residual_mm";
  if (!in(l.estimator.velocity_cutoff_hz, 1, std::min(1000.0, l.rate_hz / 2)))
    return "loop.velocity_cutoff_hz";
  if (l.estimator.dpk.max_iterations < 1 || l.estimator.dpk.max_iterations > 50)
    return "loop.dpk_max_iterations";
  if (l.estimator.cold_iterations_per_cycle < 1 || l.estimator.cold_iterations_per_cycle > 20)
    return "loop.cold_iterations_per_cycle";
  if (l.estimator.cold_max_cycles < 1 || l.estimator.cold_max_cycles > 10000)
    return "loop.cold_max_cycles";
  if (c.realtime.priority < 0 || c.realtime.priority > 99) return "realtime.priority";
  if (c.realtime.cpu < -1 || c.realtime.cpu > 1023) return "realtime.cpu";
  if (c.realtime.spin_us < 0 || c.realtime.spin_us > 500) return "realtime.spin_us";
  if (c.dds.device_name.empty() || c.dds.device_name.size() > 64) return "dds.device_name";
  if (c.dds.stream_qos != "spec" && c.dds.stream_qos != "light") return "dds.stream_qos";
  if (c.device_backend.empty() || c.geometry.empty()) return "device";
  if (l.sources.size() > 8) return "sources";
  for (const SourceConfig& s : l.sources) {
    if (s.name.empty() || s.name.size() > 64) return "sources[].name";
    if (s.id < 1) return "sources[].id";
    if (!in(s.gain, 0, 10)) return "sources[].gain";
    if (!in(s.max_force_n, 0.1, 100)) return "sources[].max_force_n";
    if (!in(s.max_moment_nm, 0.01, 5)) return "sources[].max_moment_nm";
    if (!in(s.max_grasp_nm, 0.01, 1)) return "sources[].max_grasp_nm";
    if (!in(s.reject_force_n, 0.1, 100)) return "sources[].reject_force_n";
    if (!in(s.reject_moment_nm, 0.01, 5)) return "sources[].reject_moment_nm";
    if (!in(s.reject_grasp_nm, 0.01, 1)) return "sources[].reject_grasp_nm";
    // Fades never step: at least 10 ms and 4 loop periods; stale after 2 periods at least.
    if (!in(s.fade_out_s, std::max(0.01, 4 * period), 10)) return "sources[].fade_out_s";
    if (!in(s.fade_in_s, std::max(0.01, 4 * period), 10)) return "sources[].fade_in_s";
    if (!in(s.hold_s, std::max(0.0005, 2 * period), 1)) return "sources[].hold_s";
    if (!in(s.max_pose_age_s, 0.001, 1)) return "sources[].max_pose_age_s";
    if (!in(s.max_stamp_skew_s, 0.001, 3600)) return "sources[].max_stamp_skew_s";
  }
  if (const auto it = c.backend_sections.find("sim"); it != c.backend_sections.end()) {
    const device::SimDeviceConfig sim = device::parse_sim_config(it->second);
    if (!in(sim.encoder_resolution_mm, 1e-6, 1)) return "device.sim.encoder_resolution_mm";
    if (!in(sim.noise_mm, 0, 10)) return "device.sim.noise_mm";
    if (!in(sim.period_s, 1e-4, 0.1)) return "device.sim.period_s";
    for (int i = 0; i < 7; ++i) {
      const double hi = i < 3 ? 1000 : i < 6 ? 180 * kDeg : 90 * kDeg;
      if (!in(sim.amplitude[i], 0, hi * (1 + 1e-12))) return "device.sim.amplitude";
      if (!in(sim.frequency_hz[i], 0, 100)) return "device.sim.frequency_hz";
    }
  }
  return "";
}

enum Kind {
  kDeleteLine,
  kDuplicateKey,
  kReplaceNumber,
  kReplaceScalar,
  kMisspellKey,
  kTruncate,
  kByte,
  kKinds
};
const char* const kKindNames[kKinds] = {"delete a line",    "duplicate a key", "replace a number",
                                        "replace a scalar", "misspell a key",  "truncate",
                                        "change a byte"};

// Non-finite, absurd, wrong types, and each stated bound and just beyond it.
const std::vector<std::string> kValues{
    ".nan",   ".inf",   "-.inf",  "1e300", "-1e300", "-1",    "0",          "1e-300",     "abc",
    "\"5\"",  "[1, 2]", "{a: 1}", "~",     "0x10",   "1e999", "true",       "[]",         "",
    "100",    "99",     "4000",   "4001",  "60",     "61",    "10000",      "10001",      "0.001",
    "0.0009", "5",      "5.01",   "50",    "51",     "0.01",  "0.009",      "0.0005",     "0.0004",
    "1",      "0.5",    "0.1",    "0.09",  "10",     "10.5",  "100.5",      "101",        "-2",
    "1023",   "1024",   "500",    "501",   "2.5",    "0.002", "4294967295", "4294967296", "1e-6",
    "1000",   "1001",   "180",    "181",   "90",     "91",    "spec",       "paper",      "sim"};

struct Mutant {
  Kind kind;
  std::string text;
};

Mutant mutate(const std::string& text, std::mt19937& rng) {
  auto pick = [&](std::size_t n) {
    return std::uniform_int_distribution<std::size_t>(0, n - 1)(rng);
  };
  const auto lines = lines_of(text);
  std::vector<std::size_t> key_lines;
  for (std::size_t i = 0; i < lines.size(); ++i)
    if (is_key_line(lines[i])) key_lines.push_back(i);
  const Kind kind = static_cast<Kind>(pick(kKinds));
  switch (kind) {
    case kDeleteLine: {
      auto l = lines;
      l.erase(l.begin() + static_cast<std::ptrdiff_t>(key_lines[pick(key_lines.size())]));
      return {kind, joined(l)};
    }
    case kDuplicateKey: {
      auto l = lines;
      const std::size_t i = key_lines[pick(key_lines.size())];
      l.insert(l.begin() + static_cast<std::ptrdiff_t>(i + 1), lines[i]);
      return {kind, joined(l)};
    }
    case kReplaceNumber:
    case kReplaceScalar: {
      const auto spots = kind == kReplaceNumber ? numbers_in(text) : scalar_values_in(text);
      const auto [pos, len] = spots[pick(spots.size())];
      std::string value = kValues[pick(kValues.size())];
      if (pick(4) == 0) value = std::to_string(std::uniform_real_distribution<>(-20, 20000)(rng));
      std::string t = text;
      t.replace(pos, len, value);
      return {kind, t};
    }
    case kMisspellKey: {
      auto l = lines;
      std::string& line = l[key_lines[pick(key_lines.size())]];
      const std::size_t start = line.find_first_not_of(' ');
      line.insert(start + 1, "x");  // "sim:" -> "sxim:"
      return {kind, joined(l)};
    }
    case kTruncate:
      return {kind, text.substr(0, pick(text.size()))};
    case kByte:
    default: {
      static const std::string kBytes = ":{}[],-#&*!|>'\"%@` \n\t.0~?";
      std::string t = text;
      t[pick(t.size())] = kBytes[pick(kBytes.size())];
      return {kByte, t};
    }
  }
}

/// Every number and every scalar value replaced by every value of kValues, one at a time.
std::vector<Mutant> every_replacement(const std::string& text) {
  std::vector<Mutant> out;
  for (const Kind kind : {kReplaceNumber, kReplaceScalar}) {
    for (const auto& [pos, len] :
         kind == kReplaceNumber ? numbers_in(text) : scalar_values_in(text)) {
      for (const auto& v : kValues) {
        std::string t = text;
        t.replace(pos, len, v);
        out.push_back({kind, t});
      }
    }
  }
  return out;
}

/// The whole loading path of cdhd-master: config, geometry, device with its section.
MasterConfig load(const std::string& text) {
  MasterConfig c = parse_master_config(text, "master.yaml");
  const device::Geometry g = load_master_geometry(c);
  (void)make_device(c, g);
  return c;
}

}  // namespace

TEST(MasterConfigFuzz, MutatedShippedConfigLoadsInRangeOrIsRefusedWithConfigError) {
  constexpr int kRandomMutants = 800;
  const std::string original = read_file(shipped_master_config());
  ASSERT_FALSE(original.empty());
  ASSERT_NO_THROW((void)load(original));
  ASSERT_EQ(first_out_of_range(load(original)), "");
  std::mt19937 rng(2024);
  std::vector<Mutant> all;
  for (int i = 0; i < kRandomMutants; ++i) all.push_back(mutate(original, rng));
  for (auto& m : every_replacement(original)) all.push_back(std::move(m));

  std::array<int, kKinds> loaded{}, refused{};
  int out_of_range = 0, other_exception = 0, duplicates_accepted = 0, misspelt_accepted = 0;
  for (std::size_t i = 0; i < all.size(); ++i) {
    const Mutant& m = all[i];
    const std::string where =
        "mutant " + std::to_string(i) + " (" + kKindNames[m.kind] + "):\n" + m.text;
    if (std::getenv("CDHD_FUZZ_TRACE")) std::cerr << "=== " << where << std::endl;
    try {
      const MasterConfig c = load(m.text);
      ++loaded[m.kind];
      const std::string bad = first_out_of_range(c);
      if (!bad.empty()) {
        ++out_of_range;
        ADD_FAILURE() << bad << " accepted outside its range in " << where;
      }
      if (m.kind == kDuplicateKey) {
        ++duplicates_accepted;
        ADD_FAILURE() << "duplicate key accepted in " << where;
      }
      if (m.kind == kMisspellKey) {
        ++misspelt_accepted;
        ADD_FAILURE() << "misspelt key accepted in " << where;
      }
    } catch (const common::ConfigError& e) {
      ++refused[m.kind];
      EXPECT_FALSE(e.field().empty()) << where;
      EXPECT_FALSE(e.reason().empty()) << where;
      EXPECT_EQ(std::string(e.what()).find("yaml-cpp"), std::string::npos) << e.what();
      if (m.kind == kDuplicateKey) {
        EXPECT_NE(e.reason().find("duplicate key"), std::string::npos) << e.what() << where;
      }
    } catch (const std::exception& e) {
      ++other_exception;
      ADD_FAILURE() << "not a ConfigError: " << e.what() << " in " << where;
    }
  }
  int total_loaded = 0, total_refused = 0;
  for (int k = 0; k < kKinds; ++k) {
    std::cout << kKindNames[k] << ": " << loaded[k] << " loaded, " << refused[k] << " refused\n";
    total_loaded += loaded[k];
    total_refused += refused[k];
  }
  EXPECT_EQ(total_loaded + total_refused + other_exception, static_cast<int>(all.size()));
  EXPECT_EQ(out_of_range, 0);
  EXPECT_EQ(other_exception, 0);
  EXPECT_EQ(duplicates_accepted, 0);
  EXPECT_EQ(misspelt_accepted, 0);
  // Both outcomes are exercised, and every kind of mutation was tried.
  EXPECT_GT(total_loaded, 300);
  EXPECT_GT(total_refused, 1000);
  for (int k = 0; k < kKinds; ++k) EXPECT_GT(loaded[k] + refused[k], 50) << kKindNames[k];
  EXPECT_GT(refused[kReplaceNumber], 1000);
  EXPECT_GT(loaded[kReplaceNumber], 200);
}

TEST(MasterConfigFuzz, EveryStatedBoundIsInclusiveAndJustBeyondIsRefused) {
  // One key at a time on the shipped file: the bound loads, just beyond it is refused.
  struct Case {
    std::string key, in_range, beyond;
  };
  const std::string original = read_file(shipped_master_config());
  const std::vector<Case> cases{
      {"  rate_hz: 1000", "  rate_hz: 4000", "  rate_hz: 4000.5"},
      {"  rate_hz: 1000", "  rate_hz: 100", "  rate_hz: 99.9"},
      {"  fault_hold_s: 2.0", "  fault_hold_s: 60", "  fault_hold_s: 60.01"},
      {"  max_cable_speed_mm_s: 2000", "  max_cable_speed_mm_s: 10000",
       "  max_cable_speed_mm_s: 10000.1"},
      {"  max_dpk_residual_mm: 0.5", "  max_dpk_residual_mm: 5", "  max_dpk_residual_mm: 5.001"},
      {"  dpk_max_iterations: 8", "  dpk_max_iterations: 50", "  dpk_max_iterations: 51"},
      {"  dpk_max_iterations: 8", "  dpk_max_iterations: 1", "  dpk_max_iterations: 0"},
      {"  cold_iterations_per_cycle: 6", "  cold_iterations_per_cycle: 20",
       "  cold_iterations_per_cycle: 21"},
      {"  cold_max_cycles: 100", "  cold_max_cycles: 1", "  cold_max_cycles: 0"},
      {"    fade_out_s: 0.05", "    fade_out_s: 0.01", "    fade_out_s: 0.0099"},
      {"    fade_in_s: 0.5", "    fade_in_s: 10", "    fade_in_s: 10.01"},
      {"    hold_s: 0.05", "    hold_s: 0.002", "    hold_s: 0.0019"},
      {"    hold_s: 0.05", "    hold_s: 1", "    hold_s: 1.01"},
      {"    reject_force_n: 100.0", "    reject_force_n: 100", "    reject_force_n: 100.1"},
      {"    reject_grasp_nm: 1.0", "    reject_grasp_nm: 1", "    reject_grasp_nm: 1.01"},
      {"    noise_mm: 0.0005", "    noise_mm: 10", "    noise_mm: 10.1"},
  };
  for (const Case& c : cases) {
    const std::size_t at = original.find(c.key);
    ASSERT_NE(at, std::string::npos) << c.key;
    std::string ok = original, bad = original;
    ok.replace(at, c.key.size(), c.in_range);
    bad.replace(at, c.key.size(), c.beyond);
    EXPECT_NO_THROW((void)load(ok)) << c.in_range;
    EXPECT_THROW((void)load(bad), common::ConfigError) << c.beyond;
  }
}

}  // namespace cdhd::master
