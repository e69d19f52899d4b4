#include "cdhd/device/geometry.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <numbers>
#include <sstream>

#include "cdhd/common/config_file.hpp"
#include "cdhd/common/deploy_paths.hpp"
#include "cdhd/common/yaml_binding.hpp"
#include "cdhd/device/model.hpp"

namespace cdhd::device {

using common::require_finite;
using common::require_positive;
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

std::string fmt(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

}  // namespace

Geometry Geometry::make(const GeometrySpec& spec) {
  Geometry g;
  g.spec_ = spec;
  const auto& s = spec;

  for (int a = 0; a < 3; ++a) {
    require_finite("frame.min", s.frame.min[a]);
    require_finite("frame.max", s.frame.max[a]);
    if (s.frame.min[a] >= s.frame.max[a])
      throw ConfigError("frame", "min must be below max on every axis");
  }
  constexpr double kTol = 1e-9;
  for (int j = 0; j < 8; ++j) {
    const std::string field = "anchors.Q" + std::to_string(j + 1);
    for (int a = 0; a < 3; ++a) require_finite(field, s.anchors[j][a]);
    for (int a = 0; a < 3; ++a) {
      if (s.anchors[j][a] < s.frame.min[a] - kTol || s.anchors[j][a] > s.frame.max[a] + kTol)
        throw ConfigError(field, "point lies outside the frame box");
    }
  }
  // Two cables leaving one point pull along one line where the statics needs two: the
  // tension distribution then fails at every pose. Pulleys are never closer than this.
  constexpr double kMinAnchorGapMm = 1.0;
  for (int i = 0; i < 8; ++i) {
    for (int j = i + 1; j < 8; ++j) {
      const double gap = (s.anchors[i] - s.anchors[j]).norm();
      if (gap < kMinAnchorGapMm)
        throw ConfigError("anchors.Q" + std::to_string(j + 1),
                          "coincides with anchors.Q" + std::to_string(i + 1) + " (" + fmt(gap) +
                              " mm apart; anchors must be at least " + fmt(kMinAnchorGapMm) +
                              " mm apart)");
    }
  }
  const auto& p = s.passive;
  require_positive("passive.l9", p.l9);
  require_positive("passive.l11", p.l11);
  require_positive("passive.l13", p.l13);
  require_positive("passive.l14", p.l14);
  require_positive("passive.l16", p.l16);
  require_positive("passive.l17", p.l17);
  require_positive("finger_radius", s.finger_radius);
  if (s.finger_radius >= p.l14)
    throw ConfigError("finger_radius", "must be smaller than passive.l14 (fingers must reach C1)");
  if (s.finger_radius >= p.l17)
    throw ConfigError("finger_radius", "must be smaller than passive.l17 (fingers must reach C2)");
  require_positive("tension.min", s.t_min);
  require_positive("tension.max", s.t_max);
  if (s.t_max <= s.t_min) throw ConfigError("tension.max", "must be greater than tension.min");
  require_finite("rho_range_deg", s.rho_min);
  require_finite("rho_range_deg", s.rho_max);
  if (s.rho_min <= 0.0 || s.rho_max >= std::numbers::pi / 2 || s.rho_min > s.rho_max)
    throw ConfigError("rho_range_deg", "must satisfy 0 < min <= max < 90");
  for (int a = 0; a < 3; ++a) {
    require_finite("centre", s.centre[a]);
    if (s.centre[a] <= s.frame.min[a] || s.centre[a] >= s.frame.max[a])
      throw ConfigError("centre", "lies outside the frame box");
  }

  const double m = s.finger_radius;
  const double a14 = std::sqrt(p.l14 * p.l14 - m * m);
  const double a17 = std::sqrt(p.l17 * p.l17 - m * m);
  g.h_ = 0.5 * (a14 + a17);                                                    // eq. 30
  g.gz_ = (p.l17 * p.l17 + 4.0 * g.h_ * g.h_ - p.l14 * p.l14) / (4.0 * g.h_);  // = a17
  g.passive_ = {p.l9, p.l9, p.l11, p.l11, p.l13, p.l14, p.l14, p.l16, p.l17, p.l17};

  // The platform must close over the whole configured grasp range.
  constexpr int kSamples = 64;
  for (int i = 0; i <= kSamples; ++i) {
    const double rho = s.rho_min + (s.rho_max - s.rho_min) * i / kSamples;
    Mat3x6 local;
    if (platform_local(g, rho, local) != Status::kOk)
      throw ConfigError("passive",
                        "the platform cannot close at rho = " + fmt(rho / kDeg) +
                            " deg: l9/l13 or l11/l16 cannot reach the fingers from the handle");
  }
  return g;
}

namespace {

// Stated ranges of the config keys (file units). Geometry::make checks the relations between
// values (inside the frame, finger radius below l14 and l17, t_min < t_max, ...).
constexpr double kMaxCoordMm = 5000.0;  // frame, anchors, centre: within 5 m of the origin

struct Bound {
  GeometrySpec spec;
  std::string units = "mm";
  std::array<double, 2> rho_deg{};
};

common::YamlSchema geometry_schema(Bound& b) {
  using Number = common::YamlSchema::Number;
  GeometrySpec& g = b.spec;
  b.rho_deg = {g.rho_min / kDeg, g.rho_max / kDeg};
  auto coord = [](const char* doc, bool optional = false) {
    return Number{
        .min = -kMaxCoordMm, .max = kMaxCoordMm, .unit = "mm", .optional = optional, .doc = doc};
  };
  const Number passive{.min = 1, .max = 1000, .unit = "mm"};
  common::YamlSchema s;
  s.text("name", &g.name,
         {.pattern = "[A-Za-z0-9_.+ -]{1,64}", .optional = true, .doc = "design label"});
  s.choice<std::string>("units", &b.units, {{"mm", "mm"}},
                        {.optional = true, .doc = "length unit of every key"});
  s.section("frame",
            [&](common::YamlSchema& f) {
              f.vec3("min", &g.frame.min, coord("lowest corner"));
              f.vec3("max", &g.frame.max, coord("highest corner"));
            },
            {.doc = "axis-aligned frame box, min < max on every axis"});
  s.section("anchors",
            [&](common::YamlSchema& a) {
              static constexpr std::array<const char*, 8> kKeys{"Q1", "Q2", "Q3", "Q4",
                                                                "Q5", "Q6", "Q7", "Q8"};
              for (int j = 0; j < 8; ++j)
                a.vec3(kKeys[j], &g.anchors[j], coord("frame point, inside the frame box"));
            },
            {.doc = "cable exit points Q1..Q8 on the frame"});
  s.section(
      "passive",
      [&](common::YamlSchema& p) {
        p.number("l9", &g.passive.l9, passive);
        p.number("l11", &g.passive.l11, passive);
        p.number("l13", &g.passive.l13, passive);
        p.number("l14", &g.passive.l14, passive);
        p.number("l16", &g.passive.l16, passive);
        p.number("l17", &g.passive.l17, passive);
      },
      {.doc = "independent passive cable lengths (l10 = l9, l12 = l11, l15 = l14, l18 = l17)"});
  s.number("finger_radius", &g.finger_radius,
           {.min = 1, .max = 500, .unit = "mm", .doc = "m, below passive.l14 and passive.l17"});
  s.section("tension",
            [&](common::YamlSchema& t) {
              t.number("min", &g.t_min, {.min = 0.01, .max = 100, .unit = "N", .doc = "t_min"});
              t.number("max", &g.t_max,
                       {.min = 0.1, .max = 500, .unit = "N", .doc = "t_max, above tension.min"});
            },
            {.optional = true, .doc = "cable tension bounds"});
  s.numbers("rho_range_deg", b.rho_deg,
            {.min = 1,
             .max = 89,
             .unit = "deg",
             .optional = true,
             .doc = "[min, max] grasp angle range the platform must close over"});
  s.vec3("centre", &g.centre, coord("workspace centre, inside the frame box", true));
  return s;
}

}  // namespace

std::string geometry_config_keys() {
  Bound b;
  return geometry_schema(b).describe();
}

Geometry parse_geometry(const std::string& yaml_text, const std::string& origin) {
  Bound b;
  geometry_schema(b).read_text(yaml_text, origin);
  b.spec.rho_min = b.rho_deg[0] * kDeg;
  b.spec.rho_max = b.rho_deg[1] * kDeg;
  return Geometry::make(b.spec);
}

Geometry load_geometry(const std::string& path) {
  const std::string text = common::read_config_file(path, "device config");
  try {
    return parse_geometry(text, path);
  } catch (const ConfigError& e) {
    throw ConfigError(path + ": " + e.field(), e.reason());
  }
}

std::string geometry_to_yaml(const GeometrySpec& s) {
  std::ostringstream os;
  os.precision(10);
  auto v3 = [&](const Vec3& v) { os << "[" << v.x() << ", " << v.y() << ", " << v.z() << "]"; };
  os << "name: " << s.name << "\nunits: mm\nframe:\n  min: ";
  v3(s.frame.min);
  os << "\n  max: ";
  v3(s.frame.max);
  os << "\nanchors:\n";
  for (int j = 0; j < 8; ++j) {
    os << "  Q" << j + 1 << ": ";
    v3(s.anchors[j]);
    os << "\n";
  }
  os << "passive: {l9: " << s.passive.l9 << ", l11: " << s.passive.l11 << ", l13: " << s.passive.l13
     << ", l14: " << s.passive.l14 << ", l16: " << s.passive.l16 << ", l17: " << s.passive.l17
     << "}\nfinger_radius: " << s.finger_radius << "\ntension: {min: " << s.t_min
     << ", max: " << s.t_max << "}\nrho_range_deg: [" << s.rho_min / kDeg << ", "
     << s.rho_max / kDeg << "]\ncentre: ";
  v3(s.centre);
  os << "\n";
  return os.str();
}

GeometrySpec spec_from_parameters(const std::array<double, 14>& P, const std::string& name) {
  GeometrySpec s;
  s.name = name;
  s.frame.min = Vec3(-350, -350, -320);
  s.frame.max = Vec3(350, 350, 320);
  s.anchors[0] = Vec3(350, P[0], P[1]);
  s.anchors[2] = Vec3(350, P[2], P[3]);
  s.anchors[4] = Vec3(350, P[4], P[5]);
  for (int j : {0, 2, 4})
    s.anchors[j + 1] = Vec3(-s.anchors[j].x(), s.anchors[j].y(), s.anchors[j].z());
  s.anchors[6] = Vec3(0, 350, P[6]);
  s.anchors[7] = Vec3(0, 350, P[7]);
  s.passive = {P[8], P[9], P[10], P[11], P[12], P[13]};
  s.finger_radius = 70.0;
  return s;
}

std::string shipped_config(const std::string& file_name) {
  return common::deploy_file("configs/" + file_name);
}

}  // namespace cdhd::device
