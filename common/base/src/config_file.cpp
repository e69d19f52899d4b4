// Shared configure-time helpers of the nodes' YAML configs.
#include "cdhd/common/config_file.hpp"

#include <fstream>
#include <sstream>

#include "cdhd/common/config_error.hpp"

namespace cdhd::common {

std::string read_config_file(const std::string& path, const std::string& what) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path, "cannot open the " + what + " file");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void bind_realtime_options(YamlSchema& r, RealtimeOptions& o) {
  r.integer("priority", &o.priority,
            {.min = 0,
             .max = 99,
             .optional = true,
             .doc = "SCHED_FIFO priority of the loop thread (0: normal scheduling)"});
  r.integer("dds_priority", &o.dds_priority,
            {.min = 0,
             .max = 98,
             .optional = true,
             .doc = "SCHED_FIFO priority of every DDS thread (Fast DDS's, the publisher "
                    "threads; 0: normal scheduling); below priority when that is > 0"});
  r.boolean("lock_memory", &o.lock_memory, {.optional = true, .doc = "mlockall"});
  r.integer("cpu", &o.cpu,
            {.min = -1,
             .max = 1023,
             .optional = true,
             .doc = "pin the loop thread to this CPU (-1: no pinning)"});
  r.integer("spin_us", &o.spin_us,
            {.min = 0,
             .max = 500,
             .unit = "µs",
             .optional = true,
             .doc = "sleep until this long before each period, then spin (0: sleep only)"});
  r.boolean("isolate_cpu", &o.isolate_cpu,
            {.optional = true, .doc = "keep every other thread of the process off that CPU"});
}

void validate_realtime_options(const RealtimeOptions& o, const std::string& section) {
  if (o.cpu >= 0 && !cpu_allowed(o.cpu)) {
    throw ConfigError(section + ".cpu", "CPU " + std::to_string(o.cpu) +
                                            " is not available to this process (CPUs available: " +
                                            allowed_cpus() + "; -1: no pinning)");
  }
  if (o.priority > 0 && o.dds_priority >= o.priority) {
    throw ConfigError(section + ".dds_priority",
                      "must be below " + section + ".priority (" + std::to_string(o.priority) +
                          "), not " + std::to_string(o.dds_priority) +
                          ": the loop thread must preempt the DDS threads (0: DDS at normal "
                          "scheduling)");
  }
}

}  // namespace cdhd::common
