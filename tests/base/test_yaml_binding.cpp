// The table-driven YAML binding: every kind of error names the full field path and the
// reason; ranges, duplicates, empty documents, unknown keys, sections, lists and defaults.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cstdint>
#include <string>
#include <vector>

#include "cdhd/common/yaml_binding.hpp"

using cdhd::common::ConfigError;
using cdhd::common::YamlSchema;

namespace {

enum class Wrench { kWholeHand, kPaper };

struct Source {
  std::string name;
  std::uint32_t id = 0;
  double gain = 1.0;
};

struct Cfg {
  double rate_hz = 1000;
  int iterations = 30;
  bool pause = true;
  std::string name = "cdhd";
  Wrench wrench = Wrench::kWholeHand;
  Eigen::Vector3d lo{-1, -2, -3};
  Eigen::Vector3d hi{1, 2, 3};
  std::vector<Source> sources{{"default", 9, 0.5}};
};

YamlSchema schema(Cfg& c) {
  YamlSchema s;
  s.number("rate_hz", &c.rate_hz, {.min = 100, .max = 4000, .unit = "Hz", .optional = true});
  s.integer("iterations", &c.iterations, {.min = 1, .max = 50, .optional = true});
  s.boolean("pause", &c.pause, {.optional = true});
  s.text("name", &c.name, {.pattern = "[a-z]+", .optional = true});
  s.choice("wrench", &c.wrench, {{"whole_hand", Wrench::kWholeHand}, {"paper", Wrench::kPaper}},
           {.optional = true});
  s.section("frame", [&](YamlSchema& f) {
    f.vec3("min", &c.lo, {.min = -10, .max = 10, .unit = "mm"});
    f.vec3("max", &c.hi, {.min = -10, .max = 10, .unit = "mm", .optional = true});
  });
  s.list("sources", &c.sources,
         [](YamlSchema& item, Source& src) {
           item.text("name", &src.name);
           item.integer("id", &src.id, {.min = 1, .max = 255});
           item.number("gain", &src.gain, {.min = 0, .max = 10, .optional = true});
         },
         {.max_size = 3, .optional = true});
  return s;
}

Cfg read(const std::string& text) {
  Cfg c;
  schema(c).read_text(text, "test.yaml");
  return c;
}

struct Err {
  std::string field, reason;
};

Err error_of(const std::string& text) {
  try {
    (void)read(text);
  } catch (const ConfigError& e) {
    return {e.field(), e.reason()};
  }
  ADD_FAILURE() << "accepted:\n" << text;
  return {};
}

bool has(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

const std::string kFrame = "frame: {min: [0, 0, 0]}\n";

}  // namespace

TEST(YamlBinding, OptionalKeysKeepTheirDefaults) {
  const Cfg c = read(kFrame);
  EXPECT_EQ(c.rate_hz, 1000);
  EXPECT_EQ(c.iterations, 30);
  EXPECT_TRUE(c.pause);
  EXPECT_EQ(c.name, "cdhd");
  EXPECT_EQ(c.wrench, Wrench::kWholeHand);
  EXPECT_EQ(c.lo, Eigen::Vector3d::Zero());
  EXPECT_EQ(c.hi, Eigen::Vector3d(1, 2, 3));
  ASSERT_EQ(c.sources.size(), 1u);
  EXPECT_EQ(c.sources[0].name, "default");
}

TEST(YamlBinding, ReadsEveryKind) {
  const Cfg c = read(
      "rate_hz: 2000.5\niterations: 7\npause: false\nname: abc\nwrench: paper\n"
      "frame:\n  min: [1, 2, 3]\n  max: [4, 5, 6e0]\n"
      "sources:\n  - {name: echo, id: 1, gain: 2}\n  - {name: env, id: 2}\n");
  EXPECT_EQ(c.rate_hz, 2000.5);
  EXPECT_EQ(c.iterations, 7);
  EXPECT_FALSE(c.pause);
  EXPECT_EQ(c.name, "abc");
  EXPECT_EQ(c.wrench, Wrench::kPaper);
  EXPECT_EQ(c.lo, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(c.hi, Eigen::Vector3d(4, 5, 6));
  ASSERT_EQ(c.sources.size(), 2u);  // the list replaces the default entries
  EXPECT_EQ(c.sources[0].name, "echo");
  EXPECT_EQ(c.sources[0].gain, 2.0);
  EXPECT_EQ(c.sources[1].id, 2u);
  EXPECT_EQ(c.sources[1].gain, 1.0);  // element default
}

TEST(YamlBinding, RangesNameTheFieldTheRangeAndTheUnit) {
  Err e = error_of(kFrame + "rate_hz: 10000");
  EXPECT_EQ(e.field, "rate_hz");
  EXPECT_EQ(e.reason, "must be in [100, 4000] Hz, not 10000");
  e = error_of(kFrame + "rate_hz: 1e300");
  EXPECT_EQ(e.field, "rate_hz");
  EXPECT_TRUE(has(e.reason, "[100, 4000] Hz")) << e.reason;
  e = error_of(kFrame + "rate_hz: 1e999");  // overflows a double
  EXPECT_EQ(e.field, "rate_hz");
  EXPECT_EQ(error_of(kFrame + "rate_hz: 99.9").field, "rate_hz");
  EXPECT_EQ(read(kFrame + "rate_hz: 100").rate_hz, 100);  // bounds are inclusive
  EXPECT_EQ(read(kFrame + "rate_hz: 4000").rate_hz, 4000);
  e = error_of(kFrame + "iterations: 51");
  EXPECT_EQ(e.field, "iterations");
  EXPECT_EQ(e.reason, "must be in [1, 50], not 51");
  EXPECT_EQ(error_of(kFrame + "iterations: 99999999999999999999999").field, "iterations");
  e = error_of("frame: {min: [0, 11, 0]}");
  EXPECT_EQ(e.field, "frame.min[1]");
  EXPECT_EQ(e.reason, "must be in [-10, 10] mm, not 11");
}

TEST(YamlBinding, NonFiniteNumbersAreRejected) {
  for (const char* v : {".nan", ".NaN", ".inf", "-.inf", "+.Inf", "nan", "inf"}) {
    const Err e = error_of(kFrame + "rate_hz: " + v);
    EXPECT_EQ(e.field, "rate_hz") << v;
    EXPECT_TRUE(has(e.reason, "finite") || has(e.reason, "must be a number")) << e.reason;
  }
  EXPECT_EQ(error_of("frame: {min: [0, 0, .nan]}").field, "frame.min[2]");
}

TEST(YamlBinding, WrongTypesSayWhichFieldAndWhatWasExpected) {
  Err e = error_of(kFrame + "rate_hz: fast");
  EXPECT_EQ(e.field, "rate_hz");
  EXPECT_EQ(e.reason, "must be a number in [100, 4000] Hz, not fast");
  e = error_of(kFrame + "rate_hz: \"1000\"");  // quoted: a text, not a number
  EXPECT_TRUE(has(e.reason, "quoted text")) << e.reason;
  e = error_of(kFrame + "rate_hz: [1, 2]");
  EXPECT_TRUE(has(e.reason, "not a list of 2 entries")) << e.reason;
  e = error_of(kFrame + "rate_hz: {a: 1}");
  EXPECT_TRUE(has(e.reason, "not a mapping")) << e.reason;
  e = error_of(kFrame + "iterations: 2.5");
  EXPECT_EQ(e.field, "iterations");
  EXPECT_EQ(e.reason, "must be an integer in [1, 50], not 2.5");
  e = error_of(kFrame + "pause: maybe");
  EXPECT_EQ(e.field, "pause");
  EXPECT_EQ(e.reason, "must be true or false, not maybe");
  e = error_of(kFrame + "name: [a]");
  EXPECT_EQ(e.field, "name");
  EXPECT_TRUE(has(e.reason, "must be a text")) << e.reason;
  e = error_of(kFrame + "name: ABC");
  EXPECT_TRUE(has(e.reason, "must match [a-z]+")) << e.reason;
  e = error_of(kFrame + "wrench: papr");
  EXPECT_EQ(e.field, "wrench");
  EXPECT_EQ(e.reason, "must be one of whole_hand, paper, not 'papr' (did you mean 'paper'?)");
  e = error_of("frame: {min: [0, 0]}");
  EXPECT_EQ(e.field, "frame.min");
  EXPECT_EQ(e.reason, "must be a list of 3 numbers in [-10, 10] mm, not a list of 2 entries");
  e = error_of("frame: {min: [0, x, 0]}");
  EXPECT_EQ(e.field, "frame.min[1]");
  EXPECT_EQ(e.reason, "must be a number in [-10, 10] mm, not x");
  e = error_of("frame: [1, 2]");
  EXPECT_EQ(e.field, "frame");
  EXPECT_TRUE(has(e.reason, "must be a mapping")) << e.reason;
  e = error_of(kFrame + "rate_hz:");
  EXPECT_EQ(e.field, "rate_hz");
  EXPECT_TRUE(has(e.reason, "has no value")) << e.reason;
  for (const auto& m : {error_of(kFrame + "rate_hz: x"), error_of(kFrame + "pause: 3"),
                        error_of("frame: {min: {a: 1}}")}) {
    EXPECT_FALSE(has(m.reason, "yaml-cpp")) << m.reason;
    EXPECT_FALSE(has(m.reason, "conversion")) << m.reason;
  }
}

TEST(YamlBinding, UnknownKeysAreErrorsWithACloseMatch) {
  Err e = error_of(kFrame + "rate_hzz: 1000");
  EXPECT_EQ(e.field, "rate_hzz");
  EXPECT_EQ(e.reason, "unknown key (did you mean 'rate_hz'?)");
  e = error_of("frame: {min: [0, 0, 0], mx: [1, 1, 1]}");
  EXPECT_EQ(e.field, "frame.mx");
  EXPECT_TRUE(has(e.reason, "did you mean 'max'")) << e.reason;
  e = error_of(kFrame + "completely_else: 1");
  EXPECT_EQ(e.field, "completely_else");
  EXPECT_TRUE(has(e.reason, "known: rate_hz, iterations")) << e.reason;
  e = error_of(kFrame + "sources: [{name: a, id: 1, gian: 2}]");
  EXPECT_EQ(e.field, "sources[0].gian");
}

TEST(YamlBinding, MissingRequiredKeysAreErrors) {
  Err e = error_of("rate_hz: 1000");
  EXPECT_EQ(e.field, "frame");
  EXPECT_TRUE(has(e.reason, "is missing")) << e.reason;
  e = error_of("frame: {max: [0, 0, 0]}");
  EXPECT_EQ(e.field, "frame.min");
  EXPECT_EQ(e.reason, "is missing (number[3] [-10, 10] mm)");
  e = error_of(kFrame + "sources: [{name: a, id: 1}, {name: b}]");
  EXPECT_EQ(e.field, "sources[1].id");
  EXPECT_TRUE(has(e.reason, "is missing")) << e.reason;
}

TEST(YamlBinding, DuplicateKeysAreErrorsNamingTheKey) {
  Err e = error_of(kFrame + "rate_hz: 1000\nrate_hz: 2000\n");
  EXPECT_EQ(e.field, "rate_hz");
  EXPECT_EQ(e.reason, "duplicate key (line 3, first at line 2)");
  e = error_of("frame: {min: [0, 0, 0], min: [1, 1, 1]}");
  EXPECT_EQ(e.field, "frame.min");
  EXPECT_TRUE(has(e.reason, "duplicate key")) << e.reason;
  e = error_of(kFrame + "sources:\n  - name: a\n    id: 1\n    id: 2\n");
  EXPECT_EQ(e.field, "sources[0].id");
  EXPECT_TRUE(has(e.reason, "duplicate key")) << e.reason;
  e = error_of(kFrame + kFrame);
  EXPECT_EQ(e.field, "frame");
}

TEST(YamlBinding, EmptyOrCommentOnlyDocumentsAreErrors) {
  for (const char* text : {"", "\n\n", "# only a comment\n# and another\n", "~", "---\n"}) {
    const Err e = error_of(text);
    EXPECT_EQ(e.field, "test.yaml") << text;
    EXPECT_TRUE(has(e.reason, "empty configuration")) << e.reason;
  }
  EXPECT_EQ(error_of("[1, 2]").field, "test.yaml");
  EXPECT_EQ(error_of("just text").field, "test.yaml");
  EXPECT_EQ(error_of("a: 1\n---\nb: 2\n").field, "test.yaml");  // several documents
  // yaml-cpp 0.7 loops forever in LoadAll on a stray ',' starting a document.
  for (const char* text : {",", ", 4\nframe: {min: [0, 0, 0]}", "# c\n, 483 s).\nname: a"}) {
    const Err e = error_of(text);
    EXPECT_EQ(e.field, "test.yaml") << text;
  }
  const Err e = error_of("frame: {min: [1, 2");
  EXPECT_EQ(e.field, "test.yaml");
  EXPECT_TRUE(has(e.reason, "not valid YAML at line 1")) << e.reason;
  EXPECT_FALSE(has(e.reason, "yaml-cpp")) << e.reason;
}

TEST(YamlBinding, ListsCheckTheirSizeAndElementType) {
  Err e = error_of(kFrame + "sources: [{name: a, id: 1}, 5]");
  EXPECT_EQ(e.field, "sources[1]");
  EXPECT_TRUE(has(e.reason, "must be a mapping")) << e.reason;
  e = error_of(kFrame + "sources: {name: a}");
  EXPECT_EQ(e.field, "sources");
  EXPECT_TRUE(has(e.reason, "list of 0 to 3 mappings")) << e.reason;
  e = error_of(kFrame +
               "sources: [{name: a, id: 1}, {name: b, id: 2}, {name: c, id: 3}, "
               "{name: d, id: 4}]");
  EXPECT_EQ(e.field, "sources");
  e = error_of(kFrame + "sources: [{name: a, id: 1}, {name: b, id: 1, gain: 11}]");
  EXPECT_EQ(e.field, "sources[1].gain");
  EXPECT_EQ(e.reason, "must be in [0, 10], not 11");
  e = error_of(kFrame + "sources: [{name: a, id: -1}]");
  EXPECT_EQ(e.field, "sources[0].id");
  EXPECT_TRUE(read(kFrame + "sources: []").sources.empty());
}

TEST(YamlBinding, SchemaPathPrefixesEveryField) {
  double rate = 1000;
  YamlSchema s("loop");
  s.number("rate_hz", &rate, {.min = 100, .max = 4000, .unit = "Hz"});
  try {
    s.read_text("rate_hz: 10000", "master.yaml");
    FAIL() << "accepted";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.field(), "loop.rate_hz");
    EXPECT_STREQ(e.what(), "loop.rate_hz: must be in [100, 4000] Hz, not 10000");
  }
}

TEST(YamlBinding, PresentIsSetOnlyForKeysInTheFile) {
  double a = 1, b = 2;
  bool a_present = false, b_present = false;
  YamlSchema s;
  s.number("a", &a, {.min = 0, .max = 9, .optional = true, .present = &a_present});
  s.number("b", &b, {.min = 0, .max = 9, .optional = true, .present = &b_present});
  s.read_text("a: 3");
  EXPECT_TRUE(a_present);
  EXPECT_FALSE(b_present);
  EXPECT_EQ(a, 3);
  EXPECT_EQ(b, 2);
}

TEST(YamlBinding, NumberKeysWithoutARangeAreAProgrammingError) {
  double v = 0;
  int i = 0;
  YamlSchema s;
  EXPECT_THROW(s.number("v", &v, {.unit = "mm"}), std::logic_error);
  EXPECT_THROW(s.number("v", &v, {.min = 2, .max = 1}), std::logic_error);
  EXPECT_THROW(s.integer("i", &i, {.min = 0, .max = 1LL << 40}), std::logic_error);
  EXPECT_THROW(s.integer("i", &i, {}), std::logic_error);
}

TEST(YamlBinding, DescribeListsKeysTypesRangesUnitsAndDefaults) {
  Cfg c;
  const std::string d = schema(c).describe();
  EXPECT_TRUE(has(d, "| rate_hz ")) << d;
  EXPECT_TRUE(has(d, "| number ")) << d;
  EXPECT_TRUE(has(d, "| [100, 4000] ")) << d;
  EXPECT_TRUE(has(d, "| Hz ")) << d;
  EXPECT_TRUE(has(d, "| 1000 ")) << d;
  EXPECT_TRUE(has(d, "| frame.min ")) << d;
  EXPECT_TRUE(has(d, "| required ")) << d;
  EXPECT_TRUE(has(d, "| sources[].gain ")) << d;
  EXPECT_TRUE(has(d, "| whole_hand, paper ")) << d;
  EXPECT_TRUE(has(d, "| [1, 2, 3] ")) << d;
}

namespace {

struct Device {
  std::string backend = "sim";
  std::vector<std::pair<std::string, std::string>> sections;  // key, field
};

YamlSchema device_schema(Device& d, const std::string& pattern = "") {
  YamlSchema s;
  s.section("device", [&](YamlSchema& dev) {
    dev.text("backend", &d.backend, {.optional = true});
    dev.passthrough(
        "<backend>",
        [&d](const std::string& key, const YAML::Node& value, const std::string& field) {
          if (value.size() > 1) throw ConfigError(field, "refused by the receiver");
          d.sections.emplace_back(key, field);
        },
        {.pattern = pattern, .doc = "a backend's own section"});
  });
  return s;
}

Err device_error(const std::string& text, const std::string& pattern = "") {
  Device d;
  try {
    device_schema(d, pattern).read_text(text, "dev.yaml");
  } catch (const ConfigError& e) {
    return {e.field(), e.reason()};
  }
  ADD_FAILURE() << "accepted:\n" << text;
  return {};
}

}  // namespace

TEST(YamlBinding, PassthroughHandsOtherKeysOnUnparsedInFileOrder) {
  Device d;
  device_schema(d).read_text("device:\n  can: {port: 1}\n  backend: can\n  sim: {}\n", "dev.yaml");
  EXPECT_EQ(d.backend, "can");
  ASSERT_EQ(d.sections.size(), 2u);
  EXPECT_EQ(d.sections[0].first, "can");
  EXPECT_EQ(d.sections[0].second, "device.can");
  EXPECT_EQ(d.sections[1].first, "sim");
}

TEST(YamlBinding, PassthroughKeysAreCheckedBeforeTheyAreHandedOn) {
  // Not a mapping, empty, a duplicate, a close misspelling of a registered key.
  Err e = device_error("device: {sim: 5}");
  EXPECT_EQ(e.field, "device.sim");
  EXPECT_TRUE(has(e.reason, "must be a mapping of keys, not 5")) << e.reason;
  e = device_error("device: {sim: }");
  EXPECT_EQ(e.field, "device.sim");
  e = device_error("device:\n  sim: {}\n  sim: {}\n");
  EXPECT_EQ(e.field, "device.sim");
  EXPECT_TRUE(has(e.reason, "duplicate key")) << e.reason;
  e = device_error("device: {backnd: {}}");
  EXPECT_EQ(e.field, "device.backnd");
  EXPECT_TRUE(has(e.reason, "did you mean 'backend'")) << e.reason;
  e = device_error("device: {Sim: {}}", "[a-z]+");
  EXPECT_EQ(e.field, "device.Sim");
  EXPECT_TRUE(has(e.reason, "unknown key")) << e.reason;
  // The receiver's own ConfigError goes through unchanged.
  e = device_error("device: {sim: {a: 1, b: 2}}");
  EXPECT_EQ(e.field, "device.sim");
  EXPECT_EQ(e.reason, "refused by the receiver");
  // Without a passthrough, the same key stays an unknown key.
  e = error_of(kFrame + "sim: {}\n");
  EXPECT_EQ(e.field, "sim");
  EXPECT_TRUE(has(e.reason, "unknown key")) << e.reason;
}

TEST(YamlBinding, PassthroughIsDescribedAndRegisteredOnce) {
  Device d;
  YamlSchema s = device_schema(d);
  EXPECT_TRUE(has(s.describe(), "| device.<backend> | mapping ")) << s.describe();
  YamlSchema t;
  const auto accept = [](const std::string&, const YAML::Node&, const std::string&) {};
  t.passthrough("<a>", accept);
  EXPECT_THROW(t.passthrough("<b>", accept), std::logic_error);
  EXPECT_THROW(t.passthrough("<c>", nullptr), std::logic_error);
}

TEST(YamlBinding, DescribeAlignsCellsWithNonAsciiUnits) {
  double a = 1, b = 2;
  YamlSchema s;
  s.number("torque", &a, {.min = 0, .max = 5, .unit = "N·m", .optional = true});
  s.number("spin", &b, {.min = 0, .max = 500, .unit = "µs", .optional = true});
  const std::string d = s.describe();
  // Every line has its column bars at the same character positions.
  std::vector<std::vector<std::size_t>> bars;
  std::size_t start = 0;
  while (start < d.size()) {
    const std::size_t end = d.find('\n', start);
    std::vector<std::size_t> at;
    std::size_t col = 0;
    for (std::size_t i = start; i < end; ++i) {
      const auto c = static_cast<unsigned char>(d[i]);
      if ((c & 0xC0) == 0x80) continue;
      if (c == '|') at.push_back(col);
      ++col;
    }
    bars.push_back(at);
    start = end + 1;
  }
  ASSERT_EQ(bars.size(), 4u) << d;
  for (const auto& b : bars) EXPECT_EQ(b, bars[0]) << d;
}
