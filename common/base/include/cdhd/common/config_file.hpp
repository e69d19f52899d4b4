#pragma once
// Configure-time pieces every node's YAML config shares: reading the file, and the
// `realtime` section of a node's loop thread. Allocates, throws ConfigError.

#include <string>

#include "cdhd/common/realtime.hpp"
#include "cdhd/common/yaml_binding.hpp"

namespace cdhd::common {

/// The whole text of a config file; ConfigError(path, "cannot open the <what> file").
std::string read_config_file(const std::string& path, const std::string& what);

/// Binds the keys of a `realtime:` section (priority, lock_memory, cpu, spin_us,
/// isolate_cpu) to `options`, every key optional with its range.
void bind_realtime_options(YamlSchema& section, RealtimeOptions& options);

}  // namespace cdhd::common
