// Fuzz-style check of the device config loader: every shipped config is mutated several
// hundred times (deterministically): a key deleted, duplicated or misspelt, a value replaced
// by nan/inf/1e300/-1/a text/a list, the text truncated or a byte changed. Each mutant must
// either load into a Geometry whose values all lie inside their stated ranges
// (docs/config.md), or be refused with a ConfigError; never another exception or a silent
// acceptance of a value outside its range.
#include <gtest/gtest.h>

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

#include "cdhd/device/geometry.hpp"
#include "yaml_text_mutation.hpp"

using namespace cdhd::device;

namespace {

using cdhd::test::in;
using cdhd::test::is_key_line;
using cdhd::test::joined;
using cdhd::test::lines_of;
using cdhd::test::numbers_in;
using cdhd::test::read_file;

constexpr double kDeg = std::numbers::pi / 180.0;
const std::vector<std::string> kConfigs{"best_design.yaml",      "best_handle300.yaml",
                                        "best_robust_m002.yaml", "d16x10.yaml",
                                        "default.yaml",          "table1.yaml"};

bool in(const Vec3& v, double lo, double hi) {
  return in(v.x(), lo, hi) && in(v.y(), lo, hi) && in(v.z(), lo, hi);
}

/// The documented ranges (docs/config.md); "" if every value is inside, else the first key out.
std::string first_out_of_range(const GeometrySpec& s) {
  constexpr double kCoord = 5000;
  if (!in(s.frame.min, -kCoord, kCoord)) return "frame.min";
  if (!in(s.frame.max, -kCoord, kCoord)) return "frame.max";
  for (int j = 0; j < 8; ++j)
    if (!in(s.anchors[j], -kCoord, kCoord)) return "anchors.Q" + std::to_string(j + 1);
  for (double l :
       {s.passive.l9, s.passive.l11, s.passive.l13, s.passive.l14, s.passive.l16, s.passive.l17})
    if (!in(l, 1, 1000)) return "passive";
  if (!in(s.finger_radius, 1, 500)) return "finger_radius";
  if (!in(s.t_min, 0.01, 100)) return "tension.min";
  if (!in(s.t_max, 0.1, 500)) return "tension.max";
  if (!in(s.rho_min / kDeg, 1 - 1e-9, 89 + 1e-9) || !in(s.rho_max / kDeg, 1 - 1e-9, 89 + 1e-9))
    return "rho_range_deg";
  if (!in(s.centre, -kCoord, kCoord)) return "centre";
  if (s.name.empty() || s.name.size() > 64) return "name";
  return "";
}

enum Kind {
  kDeleteLine,
  kDuplicateKey,
  kDuplicateFlowKey,
  kReplaceValue,
  kMisspellKey,
  kTruncate,
  kByte,
  kKinds
};
const char* const kKindNames[kKinds] = {
    "delete a line",  "duplicate a key", "duplicate a flow key", "replace a value",
    "misspell a key", "truncate",        "change a byte"};

// Replacement values: non-finite, absurd, wrong types, and each stated bound and just beyond.
const std::vector<std::string> kValues{
    ".nan",  ".inf",   "-.inf",  "1e300", "-1e300", "-1",    "0",    "1e-300", "abc",
    "\"5\"", "[1, 2]", "{a: 1}", "~",     "0x10",   "1e999", "true", "[]",     "",
    "5000",  "5001",   "-5000",  "-5001", "5000.5", "1000",  "1001", "1000.5", "500",
    "501",   "500.5",  "89",     "90",    "89.5",   "1",     "0.99", "0.5",    "0.01",
    "0.009", "100",    "100.5",  "101",   "0.1",    "0.09",  "350",  "-350",   "20"};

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
      // A copy of a section header ("anchors:") leaves the first copy empty: still a duplicate.
      l.insert(l.begin() + static_cast<std::ptrdiff_t>(i + 1), lines[i]);
      return {kind, joined(l)};
    }
    case kDuplicateFlowKey: {
      // "{l9: 1, l11: 2}" -> "{l9: 1, l9: 1, l11: 2}"
      std::vector<std::size_t> braces;
      for (std::size_t p = text.find('{'); p != std::string::npos; p = text.find('{', p + 1))
        braces.push_back(p);
      const std::size_t b = braces[pick(braces.size())];
      const std::size_t comma = text.find(',', b);
      std::string t = text;
      t.insert(comma + 1, " " + text.substr(b + 1, comma - b - 1) + ",");
      return {kind, t};
    }
    case kReplaceValue: {
      const auto nums = numbers_in(text);

      const auto [pos, len] = nums[pick(nums.size())];
      std::string value = kValues[pick(kValues.size())];
      if (pick(4) == 0) value = std::to_string(std::uniform_real_distribution<>(-6000, 6000)(rng));
      std::string t = text;
      t.replace(pos, len, value);
      return {kind, t};
    }
    case kMisspellKey: {
      auto l = lines;
      std::string& line = l[key_lines[pick(key_lines.size())]];
      const std::size_t start = line.find_first_not_of(' ');
      line.insert(start + 1, "x");  // "frame:" -> "fxrame:"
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

}  // namespace

