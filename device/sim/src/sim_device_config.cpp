// The simulator's config section (device.sim), read through the table-driven YAML binding:
// one range and unit for every key. The SimDevice constructor then checks the relations
// (homing_timeout_s > homing_time_s, every scripted pose has a valid IPK).
#include <yaml-cpp/yaml.h>

#include <array>
#include <cstdint>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "cdhd/common/yaml_binding.hpp"
#include "cdhd/device/sim_device.hpp"

namespace cdhd::device {

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;
using Number = common::YamlSchema::Number;

/// One `inject` entry as written in the file.
struct InjectEntry {
  double at_s = 0.0;
  std::string fault;
  double duration_s = 0.001;  // frame_lost only
  bool has_duration = false;
};

/// One `script` waypoint as written in the file (degrees; buttons default to the previous).
struct WaypointEntry {
  double at_s = 0.0;
  std::array<double, 7> offset{};
  bool presence = true;
  bool clutch = false;
  bool has_presence = false;
  bool has_clutch = false;
};

/// The section in file units (degrees), converted to a SimDeviceConfig after reading.
struct Bound {
  SimDeviceConfig c;
  std::string motion = "hold";
  std::array<double, 7> centre{};
  std::array<double, 7> amplitude{};
  std::array<double, 7> frequency_hz{};
  std::array<double, 7> phase_deg{};
  bool centre_given = false;
  bool presence = true;
  bool clutch = false;
  std::vector<InjectEntry> inject;
  std::vector<WaypointEntry> script;
  bool script_given = false;
};

/// [x y z (mm), θx θy θz ρ (deg)] with one range for the lengths, one for the angles, one for ρ.
std::vector<Number> pose_ranges(Number mm, Number deg, Number rho_deg) {
  mm.unit = "mm";
  deg.unit = rho_deg.unit = "deg";
  return {mm, mm, mm, deg, deg, deg, rho_deg};
}

/// Which elements of a 7-list are written in degrees (and held in radians).
enum class Degrees { kNone, kAngles /* θx θy θz ρ */, kAll };

bool in_degrees(Degrees d, int i) {
  return d == Degrees::kAll || (d == Degrees::kAngles && i >= 3);
}

std::array<double, 7> to_file(const Vec7& v, Degrees d) {
  std::array<double, 7> out{};
  for (int i = 0; i < 7; ++i) out[i] = in_degrees(d, i) ? v[i] / kDeg : v[i];
  return out;
}

Vec7 from_file(const std::array<double, 7>& v, Degrees d) {
  Vec7 out;
  for (int i = 0; i < 7; ++i) out[i] = in_degrees(d, i) ? v[i] * kDeg : v[i];
  return out;
}

common::YamlSchema sim_schema(Bound& b, const std::string& where) {
  SimDeviceConfig& c = b.c;
  b.centre = to_file(c.centre, Degrees::kAngles);
  b.amplitude = to_file(c.amplitude, Degrees::kAngles);
  b.frequency_hz = to_file(c.frequency_hz, Degrees::kNone);
  b.phase_deg = to_file(c.phase, Degrees::kAll);
  b.presence = (c.buttons & kButtonPresence) != 0;
  b.clutch = (c.buttons & kButtonClutch) != 0;

  const auto seconds = [](double lo, double hi, const char* doc) {
    return Number{.min = lo, .max = hi, .unit = "s", .optional = true, .doc = doc};
  };
  const common::YamlSchema::Integer polls{
      .min = 1, .max = 100000, .unit = "polls", .optional = true};
  common::YamlSchema s(where);
  s.choice<std::string>("motion", &b.motion,
                        {{"hold", "hold"}, {"lissajous", "lissajous"}, {"script", "script"}},
                        {.optional = true,
                         .doc = "hold: stay at centre; lissajous: p_i(t) = "
                                "centre_i + amplitude_i sin(2π f_i t + phase_i); script: "
                                "through the `script` waypoints (minimum-jerk)"});
  s.numbers("centre", b.centre,
            pose_ranges({.min = -5000,
                         .max = 5000,
                         .optional = true,
                         .doc = "pose [x y z, θx θy θz ρ] of hold / the motion's centre; "
                                "default: the geometry's workspace centre",
                         .present = &b.centre_given},
                        {.min = -180, .max = 180}, {.min = 0, .max = 90}));
  s.numbers("amplitude", b.amplitude,
            pose_ranges({.min = 0, .max = 1000, .optional = true, .doc = "lissajous amplitude"},
                        {.min = 0, .max = 180}, {.min = 0, .max = 90}));
  {
    std::vector<Number> hz(7, Number{.min = 0, .max = 100, .unit = "Hz", .optional = true});
    s.numbers("frequency_hz", b.frequency_hz, hz);
    std::vector<Number> deg(7, Number{.min = -360, .max = 360, .unit = "deg", .optional = true});
    s.numbers("phase_deg", b.phase_deg, deg);
  }
  s.boolean("presence", &b.presence, {.optional = true, .doc = "the operator holds presence"});
  s.boolean("clutch", &b.clutch, {.optional = true, .doc = "the operator holds the clutch"});
  s.number("encoder_resolution_mm", &c.encoder_resolution_mm,
           {.min = 1e-6, .max = 1, .unit = "mm", .optional = true, .doc = "quantisation step"});
  s.number("noise_mm", &c.noise_mm,
           {.min = 0,
            .max = 10,
            .unit = "mm",
            .optional = true,
            .doc = "std of the Gaussian length noise"});
  s.integer("seed", &c.seed,
            {.min = 0, .max = std::numeric_limits<long long>::max(), .optional = true});
  s.number("period_s", &c.period_s, seconds(1e-4, 0.1, "read and write period"));
  s.number("max_tension_rate_n_s", &c.max_tension_rate_n_s,
           {.min = 1, .max = 1e6, .unit = "N/s", .optional = true, .doc = "reported in the spec"});
  s.boolean("homing_required", &c.homing_required,
            {.optional = true, .doc = "activation refused until a homing run"});
  s.number("homing_time_s", &c.homing_time_s, seconds(0, 60, "a homing run takes this long"));
  s.integer("activate_polls", &c.activate_polls, polls);
  s.integer("deactivate_polls", &c.deactivate_polls, polls);
  s.integer("clear_faults_polls", &c.clear_faults_polls, polls);
  s.number("activate_timeout_s", &c.activate_timeout_s, seconds(1e-3, 60, ""));
  s.number("deactivate_timeout_s", &c.deactivate_timeout_s, seconds(1e-3, 60, ""));
  s.number("homing_timeout_s", &c.homing_timeout_s,
           seconds(1e-3, 120, "must exceed homing_time_s"));
  s.number("clear_faults_timeout_s", &c.clear_faults_timeout_s, seconds(1e-3, 60, ""));
  s.list("inject", &b.inject,
         [](common::YamlSchema& item, InjectEntry& e) {
           item.number("at_s", &e.at_s,
                       {.min = 0, .max = 86400, .unit = "s", .doc = "since the first read"});
           item.choice<std::string>("fault", &e.fault,
                                    {{"drive", "drive"},
                                     {"bus_off", "bus_off"},
                                     {"communication", "communication"},
                                     {"frame_lost", "frame_lost"}});
           item.number("duration_s", &e.duration_s,
                       {.min = 0,
                        .max = 60,
                        .unit = "s",
                        .optional = true,
                        .doc = "frame_lost only: frames lost this long",
                        .present = &e.has_duration});
         },
         {.max_size = 64, .optional = true, .doc = "scripted faults"});
  s.list("script", &b.script,
         [](common::YamlSchema& item, WaypointEntry& w) {
           item.number("at_s", &w.at_s,
                       {.min = 0,
                        .max = 86400,
                        .unit = "s",
                        .doc = "since the first read; strictly increasing"});
           item.numbers("offset", w.offset,
                        pose_ranges({.min = -1000,
                                     .max = 1000,
                                     .doc = "[x y z, θx θy θz ρ] from centre, reached at at_s "
                                            "with zero velocity (minimum-jerk in between)"},
                                    {.min = -180, .max = 180}, {.min = -90, .max = 90}));
           item.boolean("presence", &w.presence,
                        {.optional = true,
                         .doc = "from at_s on (default: the waypoint before's, the section's "
                                "for the first)",
                         .present = &w.has_presence});
           item.boolean("clutch", &w.clutch,
                        {.optional = true,
                         .doc = "from at_s on (default: as presence)",
                         .present = &w.has_clutch});
         },
         {.min_size = 2,
          .max_size = 256,
          .optional = true,
          .doc = "motion: script: the operator session's waypoints",
          .present = &b.script_given});
  s.number("script_repeat_s", &b.c.script_repeat_s,
           {.min = 0,
            .max = 86400,
            .unit = "s",
            .optional = true,
            .doc = "motion: script: 0 holds the last waypoint after the script's end; a period "
                   "after the last waypoint repeats the session (the hand returns to the "
                   "first waypoint by minimum jerk between the last waypoint and the period)"});
  return s;
}

/// The constructor names fields "sim.<key>": re-prefix them with `where`.
std::string reprefix(const std::string& field, const std::string& where) {
  const std::string sim = "sim.";
  return field.rfind(sim, 0) == 0 ? where + "." + field.substr(sim.size()) : field;
}
}  // namespace

