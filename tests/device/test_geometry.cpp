// Device configs: the shipped designs load, and every kind of bad config is refused with an
// error that names the field and the reason.
#include <gtest/gtest.h>

#include <fstream>
#include <regex>

#include "model_fixtures.hpp"

using namespace cdhd::device;
using namespace cdhd::device::testing;

namespace {

std::string table1_text() {
  std::ifstream in(shipped_config("table1.yaml"));
  return {std::istreambuf_iterator<char>(in), {}};
}

// Parses `text` and returns the field of the ConfigError it raises ("" if none).
std::string error_field(const std::string& text, std::string* reason = nullptr) {
  try {
    (void)parse_geometry(text);
  } catch (const ConfigError& e) {
    if (reason) *reason = e.reason();
    return e.field();
  }
  return "";
}

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const auto pos = text.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  return text.replace(pos, from.size(), to);
}

}  // namespace

TEST(Geometry, ShippedConfigsLoadWithTheHandleLengthOfEquation30) {
  for (const auto& file : shipped_designs()) {
    const Geometry g = load(file);
    const auto& p = g.spec().passive;
    const double m = g.m();
    EXPECT_NEAR(2 * g.h(), std::sqrt(p.l14 * p.l14 - m * m) + std::sqrt(p.l17 * p.l17 - m * m),
                1e-12);
    // The finger lies at l14 from C1 and l17 from C2.
    Mat3x6 local;
    ASSERT_EQ(platform_local(g, 0.4, local), Status::kOk);
    EXPECT_NEAR((local.col(2) - local.col(0)).norm(), p.l14, 1e-9);
    EXPECT_NEAR((local.col(2) - local.col(1)).norm(), p.l17, 1e-9);
  }
}

TEST(Geometry, Table1ReadingMatchesTheFourteenParameters) {
  const std::array<double, 14> P{-350, 320, -350, -320, 0,   -60, 320,
                                 -320, 54,  69,   108,  145, 91,  148};
  const Geometry a = Geometry::make(spec_from_parameters(P, "t1"));
  const Geometry b = load("table1.yaml");
  for (int j = 0; j < 8; ++j) EXPECT_EQ(a.anchor(j), b.anchor(j)) << "Q" << j + 1;
  EXPECT_EQ(a.passive_lengths(), b.passive_lengths());
  EXPECT_DOUBLE_EQ(2 * a.h(), 2 * b.h());
}

TEST(Geometry, YamlRoundTrip) {
  const Geometry g = load("default.yaml");
  const Geometry back = parse_geometry(geometry_to_yaml(g.spec()));
  for (int j = 0; j < 8; ++j) EXPECT_TRUE(back.anchor(j).isApprox(g.anchor(j), 1e-12));
  EXPECT_EQ(back.passive_lengths(), g.passive_lengths());
  EXPECT_DOUBLE_EQ(back.t_min(), g.t_min());
  EXPECT_DOUBLE_EQ(back.spec().rho_max, g.spec().rho_max);
}