/// Every number of the text replaced by every value of kValues, one at a time.
std::vector<Mutant> every_replacement(const std::string& text) {
  std::vector<Mutant> out;
  for (const auto& [pos, len] : numbers_in(text)) {
    for (const auto& v : kValues) {
      std::string t = text;
      t.replace(pos, len, v);
      out.push_back({kReplaceValue, t});
    }
  }
  return out;
}

TEST(GeometryFuzz, MutatedShippedConfigsLoadInRangeOrAreRefusedWithConfigError) {
  constexpr int kRandomMutantsPerConfig = 400;
  int mutants = 0;
  std::array<int, kKinds> loaded{}, refused{};
  int out_of_range = 0, other_exception = 0, duplicates_accepted = 0, misspelt_accepted = 0;
  for (std::size_t c = 0; c < kConfigs.size(); ++c) {
    const std::string original = read_file(shipped_config(kConfigs[c]));
    ASSERT_NO_THROW((void)parse_geometry(original, kConfigs[c]));
    std::mt19937 rng(static_cast<unsigned>(1000 + c));
    std::vector<Mutant> all;
    for (int i = 0; i < kRandomMutantsPerConfig; ++i) all.push_back(mutate(original, rng));
    for (auto& m : every_replacement(original)) all.push_back(std::move(m));
    mutants += static_cast<int>(all.size());
    for (std::size_t i = 0; i < all.size(); ++i) {
      const Mutant& m = all[i];
      const std::string where = kConfigs[c] + " mutant " + std::to_string(i) + " (" +
                                kKindNames[m.kind] + "):\n" + m.text;
      if (std::getenv("CDHD_FUZZ_TRACE")) std::cerr << "=== " << where << std::endl;
      try {
        const Geometry g = parse_geometry(m.text, kConfigs[c]);
        ++loaded[m.kind];
        const std::string bad = first_out_of_range(g.spec());
        if (!bad.empty()) {
          ++out_of_range;
          ADD_FAILURE() << bad << " accepted outside its range in " << where;
        }
        if (m.kind == kDuplicateKey || m.kind == kDuplicateFlowKey) {
          ++duplicates_accepted;
          ADD_FAILURE() << "duplicate key accepted in " << where;
        }
        if (m.kind == kMisspellKey) {
          ++misspelt_accepted;
          ADD_FAILURE() << "misspelt key accepted in " << where;
        }
      } catch (const ConfigError& e) {
        ++refused[m.kind];
        EXPECT_FALSE(e.field().empty()) << where;
        EXPECT_FALSE(e.reason().empty()) << where;
        EXPECT_EQ(std::string(e.what()).find("yaml-cpp: bad conversion"), std::string::npos)
            << e.what();
        if (m.kind == kDuplicateKey || m.kind == kDuplicateFlowKey) {
          EXPECT_NE(e.reason().find("duplicate key"), std::string::npos) << e.what() << where;
        }
      } catch (const std::exception& e) {
        ++other_exception;
        ADD_FAILURE() << "not a ConfigError: " << e.what() << " in " << where;
      }
    }
  }
  int total_loaded = 0, total_refused = 0;
  for (int k = 0; k < kKinds; ++k) {
    std::cout << kKindNames[k] << ": " << loaded[k] << " loaded, " << refused[k] << " refused\n";
    total_loaded += loaded[k];
    total_refused += refused[k];
  }
  EXPECT_EQ(total_loaded + total_refused + other_exception, mutants);
  EXPECT_EQ(out_of_range, 0);
  EXPECT_EQ(other_exception, 0);
  EXPECT_EQ(duplicates_accepted, 0);
  EXPECT_EQ(misspelt_accepted, 0);
  // The mutations exercise both outcomes, and every kind of mutation was tried.
  EXPECT_GT(total_loaded, 100);
  EXPECT_GT(total_refused, 1000);
  for (int k = 0; k < kKinds; ++k) EXPECT_GT(loaded[k] + refused[k], 100) << kKindNames[k];
  EXPECT_GT(refused[kReplaceValue], 3000);
  EXPECT_GT(loaded[kReplaceValue], 300);
}

TEST(GeometryFuzz, EmptyAndCommentOnlyConfigsAreErrors) {
  for (const char* text : {"", "   \n", "# a comment only\n", "# one\n\n# two\n"}) {
    try {
      (void)parse_geometry(text, "empty.yaml");
      FAIL() << "accepted: '" << text << "'";
    } catch (const ConfigError& e) {
      EXPECT_EQ(e.field(), "empty.yaml");
      EXPECT_NE(e.reason().find("empty configuration"), std::string::npos) << e.reason();
    }
  }
}
