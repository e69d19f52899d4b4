// `cdhd-launch`: runs the whole system described by a YAML (deploy/system/system.yaml): the
// master on the simulated device and the remote nodes (mapper, robot simulator, virtual
// environment, echo) as separate processes on one DDS domain; runs a plan of faults (a node
// stopped with SIGTERM or SIGKILL and started again, frozen with SIGSTOP / SIGCONT, the
// master too, or a process of the plan run during a window) and measures each one's
// detection, pick-up and force steps; prints one line per second from the master's
// <dev>/status and the nodes' <node>/status; stops every process with SIGTERM (also on
// Ctrl-C); gathers every node's --summary-file into one report (JSON + text) and exits 0
// only when every check passed (docs/system.md).
//
// The work is the library cdhd_system (common/system): spec loading, supervision, the
// fault plan, the status monitor, the per-second line and the report; this file is its
// command line, on the one start-up layer (common/app.hpp).
#include <CLI/CLI.hpp>
#include <optional>
#include <string>
#include <vector>

#include "cdhd/common/app.hpp"
#include "cdhd/common/dds_cli.hpp"
#include "cdhd/common/deploy_paths.hpp"
#include "cdhd/common/signals.hpp"
#include "cdhd/system/launcher.hpp"

namespace {

namespace common = cdhd::common;

/// --domain and --profile (the system file's dds.domain / dds.profile unless given), with
/// CDHD_DOMAIN / CDHD_PROFILE as their defaults as for every node.
void add_domain_and_profile(common::App& start, cdhd::system::LaunchOptions& o) {
  CLI::App& app = start.cli();
  const CLI::Option* domain =
      app.add_option("--domain", o.domain,
                     "DDS domain id (env: CDHD_DOMAIN; default: the system file's dds.domain)")
          ->check(CLI::Range(0u, common::kMaxDomainId));
  const CLI::Option* profile = app.add_option(
      "--profile", o.profile,
      "participant profile (env: CDHD_PROFILE; default: the system file's dds.profile)");
  start.after_parse([&o, domain, profile] {
    common::DdsCli env;
    common::apply_dds_environment(env, domain->count() > 0, profile->count() > 0);
    if (env.domain_from == "CDHD_DOMAIN") o.domain = env.domain;
    if (profile->count() == 0 && env.profile_chosen) o.profile = env.profile;
  });
}

}  // namespace

int main(int argc, char** argv) {
  const sigset_t signals = common::block_termination_signals();
  common::App start("cdhd-launch",
                    "cdhd-launch: the whole cdhd system (master, mapper, robot simulator, virtual "
                    "environment, echo) from one YAML, with a per-second line and a final report");
  CLI::App& app = start.cli();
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
  start.add_duration("run this long [s] of wall time (default: the system file's duration_s)");
  add_domain_and_profile(start, o);
  app.add_option("--disable", o.disable, "do not start this node (repeatable)");
  app.add_flag("--no-faults", o.no_faults,
               "no planned fault (the system file's faults: / restart:)");
  start.add_deprecated_flag("--no-restart", "--no-faults", [&o] { o.no_faults = true; });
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
      "budgets (docs/system.md).\n"
      "\ncdhd-launch's exit codes (the table below): 1 a node failed (could not start, exited "
      "on its own, the master's first status never came); 4 a check of the report failed "
      "(each named in report.txt); 130 interrupted (SIGINT / SIGTERM: the report is still "
      "written).");
  if (const int rc = start.parse(argc, argv); rc >= 0) return rc;
  if (start.duration_s() > 0.0) o.duration_s = start.duration_s();
  return start.run([&] { return cdhd::system::run_launcher(o, signals); });
}