TEST(Geometry, BadConfigsNameTheFieldAndTheReason) {
  const std::string t = table1_text();
  std::string reason;
  EXPECT_EQ(error_field(replaced(t, "l9: 54", "l9: 0"), &reason), "passive.l9");
  EXPECT_EQ(reason, "must be in [1, 1000] mm, not 0");
  EXPECT_EQ(error_field(replaced(t, "l16: 91", "l16: -5")), "passive.l16");
  EXPECT_EQ(error_field(replaced(t, "finger_radius: 70", "finger_radius: 146"), &reason),
            "finger_radius");
  EXPECT_NE(reason.find("l14"), std::string::npos);
  // C5 cannot reach the fingers: l13 + l9 shorter than |C1 - C3|.
  EXPECT_EQ(error_field(replaced(t, "l13: 108", "l13: 60"), &reason), "passive");
  EXPECT_NE(reason.find("cannot close"), std::string::npos);
  EXPECT_EQ(error_field(replaced(t, "Q5: [350, 0, -60]", "Q5: [351, 0, -60]"), &reason),
            "anchors.Q5");
  EXPECT_NE(reason.find("outside the frame"), std::string::npos);
  EXPECT_EQ(error_field(replaced(t, "Q7: [0, 350, 320]", "Q7: [0, 350]")), "anchors.Q7");
  EXPECT_EQ(error_field(replaced(t, "Q8: [0, 350, -320]", "Q8: [0, 350, nope]")), "anchors.Q8[2]");
  EXPECT_EQ(error_field(replaced(t, "  Q8: [0, 350, -320]\n", "")), "anchors.Q8");
  EXPECT_EQ(error_field(replaced(t, "Q2: [-350, -350, 320]", "Q2: [.nan, -350, 320]"), &reason),
            "anchors.Q2[0]");
  EXPECT_NE(reason.find("finite"), std::string::npos);
  EXPECT_EQ(error_field(replaced(t, "{min: 0.5, max: 50}", "{min: 5, max: 1}")), "tension.max");
  EXPECT_EQ(
      error_field(replaced(t, "finger_radius: 70", "finger_radius: 70\nfinger_radus: 3"), &reason),
      "finger_radus");
  EXPECT_NE(reason.find("did you mean 'finger_radius'"), std::string::npos);
  EXPECT_EQ(error_field(replaced(t, "finger_radius: 70", "finger_radius: 70\nfinger_radius: 71"),
                        &reason),
            "finger_radius");
  EXPECT_NE(reason.find("duplicate key"), std::string::npos);
  EXPECT_EQ(error_field(replaced(t, "{min: 0.5, max: 50}", "{min: 0.5, max: 1e300}"), &reason),
            "tension.max");
  EXPECT_EQ(reason, "must be in [0.1, 500] N, not 1e300");
  EXPECT_EQ(error_field(replaced(t, "  max: [350, 350, 320]", "  max: [350, 350, 320e9]")),
            "frame.max[2]");
  EXPECT_EQ(error_field(replaced(t, "units: mm", "units: m"), &reason), "units");
  EXPECT_EQ(error_field(replaced(t, "finger_radius: 70", "finger_radius: seventy"), &reason),
            "finger_radius");
  EXPECT_EQ(reason, "must be a number in [1, 500] mm, not seventy");
  EXPECT_EQ(error_field(replaced(t, "finger_radius: 70", "")), "finger_radius");
  EXPECT_EQ(error_field(""), "<string>");
  EXPECT_EQ(error_field(replaced(t, "rho_range_deg: [20, 35]", "rho_range_deg: [35, 20]")),
            "rho_range_deg");
  EXPECT_EQ(error_field(replaced(t, "centre: [0, -40, -10]", "centre: [0, -400, -10]")), "centre");
  EXPECT_EQ(error_field("anchors: [1, 2"), "<string>");
  // Two coincident anchors (every pose then fails the distribution): both named, and the
  // distance; 1 mm apart is the least accepted.
  EXPECT_EQ(error_field(replaced(t, "Q4: [-350, -350, -320]", "Q4: [350, -350, 320]"), &reason),
            "anchors.Q4");
  EXPECT_NE(reason.find("coincides with anchors.Q1 (0 mm apart"), std::string::npos) << reason;
  EXPECT_EQ(error_field(replaced(t, "Q4: [-350, -350, -320]", "Q4: [350, -349.5, 320]"), &reason),
            "anchors.Q4");
  EXPECT_NE(reason.find("anchors.Q1 (0.5 mm apart"), std::string::npos) << reason;
  EXPECT_EQ(error_field(replaced(t, "Q4: [-350, -350, -320]", "Q4: [350, -349, 320]")), "");
}

TEST(Geometry, MissingFileIsAClearError) {
  try {
    (void)load_geometry("/nonexistent/device.yaml");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.field(), "/nonexistent/device.yaml");
    EXPECT_NE(e.reason().find("cannot open"), std::string::npos);
  }
}

TEST(Geometry, DocsListTheConfigKeysAsTheLoaderStatesThem) {
  std::ifstream in(std::string(CDHD_SOURCE_DIR) + "/docs/config.md");
  const std::string doc{std::istreambuf_iterator<char>(in), {}};
  const std::string begin = "<!-- geometry keys: begin -->\n", end = "<!-- geometry keys: end -->";
  const auto b = doc.find(begin), e = doc.find(end);
  ASSERT_NE(b, std::string::npos);
  ASSERT_NE(e, std::string::npos);
  EXPECT_EQ(doc.substr(b + begin.size(), e - b - begin.size()), geometry_config_keys())
      << "paste device::geometry_config_keys() into docs/config.md";
}
