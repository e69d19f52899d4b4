// The simulator's config section (device.sim), parsed with yaml-cpp directly.
#include <yaml-cpp/yaml.h>

#include <string>

#include "cdhd/device/sim_device.hpp"

namespace cdhd::device {

namespace {
constexpr double kDegToRad = 3.14159265358979323846 / 180.0;

void allow_only(const YAML::Node& node, const std::string& where,
                std::initializer_list<const char*> keys) {
  if (!node.IsMap()) throw ConfigError(where, "must be a mapping");
  for (const auto& kv : node) {
    const auto key = kv.first.as<std::string>();
    bool known = false;
    for (const char* k : keys) known = known || key == k;
    if (!known) throw ConfigError(where + "." + key, "unknown key");
  }
}

template <typename T>
void read(const YAML::Node& node, const char* key, const std::string& where, T& out) {
  const YAML::Node v = node[key];
  if (!v) return;
  try {
    out = v.as<T>();
  } catch (const YAML::Exception&) {
    throw ConfigError(where + "." + key, "has the wrong type");
  }
}

Vec7 read_vec7(const YAML::Node& node, const char* key, const std::string& where,
               const Vec7& fallback, bool angles_in_degrees) {
  const YAML::Node v = node[key];
  if (!v) return fallback;
  if (!v.IsSequence() || v.size() != 7) {
    throw ConfigError(where + "." + key,
                      angles_in_degrees
                          ? "must be a list of 7 numbers [x y z (mm), θx θy θz ρ (deg)]"
                          : "must be a list of 7 numbers");
  }
  Vec7 out;
  for (int i = 0; i < 7; ++i) {
    try {
      out[i] = v[i].as<double>();
    } catch (const YAML::Exception&) {
      throw ConfigError(where + "." + key + "[" + std::to_string(i) + "]", "must be a number");
    }
    if (angles_in_degrees && i >= 3) out[i] *= kDegToRad;
  }
  return out;
}

SimFaultEvent parse_event(const YAML::Node& n, const std::string& where) {
  allow_only(n, where, {"at_s", "fault", "duration_s"});
  SimFaultEvent e;
  if (!n["at_s"]) throw ConfigError(where + ".at_s", "is required");
  read(n, "at_s", where, e.at_s);
  std::string fault;
  read(n, "fault", where, fault);
  if (fault == "drive") {
    e.faults = kFaultDrive;
  } else if (fault == "bus_off") {
    e.faults = kFaultBusOff;
  } else if (fault == "communication") {
    e.faults = kFaultCommunication;
  } else if (fault == "frame_lost") {
    e.frames_lost_s = 0.001;
    read(n, "duration_s", where, e.frames_lost_s);
  } else {
    throw ConfigError(where + ".fault",
                      "must be drive, bus_off, communication or frame_lost, not '" + fault + "'");
  }
  if (n["duration_s"] && fault != "frame_lost") {
    throw ConfigError(where + ".duration_s", "only for fault: frame_lost");
  }
  return e;
}

/// The constructor names fields "sim.<key>": re-prefix them with `where`.
std::string reprefix(const std::string& field, const std::string& where) {
  const std::string sim = "sim.";
  return field.rfind(sim, 0) == 0 ? where + "." + field.substr(sim.size()) : field;
}
}  // namespace

SimDeviceConfig parse_sim_config(const YAML::Node& n, const std::string& where) {
  SimDeviceConfig c;
  if (!n || n.IsNull()) return c;
  allow_only(n, where,
             {"motion",
              "centre",
              "amplitude",
              "frequency_hz",
              "phase_deg",
              "presence",
              "clutch",
              "encoder_resolution_mm",
              "noise_mm",
              "seed",
              "period_s",
              "max_tension_rate_n_s",
              "homing_required",
              "homing_time_s",
              "activate_polls",
              "deactivate_polls",
              "clear_faults_polls",
              "activate_timeout_s",
              "deactivate_timeout_s",
              "homing_timeout_s",
              "clear_faults_timeout_s",
              "inject"});
  std::string motion = "hold";
  read(n, "motion", where, motion);
  if (motion == "hold") {
    c.motion = SimMotion::kHold;
  } else if (motion == "lissajous") {
    c.motion = SimMotion::kLissajous;
  } else {
    throw ConfigError(where + ".motion", "must be 'hold' or 'lissajous', not '" + motion + "'");
  }
  if (n["centre"]) {
    c.centre_from_geometry = false;
    c.centre = read_vec7(n, "centre", where, c.centre, true);
  }
  c.amplitude = read_vec7(n, "amplitude", where, c.amplitude, true);
  c.frequency_hz = read_vec7(n, "frequency_hz", where, c.frequency_hz, false);
  Vec7 phase_deg = c.phase / kDegToRad;
  phase_deg = read_vec7(n, "phase_deg", where, phase_deg, false);
  c.phase = phase_deg * kDegToRad;
  bool presence = true, clutch = false;
  read(n, "presence", where, presence);
  read(n, "clutch", where, clutch);
  c.buttons = (presence ? kButtonPresence : kButtonNone) | (clutch ? kButtonClutch : kButtonNone);
  read(n, "encoder_resolution_mm", where, c.encoder_resolution_mm);
  read(n, "noise_mm", where, c.noise_mm);
  read(n, "seed", where, c.seed);
  read(n, "period_s", where, c.period_s);
  read(n, "max_tension_rate_n_s", where, c.max_tension_rate_n_s);
  read(n, "homing_required", where, c.homing_required);
  read(n, "homing_time_s", where, c.homing_time_s);
  read(n, "activate_polls", where, c.activate_polls);
  read(n, "deactivate_polls", where, c.deactivate_polls);
  read(n, "clear_faults_polls", where, c.clear_faults_polls);
  read(n, "activate_timeout_s", where, c.activate_timeout_s);
  read(n, "deactivate_timeout_s", where, c.deactivate_timeout_s);
  read(n, "homing_timeout_s", where, c.homing_timeout_s);
  read(n, "clear_faults_timeout_s", where, c.clear_faults_timeout_s);
  if (const YAML::Node inject = n["inject"]) {
    if (!inject.IsSequence()) throw ConfigError(where + ".inject", "must be a list");
    for (std::size_t i = 0; i < inject.size(); ++i) {
      c.inject.push_back(parse_event(inject[i], where + ".inject[" + std::to_string(i) + "]"));
    }
  }
  return c;
}

std::unique_ptr<Device> make_sim_device(const YAML::Node& section, const Geometry& geometry,
                                        const std::string& where) {
  const SimDeviceConfig c = parse_sim_config(section, where);
  try {
    return std::make_unique<SimDevice>(geometry, c);
  } catch (const ConfigError& e) {
    throw ConfigError(reprefix(e.field(), where), e.reason());
  }
}

}  // namespace cdhd::device
