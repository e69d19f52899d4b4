#pragma once
// Configure-time pieces every node's YAML config shares: reading the file, and the
// `realtime` section of a node's loop thread. Allocates, throws ConfigError.

#include <string>

#include "cdhd/common/realtime.hpp"
#include "cdhd/common/yaml_binding.hpp"

namespace cdhd::common {

/// The whole text of a config file; ConfigError(path, "cannot open the <what> file").
std::string read_config_file(const std::string& path, const std::string& what);

/// Binds the keys of a `realtime:` section (priority, dds_priority, lock_memory, cpu,
/// spin_us, isolate_cpu) to `options`, every key optional with its range.
void bind_realtime_options(YamlSchema& section, RealtimeOptions& options);

/// What the single-key ranges cannot state: cpu one this process may run on (else
/// ConfigError("<section>.cpu", why and the CPUs available)), and dds_priority below priority
/// when the loop is SCHED_FIFO (priority > 0), so that the loop thread preempts the DDS
/// threads (else ConfigError("<section>.dds_priority", why)).
void validate_realtime_options(const RealtimeOptions& options,
                               const std::string& section = "realtime");

}  // namespace cdhd::common
