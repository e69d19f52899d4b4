#pragma once
// The whole run of cdhd-launch, from its options to its exit code: the system file and the
// plan read (spec), the command lines made (placeholders, executables, --no-fifo,
// --test-drop-percent), the status readers started (monitor), the nodes started, the
// master last (supervision), the loop (20 ms: signals, exits, the fault plan, the line once
// a second) until the duration, an exit of the master or SIGINT / SIGTERM, every process
// stopped, the report written (report.json, report.txt).

#include <signal.h>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace cdhd::system {

/// The launcher's command line (cdhd-launch --help); an unset optional keeps the file's.
struct LaunchOptions {
  std::string system_path;
  std::string plan_path;
  std::string report_dir = "cdhd_system";
  std::optional<double> duration_s;
  std::optional<std::uint32_t> domain;
  std::optional<std::string> profile;
  std::optional<int> test_drop_percent;
  std::vector<std::string> disable;
  bool no_faults = false;
  bool no_fifo = false;
  bool quiet = false;
};

/// Exit codes (common::Exit): 0 every check passed, 1 a node failed (failures: could not start,
/// exited on its own, no first status), 4 a check of the report failed otherwise, 2 a config
/// error, 130 interrupted. `signals`: SIGINT / SIGTERM, blocked by the caller (waited for here).
int run_launcher(const LaunchOptions& options, const sigset_t& signals);

}  // namespace cdhd::system
