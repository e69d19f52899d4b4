// `cdhd-launch`: runs the whole system described by a YAML (deploy/system/system.yaml): the
// master on the simulated device and the remote nodes (mapper, robot simulator, virtual
// environment, echo) as separate processes on one DDS domain; runs a plan of faults (a node
// stopped with SIGTERM or SIGKILL and started again, frozen with SIGSTOP / SIGCONT, the
// master too, or a process of the plan run during a window) and measures each one's
// detection, pick-up and force steps; prints one line per second from the master's
// <dev>/status and the nodes' <node>/status; stops every process with SIGTERM (also on
// Ctrl-C); gathers every node's --summary-file into one report (JSON + text) and exits 0
// only when every stream met its budget (docs/system.md).
//
// The work is the library cdhd_system (common/system): spec loading, supervision, the
// fault plan, the status monitor, the per-second line and the report; this file is its
// command line.
#include <CLI/CLI.hpp>
#include <optional>
#include <string>
#include <vector>

#include "cdhd/common/cli_checks.hpp"
#include "cdhd/common/deploy_paths.hpp"
#include "cdhd/common/signals.hpp"
#include "cdhd/common/version.hpp"
#include "cdhd/system/launcher.hpp"

int main(int argc, char** argv) {
  namespace common = cdhd::common;
  const sigset_t signals = common::block_termination_signals();
  CLI::App app{
      "cdhd-launch: the whole cdhd system (master, mapper, robot simulator, virtual "
      "environment, echo) from one YAML, with a per-second line and a final report"};
  common::add_version_flag(app, "cdhd-launch");
  cdhd::system::LaunchOptions o;
  try {
    o.system_path = common::deploy_file("system/system.yaml");
  } catch (const std::exception&) {
  }
  app.add_option("--system", o.system_path, "system YAML (deploy/system/system.yaml)")
      ->check(CLI::ExistingFile)
      ->capture_default_str();
  app.add_option("--plan", o.plan_path,
                 "a fault plan YAML (deploy/system/faults_*.yaml): its faults replace the "
                 "system file's; duration_s, envelopes, budgets, dds.test_drop_percent too")
      ->check(CLI::ExistingFile);
  app.add_option("--report-dir", o.report_dir, "node logs, summaries and the report go here")
      ->capture_default_str();
  app.add_option("--duration", o.duration_s, "run this long [s] (system: duration_s)")
      ->check(common::finite_in(1.0, 86400.0));
  app.add_option("--domain", o.domain, "DDS domain id (system: dds.domain)")
      ->check(CLI::Range(0, 232));
  app.add_option("--profile", o.profile, "participant profile (system: dds.profile)");
  app.add_option("--disable", o.disable, "do not start this node (repeatable)");
  app.add_flag("--no-faults,--no-restart", o.no_faults,
               "no planned fault (the system file's faults: / restart:)");
  app.add_option("--test-drop-percent", o.test_drop_percent,
                 "test only: every node drops this share of its DDS data messages "
                 "(system: dds.test_drop_percent)")
      ->check(CLI::Range(0, 100));
  app.add_flag("--quiet", o.quiet, "no per-second line");
  app.add_flag("--no-fifo", o.no_fifo,
               "start every node without its fifo_priority: the remote nodes with normal "
               "scheduling (their shipped configs ask for no SCHED_FIFO: loop and DDS 0); the "
               "master keeps its own realtime settings (loop 80, DDS threads 40)");
  app.footer(
      "\nThe system YAML names the nodes (executable, args with ${device} ${device_name} "
      "${robot} ${env} ${mapper} ${profile} ${domain} ${system_dir} ${deploy_dir} ${build} "
      "${report_dir} placeholders, cpus, kind, source_id, status prefix), the faults (term, "
      "kill, stop a node; process: a command run during a window), force envelopes and the "
      "budgets (docs/system.md). Exit: 0 every budget met, 1 a budget missed or a node "
      "failed, 2 a config error, 130 interrupted.");
  CLI11_PARSE(app, argc, argv);
  return cdhd::system::run_launcher(o, signals);
}
