#pragma once
// Configure-time helpers shared by the mapper and the robot nodes (private to cdhd_remote).

#include <cdhd/common/config_error.hpp>
#include <cdhd/common/config_file.hpp>
#include <cdhd/common/dds.hpp>
#include <cdhd/common/realtime.hpp>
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

/// The 1 kHz stream profiles, specified or light (readers then count deadlines in software).
struct StreamProfiles {
  explicit StreamProfiles(bool light)
      : light(light),
        writer(light ? common::topics::kLightStreamWriterProfile
                     : common::topics::kRobotServoCp.writer_profile),
        reader(light ? common::topics::kLightStreamReaderProfile
                     : common::topics::kRobotServoCp.reader_profile) {}
  template <typename Wire>
  common::ReaderOptions<Wire> reader_options() const {
    common::ReaderOptions<Wire> o;
    if (light) o.deadline = common::topics::kStreamDeadline;
    return o;
  }
  bool light;
  std::string_view writer;
  std::string_view reader;
};

}  // namespace cdhd::remote::detail
