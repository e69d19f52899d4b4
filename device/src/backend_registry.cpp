// The registry of device backends, with the simulator built in.
#include "cdhd/device/backend_registry.hpp"

#include <yaml-cpp/yaml.h>

#include <map>
#include <mutex>
#include <stdexcept>

#include "cdhd/device/can_device.hpp"
#include "cdhd/device/sim_device.hpp"

namespace cdhd::device {

namespace {
struct Registry {
  std::mutex mutex;
  std::map<std::string, BackendFactory> factories;
};

Registry& registry() {
  static Registry* r = [] {
    auto* reg = new Registry;  // never destroyed: backends may be made during static teardown
    reg->factories.emplace("sim", [](const BackendContext& c) {
      if (!c.address.empty()) {
        throw ConfigError("device.backend",
                          "the sim backend takes no address ('sim', not 'sim:" + c.address + "')");
      }
      return make_sim_device(c.config, c.geometry, c.field);
    });
    // CANopen CiA 402 drives on a CAN bus: can:udp://host:port, can:socketcan:can0.
    reg->factories.emplace("can", [](const BackendContext& c) {
      return make_can_device(c.address, c.config, c.geometry, c.field);
    });
    return reg;
  }();
  return *r;
}
}  // namespace

DeviceUri parse_device_uri(const std::string& uri) {
  const auto colon = uri.find(':');
  DeviceUri u;
  u.backend = uri.substr(0, colon);
  if (colon != std::string::npos) u.address = uri.substr(colon + 1);
  if (u.backend.empty()) {
    throw ConfigError("device.backend", "'" + uri + "' names no backend (e.g. 'sim')");
  }
  return u;
}

// A bad name or factory is a broken precondition of the stack's own code (backends register
// in code, not from input): it stays a std::invalid_argument (a std::logic_error).
void register_backend(const std::string& name, BackendFactory factory) {
  if (name.empty() || name.find(':') != std::string::npos) {
    throw std::invalid_argument("device backend name '" + name + "' must be non-empty, no ':'");
  }
  if (!factory) throw std::invalid_argument("device backend '" + name + "' has no factory");
  Registry& r = registry();
  const std::lock_guard lock(r.mutex);
  if (!r.factories.emplace(name, std::move(factory)).second) {
    throw std::invalid_argument("device backend '" + name + "' is already registered");
  }
}

bool unregister_backend(const std::string& name) {
  Registry& r = registry();
  const std::lock_guard lock(r.mutex);
  return r.factories.erase(name) != 0;
}

std::vector<std::string> registered_backends() {
  Registry& r = registry();
  const std::lock_guard lock(r.mutex);
  std::vector<std::string> names;
  for (const auto& kv : r.factories) names.push_back(kv.first);
  return names;  // std::map: sorted
}

std::unique_ptr<Device> make_device(const std::string& uri, const YAML::Node& backend_config,
                                    const Geometry& geometry) {
  const DeviceUri u = parse_device_uri(uri);
  BackendFactory factory;
  {
    Registry& r = registry();
    const std::lock_guard lock(r.mutex);
    const auto it = r.factories.find(u.backend);
    if (it != r.factories.end()) factory = it->second;
  }
  if (!factory) {
    std::string known;
    for (const std::string& n : registered_backends()) known += (known.empty() ? "" : ", ") + n;
    throw ConfigError("device.backend", "unknown backend '" + u.backend +
                                            "'; registered: " + (known.empty() ? "none" : known));
  }
  const std::string field = "device." + u.backend;
  std::unique_ptr<Device> device =
      factory(BackendContext{u.address, backend_config, geometry, field});
  if (!device) throw ConfigError("device.backend", "backend '" + u.backend + "' made no device");
  return device;
}

}  // namespace cdhd::device