std::string sim_config_keys(const std::string& where) {
  Bound b;
  return sim_schema(b, where).describe();
}

SimDeviceConfig parse_sim_config(const YAML::Node& n, const std::string& where) {
  Bound b;
  if (!n || n.IsNull()) return b.c;
  const common::YamlSchema s = sim_schema(b, where);
  s.read(n, where);
  SimDeviceConfig c = b.c;
  c.motion = b.motion == "lissajous" ? SimMotion::kLissajous
             : b.motion == "script"  ? SimMotion::kScript
                                     : SimMotion::kHold;
  if (c.motion == SimMotion::kScript && !b.script_given)
    throw ConfigError(where + ".script", "required for motion: script");
  if (c.motion != SimMotion::kScript && b.script_given)
    throw ConfigError(where + ".script", "only for motion: script");
  if (b.centre_given) c.centre_from_geometry = false;
  c.centre = from_file(b.centre, Degrees::kAngles);
  c.amplitude = from_file(b.amplitude, Degrees::kAngles);
  c.frequency_hz = from_file(b.frequency_hz, Degrees::kNone);
  c.phase = from_file(b.phase_deg, Degrees::kAll);
  c.buttons =
      (b.presence ? kButtonPresence : kButtonNone) | (b.clutch ? kButtonClutch : kButtonNone);
  c.script.clear();
  std::uint32_t buttons = c.buttons;
  for (std::size_t i = 0; i < b.script.size(); ++i) {
    const WaypointEntry& e = b.script[i];
    if (i > 0 && !(e.at_s > b.script[i - 1].at_s)) {
      throw ConfigError(where + ".script[" + std::to_string(i) + "].at_s",
                        "must be later than the waypoint before");
    }
    if (e.has_presence) {
      buttons = e.presence ? (buttons | kButtonPresence) : (buttons & ~kButtonPresence);
    }
    if (e.has_clutch) buttons = e.clutch ? (buttons | kButtonClutch) : (buttons & ~kButtonClutch);
    c.script.push_back({e.at_s, from_file(e.offset, Degrees::kAngles), buttons});
  }
  c.inject.clear();
  for (std::size_t i = 0; i < b.inject.size(); ++i) {
    const InjectEntry& e = b.inject[i];
    const std::string at = where + ".inject[" + std::to_string(i) + "]";
    SimFaultEvent ev;
    ev.at_s = e.at_s;
    if (e.fault == "drive") {
      ev.faults = kFaultDrive;
    } else if (e.fault == "bus_off") {
      ev.faults = kFaultBusOff;
    } else if (e.fault == "communication") {
      ev.faults = kFaultCommunication;
    } else {
      ev.frames_lost_s = e.duration_s;
    }
    if (e.has_duration && e.fault != "frame_lost")
      throw ConfigError(at + ".duration_s", "only for fault: frame_lost");
    c.inject.push_back(ev);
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
