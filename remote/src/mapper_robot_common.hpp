#pragma once
// Configure-time helpers shared by the mapper and the robot nodes (private to cdhd_remote).

#include <spdlog/spdlog.h>
#include <yaml-cpp/yaml.h>

#include <cdhd/common/config_error.hpp>
#include <cdhd/common/config_file.hpp>
#include <cdhd/common/dds.hpp>
#include <cdhd/common/realtime.hpp>
#include <cdhd/common/stream_qos.hpp>
#include <cdhd/common/topics.hpp>
#include <cdhd/common/yaml_binding.hpp>
#include <cstdint>
#include <regex>
#include <string>
#include <string_view>

namespace cdhd::remote::detail {

inline constexpr const char* kNamePattern = "[A-Za-z0-9_][A-Za-z0-9_.-]{0,63}";

inline void require_name(const std::string& value, const std::string& field) {
  if (!std::regex_match(value, std::regex(kNamePattern))) {
    throw common::ConfigError(
        field, "'" + value + "' is not a topic prefix (" + std::string(kNamePattern) + ")");
  }
}

/// `stream_qos: spec | light` (as the master's dds.stream_qos) and its deprecated spelling
/// `light_qos: true | false` (kept for one version; check_deprecated_keys warns), into `light`.
inline void bind_stream_qos(common::YamlSchema& s, bool* light) {
  s.choice<bool>("stream_qos", light, {{"spec", false}, {"light", true}},
                 {.optional = true,
                  .doc = "1 kHz stream QoS: spec (cdhd.stream profiles) or light "
                         "(cdhd.stream.light; every peer must use the same)"});
  s.boolean("light_qos", light,
            {.optional = true, .doc = "deprecated (removed in the next version): stream_qos"});
}

/// After the schema read `text`: one warning when it used the deprecated `light_qos`, a
/// ConfigError when it gave both spellings (which one wins would be the file order's).
inline void check_deprecated_keys(const std::string& text, const std::string& origin) {
  const YAML::Node root = YAML::Load(text);
  if (!root.IsMap() || !root["light_qos"]) return;
  if (root["stream_qos"]) {
    throw common::ConfigError("light_qos",
                              "the deprecated spelling of stream_qos: give only "
                              "stream_qos");
  }
  spdlog::warn(
      "{}: light_qos is deprecated (removed in the next version): use stream_qos: "
      "light | spec",
      origin);
}

/// rate_hz and status_rate_hz (the same ranges as validate_rates checks).
inline void bind_rates(common::YamlSchema& s, double& rate_hz, double& status_rate_hz,
                       const char* status_doc) {
  s.number("rate_hz", &rate_hz,
           {.min = 100, .max = 4000, .unit = "Hz", .optional = true, .doc = "loop rate"});
  s.number("status_rate_hz", &status_rate_hz,
           {.min = 1, .max = 200, .unit = "Hz", .optional = true, .doc = status_doc});
}

/// The loop rate in [100, 4000] Hz, the status rate in [1, 200] Hz and not above it.
inline void validate_rates(double rate_hz, double status_rate_hz) {
  common::require_range("rate_hz", rate_hz, 100.0, 4000.0);
  common::require_range("status_rate_hz", status_rate_hz, 1.0, 200.0);
  if (status_rate_hz > rate_hz) {
    throw common::ConfigError("status_rate_hz", "must not exceed rate_hz");
  }
}

/// A node config from YAML `text`: the schema `bind(schema, config)` read (unknown keys,
/// ranges), the deprecated keys, then Config::validate() (the cross-field checks); errors
/// name the field.
template <class Config, class Bind>
Config parse_config(const std::string& text, const std::string& origin, Bind bind) {
  Config c;
  common::YamlSchema s;
  bind(s, c);
  s.read_text(text, origin);
  check_deprecated_keys(text, origin);
  c.validate();
  return c;
}

/// The key table of the schema `bind` makes (each key's type, range, default, description).
template <class Config, class Bind>
std::string describe_config(Bind bind) {
  Config c;
  common::YamlSchema s;
  bind(s, c);
  return s.describe();
}

/// device / robot / name and their ids (the mapper's top-level keys).
inline void bind_names(common::YamlSchema& s, std::string& device, std::string& robot,
                       std::string& name, std::uint32_t& device_id, std::uint32_t& robot_id) {
  s.text("device", &device,
         {.pattern = kNamePattern, .optional = true, .doc = "master device name (topic prefix)"});
  s.integer("device_id", &device_id,
            {.min = 0,
             .max = 4294967295LL,
             .optional = true,
             .doc = "accept only poses of this device id (0: derived from device)"});
  s.text("robot", &robot,
         {.pattern = kNamePattern, .optional = true, .doc = "robot name (topic prefix)"});
  s.integer("robot_id", &robot_id,
            {.min = 0,
             .max = 4294967295LL,
             .optional = true,
             .doc = "robot id on every robot sample (0: derived from robot)"});
  s.text("name", &name,
         {.pattern = kNamePattern, .optional = true, .doc = "node name (<name>/status)"});
}

}  // namespace cdhd::remote::detail
