#include "cdhd/device/geometry.hpp"
#include "cdhd/common/deploy_paths.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <numbers>
#include <set>
#include <sstream>

#include "cdhd/device/model.hpp"

namespace cdhd::device {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

std::string fmt(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

void require_finite(const std::string& field, double v) {
  if (!std::isfinite(v)) throw ConfigError(field, "must be a finite number");
}

void require_positive(const std::string& field, double v) {
  require_finite(field, v);
  if (v <= 0.0) throw ConfigError(field, "must be > 0 (got " + fmt(v) + ")");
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

Vec3 read_vec3(const YAML::Node& n, const std::string& field) {
  if (!n || !n.IsSequence() || n.size() != 3)
    throw ConfigError(field, "must be a list of 3 numbers [x, y, z]");
  Vec3 v;
  for (int i = 0; i < 3; ++i) {
    try {
      v[i] = n[i].as<double>();
    } catch (const YAML::Exception&) {
      throw ConfigError(field, "entry " + std::to_string(i) + " is not a number");
    }
  }
  return v;
}

double read_number(const YAML::Node& n, const std::string& field) {
  if (!n) throw ConfigError(field, "is missing");
  try {
    return n.as<double>();
  } catch (const YAML::Exception&) {
    throw ConfigError(field, "is not a number");
  }
}

void reject_unknown(const YAML::Node& n, const std::string& where,
                    const std::set<std::string>& known) {
  for (const auto& kv : n) {
    const auto key = kv.first.as<std::string>();
    if (!known.count(key))
      throw ConfigError(where.empty() ? key : where + "." + key, "unknown field");
  }
}

}  // namespace

Geometry parse_geometry(const std::string& yaml_text, const std::string& origin) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(origin, std::string("not valid YAML: ") + e.what());
  }
  if (!root.IsMap()) throw ConfigError(origin, "the device config must be a YAML mapping");
  reject_unknown(root, "",
                 {"name", "units", "frame", "anchors", "passive", "finger_radius", "tension",
                  "rho_range_deg", "centre"});
  GeometrySpec s;
  if (root["name"]) s.name = root["name"].as<std::string>();
  if (root["units"] && root["units"].as<std::string>() != "mm")
    throw ConfigError("units", "only mm is supported");

  const auto frame = root["frame"];
  if (!frame || !frame.IsMap()) throw ConfigError("frame", "is missing (min: [x,y,z], max: [x,y,z])");
  reject_unknown(frame, "frame", {"min", "max"});
  s.frame.min = read_vec3(frame["min"], "frame.min");
  s.frame.max = read_vec3(frame["max"], "frame.max");

  const auto anchors = root["anchors"];
  if (!anchors || !anchors.IsMap()) throw ConfigError("anchors", "is missing (Q1..Q8)");
  reject_unknown(anchors, "anchors", {"Q1", "Q2", "Q3", "Q4", "Q5", "Q6", "Q7", "Q8"});
  static const std::array<std::string, 8> kKeys{"Q1", "Q2", "Q3", "Q4", "Q5", "Q6", "Q7", "Q8"};
  for (int j = 0; j < 8; ++j) {
    const std::string& key = kKeys[j];
    const std::string field = "anchors." + key;
    if (!anchors[key]) throw ConfigError(field, "is missing");
    s.anchors[j] = read_vec3(anchors[key], field);
  }

  const auto passive = root["passive"];
  if (!passive || !passive.IsMap())
    throw ConfigError("passive", "is missing (l9, l11, l13, l14, l16, l17)");
  reject_unknown(passive, "passive", {"l9", "l11", "l13", "l14", "l16", "l17"});
  s.passive.l9 = read_number(passive["l9"], "passive.l9");
  s.passive.l11 = read_number(passive["l11"], "passive.l11");
  s.passive.l13 = read_number(passive["l13"], "passive.l13");
  s.passive.l14 = read_number(passive["l14"], "passive.l14");
  s.passive.l16 = read_number(passive["l16"], "passive.l16");
  s.passive.l17 = read_number(passive["l17"], "passive.l17");

  s.finger_radius = read_number(root["finger_radius"], "finger_radius");
  if (const auto t = root["tension"]) {
    reject_unknown(t, "tension", {"min", "max"});
    s.t_min = read_number(t["min"], "tension.min");
    s.t_max = read_number(t["max"], "tension.max");
  }
  if (const auto r = root["rho_range_deg"]) {
    if (!r.IsSequence() || r.size() != 2)
      throw ConfigError("rho_range_deg", "must be a list [min, max] in degrees");
    s.rho_min = read_number(r[0], "rho_range_deg") * kDeg;
    s.rho_max = read_number(r[1], "rho_range_deg") * kDeg;
  }
  if (root["centre"]) s.centre = read_vec3(root["centre"], "centre");
  return Geometry::make(s);
}

Geometry load_geometry(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path, "cannot open the device config file");
  std::stringstream ss;
  ss << in.rdbuf();
  try {
    return parse_geometry(ss.str(), path);
  } catch (const ConfigError& e) {
    throw ConfigError(path + ": " + e.field(), e.reason());
  }
}

std::string geometry_to_yaml(const GeometrySpec& s) {
  std::ostringstream os;
  os.precision(10);
  auto v3 = [&](const Vec3& v) {
    os << "[" << v.x() << ", " << v.y() << ", " << v.z() << "]";
  };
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
  for (int j : {0, 2, 4}) s.anchors[j + 1] = Vec3(-s.anchors[j].x(), s.anchors[j].y(), s.anchors[j].z());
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
