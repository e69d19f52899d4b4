// YAML configuration of the master process.
#include "cdhd/master/config.hpp"
#include "cdhd/common/deploy_paths.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <sstream>

namespace cdhd::master {

using device::ConfigError;

namespace {
constexpr double kDegToRad = 3.14159265358979323846 / 180.0;

void allow_only(const YAML::Node& node, const std::string& where,
                std::initializer_list<const char*> keys) {
  if (!node) return;
  if (!node.IsMap()) throw ConfigError(where, "must be a mapping");
  for (const auto& kv : node) {
    const auto key = kv.first.as<std::string>();
    bool known = false;
    for (const char* k : keys) known = known || key == k;
    if (!known) throw ConfigError(where.empty() ? key : where + "." + key, "unknown key");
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

device::Vec7 read_vec7(const YAML::Node& node, const char* key, const std::string& where,
                       const device::Vec7& fallback, bool angles_in_degrees) {
  const YAML::Node v = node[key];
  if (!v) return fallback;
  if (!v.IsSequence() || v.size() != 7) {
    throw ConfigError(where + "." + key, angles_in_degrees ? "must be a list of 7 numbers [x y z (mm), θx θy θz ρ (deg)]" : "must be a list of 7 numbers");
  }
  device::Vec7 out;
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

device::WrenchDefinition parse_wrench(const std::string& s) {
  if (s == "whole_hand") return device::WrenchDefinition::kWholeHand;
  if (s == "paper") return device::WrenchDefinition::kPaper;
  throw ConfigError("loop.wrench", "must be 'whole_hand' or 'paper', not '" + s + "'");
}

void parse_loop(const YAML::Node& n, LoopConfig& c) {
  allow_only(n, "loop", {"rate_hz", "status_rate_hz", "fault_hold_s", "max_cable_speed_mm_s",
                         "max_dpk_residual_mm", "velocity_cutoff_hz", "pause_on_presence_lost",
                         "dpk_max_iterations", "wrench"});
  if (!n) return;
  read(n, "rate_hz", "loop", c.rate_hz);
  read(n, "status_rate_hz", "loop", c.status_rate_hz);
  read(n, "fault_hold_s", "loop", c.fault_hold_s);
  read(n, "max_cable_speed_mm_s", "loop", c.max_cable_speed_mm_s);
  read(n, "max_dpk_residual_mm", "loop", c.max_dpk_residual_mm);
  read(n, "velocity_cutoff_hz", "loop", c.velocity_cutoff_hz);
  read(n, "pause_on_presence_lost", "loop", c.pause_on_presence_lost);
  read(n, "dpk_max_iterations", "loop", c.dpk.max_iterations);
  std::string wrench = "whole_hand";
  read(n, "wrench", "loop", wrench);
  c.wrench = parse_wrench(wrench);
  c.dpk.wrench = c.wrench;
}

void parse_sources(const YAML::Node& n, LoopConfig& c) {
  if (!n) return;
  if (!n.IsSequence()) throw ConfigError("sources", "must be a list of force sources");
  c.sources.clear();
  for (std::size_t i = 0; i < n.size(); ++i) {
    const std::string where = "sources[" + std::to_string(i) + "]";
    const YAML::Node s = n[i];
    allow_only(s, where, {"name", "id", "gain", "max_force_n", "max_moment_nm", "max_grasp_nm",
                          "reject_force_n", "reject_moment_nm", "reject_grasp_nm", "fade_out_s",
                          "fade_in_s", "stale_after_s"});
    SourceConfig sc;
    if (!s["name"]) throw ConfigError(where + ".name", "is required");
    if (!s["id"]) throw ConfigError(where + ".id", "is required");
    read(s, "name", where, sc.name);
    read(s, "id", where, sc.id);
    read(s, "gain", where, sc.gain);
    read(s, "max_force_n", where, sc.max_force_n);
    read(s, "max_moment_nm", where, sc.max_moment_nm);
    read(s, "max_grasp_nm", where, sc.max_grasp_nm);
    read(s, "reject_force_n", where, sc.reject_force_n);
    read(s, "reject_moment_nm", where, sc.reject_moment_nm);
    read(s, "reject_grasp_nm", where, sc.reject_grasp_nm);
    read(s, "fade_out_s", where, sc.fade_out_s);
    read(s, "fade_in_s", where, sc.fade_in_s);
    read(s, "stale_after_s", where, sc.stale_after_s);
    c.sources.push_back(sc);
  }
}

void parse_sim(const YAML::Node& n, device::SimDeviceConfig& c) {
  allow_only(n, "device.sim", {"motion", "centre", "amplitude", "frequency_hz", "phase_deg",
                               "encoder_resolution_mm", "noise_mm", "seed", "presence"});
  if (!n) return;
  std::string motion = "hold";
  read(n, "motion", "device.sim", motion);
  if (motion == "hold") {
    c.motion = device::SimMotion::kHold;
  } else if (motion == "lissajous") {
    c.motion = device::SimMotion::kLissajous;
  } else {
    throw ConfigError("device.sim.motion", "must be 'hold' or 'lissajous', not '" + motion + "'");
  }
  if (n["centre"]) {
    c.centre_from_geometry = false;
    c.centre = read_vec7(n, "centre", "device.sim", c.centre, true);
  }
  c.amplitude = read_vec7(n, "amplitude", "device.sim", c.amplitude, true);
  c.frequency_hz = read_vec7(n, "frequency_hz", "device.sim", c.frequency_hz, false);
  device::Vec7 phase_deg = c.phase / kDegToRad;
  phase_deg = read_vec7(n, "phase_deg", "device.sim", phase_deg, false);
  c.phase = phase_deg * kDegToRad;
  read(n, "encoder_resolution_mm", "device.sim", c.encoder_resolution_mm);
  read(n, "noise_mm", "device.sim", c.noise_mm);
  read(n, "seed", "device.sim", c.seed);
  bool presence = true;
  read(n, "presence", "device.sim", presence);
  c.buttons = presence ? device::kButtonPresence : device::kButtonNone;
}
}  // namespace

MasterConfig parse_master_config(const std::string& yaml_text, const std::string& origin) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(origin, std::string("not valid YAML: ") + e.what());
  }
  MasterConfig c;
  if (!root || root.IsNull()) return c;
  allow_only(root, "", {"loop", "realtime", "device", "dds", "sources", "enable_on_start"});
  parse_loop(root["loop"], c.loop);
  const YAML::Node rt = root["realtime"];
  allow_only(rt, "realtime", {"priority", "lock_memory", "cpu", "spin_us", "isolate_cpu"});
  if (rt) {
    read(rt, "priority", "realtime", c.realtime.priority);
    read(rt, "lock_memory", "realtime", c.realtime.lock_memory);
    read(rt, "cpu", "realtime", c.realtime.cpu);
    read(rt, "spin_us", "realtime", c.realtime.spin_us);
    read(rt, "isolate_cpu", "realtime", c.realtime.isolate_cpu);
    if (c.realtime.spin_us < 0 || c.realtime.spin_us > 500) {
      throw ConfigError("realtime.spin_us", "must be in [0, 500]");
    }
    if (c.realtime.priority < 0 || c.realtime.priority > 99) {
      throw ConfigError("realtime.priority", "must be in [0, 99]");
    }
  }
  const YAML::Node dev = root["device"];
  allow_only(dev, "device", {"backend", "geometry", "sim"});
  if (dev) {
    read(dev, "backend", "device", c.device_backend);
    read(dev, "geometry", "device", c.geometry);
    parse_sim(dev["sim"], c.sim);
  }
  const YAML::Node dds = root["dds"];
  allow_only(dds, "dds", {"profiles_file", "participant_profile", "device_name", "stream_qos"});
  if (dds) {
    read(dds, "profiles_file", "dds", c.dds.profiles_file);
    read(dds, "participant_profile", "dds", c.dds.participant_profile);
    read(dds, "device_name", "dds", c.dds.device_name);
    if (c.dds.device_name.empty()) throw ConfigError("dds.device_name", "must not be empty");
    read(dds, "stream_qos", "dds", c.dds.stream_qos);
    if (c.dds.stream_qos != "spec" && c.dds.stream_qos != "light")
      throw ConfigError("dds.stream_qos", "must be spec or light");
  }
  parse_sources(root["sources"], c.loop);
  read(root, "enable_on_start", "", c.enable_on_start);
  validate(c.loop);
  return c;
}

MasterConfig load_master_config(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path, "cannot open the master config file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_master_config(ss.str(), path);
}

std::string shipped_master_config(const std::string& file_name) {
  return common::deploy_file("master/" + file_name);
}

device::Geometry load_master_geometry(const MasterConfig& config) {
  if (std::filesystem::exists(config.geometry)) return device::load_geometry(config.geometry);
  return device::load_geometry(device::shipped_config(config.geometry));
}

std::unique_ptr<device::Device> make_device(const MasterConfig& config, const device::Geometry& g) {
  if (config.device_backend == "sim") return std::make_unique<device::SimDevice>(g, config.sim);
  throw ConfigError("device.backend", "unknown backend '" + config.device_backend +
                                          "' (available: sim)");
}

}  // namespace cdhd::master
