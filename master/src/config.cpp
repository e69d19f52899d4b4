// YAML configuration of the master process.
#include "cdhd/master/config.hpp"
#include "cdhd/common/deploy_paths.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <sstream>

namespace cdhd::master {

using device::ConfigError;

namespace {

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

device::WrenchDefinition parse_wrench(const std::string& s) {
  if (s == "whole-hand") return device::WrenchDefinition::kWholeHand;
  if (s == "paper") return device::WrenchDefinition::kPaper;
  throw ConfigError("loop.wrench", "must be 'whole-hand' or 'paper', not '" + s + "'");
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
  std::string wrench = "whole-hand";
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
  if (dev) {
    read(dev, "backend", "device", c.device_backend);
    read(dev, "geometry", "device", c.geometry);
    // Every other key of `device` is a backend's own section, parsed by that backend.
    for (const auto& kv : dev) {
      const std::string key = kv.first.as<std::string>();
      if (key != "backend" && key != "geometry") c.backend_sections[key] = YAML::Clone(kv.second);
    }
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
  const std::string backend = device::parse_device_uri(config.device_backend).backend;
  for (const auto& [name, section] : config.backend_sections) {
    const std::vector<std::string> known = device::registered_backends();
    if (name != backend && std::find(known.begin(), known.end(), name) == known.end()) {
      throw ConfigError("device." + name, "unknown device section (not a registered backend)");
    }
  }
  const auto it = config.backend_sections.find(backend);
  const YAML::Node section = it != config.backend_sections.end() ? it->second : YAML::Node();
  std::unique_ptr<device::Device> device = device::make_device(config.device_backend, section, g);
  device->configure();
  return device;
}

}  // namespace cdhd::master
