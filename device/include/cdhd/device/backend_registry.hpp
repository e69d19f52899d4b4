#pragma once
// Device backends by name. A device URI is "<backend>[:<address>]": the scheme before the
// first ':' selects the backend, the rest is its address ("sim", "can:udp://127.0.0.1:5000",
// "can:socketcan:can0"). Each backend parses its own config section (`device.<backend>` in
// the master's YAML) and names its fields in ConfigError ("device.sim.noise_mm").
//
// The simulator is registered built in as `sim`. Everything here is configure time (may
// allocate, throws); the registry is guarded by a mutex, so backends may register from any
// thread before the loop starts.

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "cdhd/device/device_interface.hpp"

namespace YAML {
class Node;
}

namespace cdhd::device {

/// "can:socketcan:can0" -> {"can", "socketcan:can0"}; "sim" -> {"sim", ""}.
struct DeviceUri {
  std::string backend;
  std::string address;
};
/// Splits a URI (throws ConfigError("device.backend") when the backend name is empty).
DeviceUri parse_device_uri(const std::string& uri);

/// What a backend factory gets.
struct BackendContext {
  const std::string& address;  // the URI after the backend name ("" when none)
  const YAML::Node& config;    // the backend's own section; a null/undefined node: defaults
  const Geometry& geometry;
  const std::string& field;  // "device.<backend>": the prefix of ConfigError fields
};
/// Makes a device (not configured yet) or throws ConfigError naming the field.
using BackendFactory = std::function<std::unique_ptr<Device>(const BackendContext&)>;

/// Adds a backend. Throws std::invalid_argument when `name` is empty, contains ':', or is
/// taken, or when `factory` is empty.
void register_backend(const std::string& name, BackendFactory factory);
/// Removes a backend (for tests); false when it was not registered. `sim` can be removed too.
bool unregister_backend(const std::string& name);
/// The registered backend names, sorted.
[[nodiscard]] std::vector<std::string> registered_backends();

/// Makes the device `uri` names with its config section. The device is NOT configured:
/// call `configure()` next (still configure time). Throws ConfigError: ("device.backend")
/// for an unknown backend, listing the registered ones; the backend's own errors name
/// their field under "device.<backend>".
[[nodiscard]] std::unique_ptr<Device> make_device(const std::string& uri,
                                                  const YAML::Node& backend_config,
                                                  const Geometry& geometry);

}  // namespace cdhd::device
