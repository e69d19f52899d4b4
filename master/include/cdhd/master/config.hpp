#pragma once
// Configuration of the master process, loaded from YAML (deploy/master/master.yaml).
// Loading may allocate and throw common::ConfigError naming the field and the reason;
// unknown keys are errors too (a typo must not silently fall back to a default).

#include <yaml-cpp/yaml.h>

#include <cstdint>
#include <map>
#include <memory>
#include <string>

#include "cdhd/common/realtime.hpp"
#include "cdhd/device/backend_registry.hpp"
#include "cdhd/device/device_interface.hpp"
#include "cdhd/master/haptic_loop.hpp"
#include "cdhd/master/run_verdict.hpp"

namespace cdhd::master {

struct DdsConfig {
  std::string profiles_file;         // Fast DDS XML profiles ("" : the shipped default)
  std::string participant_profile;   // participant profile name ("" : the DDS layer's default)
  std::string device_name = "cdhd";  // topic prefix <dev>/measured_cp ...
  /// 1 kHz stream QoS: "spec" (DDS deadline + manual liveliness on the wire) or "light"
  /// (no DDS timers, the reader layer enforces the 2 ms deadline; ~3x lower round trip on
  /// Fast DDS 2.9, but a peer must use the light profiles too). See docs/dds.md.
  std::string stream_qos = "spec";
  /// Stamped on every sample the master publishes; state commands must carry it. One master
  /// per device. 0: derived from device_name (device_id_for()); configured: [1, 2^32-1].
  std::uint32_t device_id = 0;
};

/// The default device id of a device name: its 32-bit FNV-1a hash (1 if that is 0).
using common::msg::device_id_for;
/// config.device_id, or device_id_for(config.device_name) when it is 0. Never 0.
std::uint32_t effective_device_id(const DdsConfig& config) noexcept;

struct MasterConfig {
  LoopConfig loop;
  common::RealtimeOptions realtime;
  std::string device_backend = "sim";     // a device URI: "sim" (the simulated device), ...
  std::string geometry = "default.yaml";  // a path, or the name of a shipped device config
  std::map<std::string, YAML::Node> backend_sections;  // device.<backend>: parsed by the backend
  DdsConfig dds;
  RunBudgets budgets;  // the run's verdict (budgets: section; run_verdict.hpp)
  bool enable_on_start = false;
};

/// Parses YAML text; `origin` names the source in errors. Every key has a range and a unit
/// (master_config_keys()); unknown and duplicate keys, an empty or comment-only text and
/// out-of-range values are errors. Ends with validate(MasterConfig).
MasterConfig parse_master_config(const std::string& yaml_text,
                                 const std::string& origin = "<string>");
/// The relations the single-key ranges cannot state (status_rate_hz <= rate_hz,
/// velocity_cutoff_hz <= rate_hz / 2, fades of at least 4 loop periods, hold_s of at
/// least 2 loop periods), then validate(LoopConfig). Call it again after overriding values
/// (command-line options).
void validate(const MasterConfig& config);
/// Markdown table of the master config keys: key, type, range, unit, default, description.
std::string master_config_keys();
/// Loads a YAML file.
MasterConfig load_master_config(const std::string& path);
/// Path of the master config shipped under deploy/master.
std::string shipped_master_config(const std::string& file_name = "master.yaml");

/// Resolves `geometry` (path, or a shipped config name) and loads it.
device::Geometry load_master_geometry(const MasterConfig& config);
/// Creates and configures the device backend the config selects (backend registry; throws
/// ConfigError for an unknown backend or a bad backend section).
std::unique_ptr<device::Device> make_device(const MasterConfig& config, const device::Geometry& g);

}  // namespace cdhd::master
