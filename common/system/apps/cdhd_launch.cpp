// `cdhd-launch`: runs the whole system described by a YAML (deploy/system/system.yaml): the
// master on the simulated device and the remote nodes (mapper, robot simulator, virtual
// environment, echo) as separate processes on one DDS domain; runs a plan of faults (a node
// stopped with SIGTERM or SIGKILL and started again, or frozen with SIGSTOP / SIGCONT, the
// master too) and measures each one's detection, pick-up and force steps; prints one line per
// second from the master's <dev>/status and the nodes' <node>/status; stops every process with
// SIGTERM (also on Ctrl-C); gathers every node's
// --summary-file into one report (JSON + text) and exits 0 only when every stream met its
// budget (docs/system.md).
//
// A program rather than a script: it reads the status topics over DDS (the per-second line
// needs the master's DeviceStatus and the nodes' NodeStatus), supervises its children with
// common::ChildProcess (empty signal mask, reaped, killed if they do not stop), and reads its
// YAML through the same table-driven binding as every config (errors name the field).
#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "cdhd/common/cli_checks.hpp"
#include "cdhd/common/config_error.hpp"
#include "cdhd/common/dds.hpp"
#include "cdhd/common/dds_cli.hpp"
#include "cdhd/common/deploy_paths.hpp"
#include "cdhd/common/process.hpp"
#include "cdhd/common/sample_stats.hpp"
#include "cdhd/common/signals.hpp"
#include "cdhd/common/stall_witness.hpp"
#include "cdhd/common/summary_file.hpp"
#include "cdhd/common/topics.hpp"
#include "cdhd/common/version.hpp"
#include "cdhd/common/yaml_binding.hpp"

namespace {

namespace common = cdhd::common;
namespace msg = cdhd::common::msg;
namespace topics = cdhd::common::topics;
namespace fs = std::filesystem;
using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

// ---------------------------------------------------------------------------------------
// The system file

struct NodeSpec {
  std::string name;
  bool enabled = true;
  std::string kind = "node";  // master | source | node
  std::string executable;
  std::string args;       // whitespace-separated, with ${...} placeholders
  std::string cpus;       // taskset -c list ("": inherit)
  int fifo_priority = 0;  // > 0: the whole process SCHED_FIFO (its threads too)
  std::uint32_t source_id = 0;
  std::string status;   // NodeStatus topic prefix ("" : none)
  std::string path;     // source: the round-trip path it closes, for the report
  bool summary = true;  // pass --summary-file (a node without one: false)
  /// Hops of the path the master's round trip does not see, "node:key ..." (a key of that
  /// node's summary with p50 / p99 in µs): added to the round trip for the composed path.
  std::string path_adds;
};

struct Envelope {
  std::string node;  // "master": the rendered wrench; else the node's NodeStatus command
  std::string quantity = "force";  // force: |F| (N); grasp: |τρ| (N·m)
  double from_s = 0, to_s = 0, min_n = 0, max_n = 0;
};

struct Budgets {
  double deadline_miss_fraction = 0.1;  // missed 2 ms deadlines / expected samples, per stream
  double lost_fraction = 0.05;          // lost samples / received, per stream
  double rtt_p99_us = 20000;            // per source, the master's round trip p99
  double composed_rtt_p99_us = 100000;  // a composed path's p99 (the sum of its hops' p99s)
  double outage_step_fraction = 0.5;    // faults: largest 10 ms force change / the force before
  double max_force_step_n = 1.0;        // largest rendered force change between two cycles
  double tension_tolerance_n = 1e-6;    // cables in [t_min - tol, t_max + tol]
  double min_rate_fraction = 0.5;       // each source delivered at least this share of poses
  /// Faults: the largest rendered force change per status period may be
  /// outage_step_fraction of the force before the fault plus this floor (the other sources'
  /// own changes while the hand moves).
  double fault_step_floor_n = 0.5;
  /// Loop stalls of the master nobody planned (a loaded machine's RT throttling or
  /// starvation): allowed this many (its reaction, a drop to pretension and a fade-in, is then
  /// checked like a freeze's).
  int max_unplanned_stalls = 0;
  /// Loop stalls of the master that the launcher's stall witness saw too (the machine
  /// stalled: a virtual CPU descheduled by its host): allowed this many (-1: any number;
  /// they are reported, and their drops to pretension checked like a freeze's).
  int max_machine_stalls = -1;
};

/// One planned fault (faults: in the system file): a node stopped (term: SIGTERM; kill:
/// SIGKILL) and started again down_s later (restart), or frozen (stop: SIGSTOP, SIGCONT
/// down_s later).
struct FaultSpec {
  std::string node;
  std::string action = "term";  // term | kill | stop
  double at_s = 0;
  double down_s = 1;
  bool restart = true;  // term / kill: start it again after down_s
  double grace_s = 1;   // the fault's window ends this long after the system is back
};

struct SystemSpec {
  std::string device = "cdhd";
  std::string robot = "psm1";
  std::string env = "env";
  std::string mapper = "mapper";
  std::string profile = "cdhd.participant.loopback.udp";
  std::uint32_t domain = 42;
  double duration_s = 20;
  double stop_timeout_s = 10;
  double startup_timeout_s = 30;
  /// Test only: every node drops this share of its outgoing DDS data messages (Fast DDS's
  /// test UDPv4 transport, --test-drop-percent); 0: off.
  int test_drop_percent = 0;
  std::vector<FaultSpec> faults;  // in at_s order
  std::vector<NodeSpec> nodes;
  std::vector<Envelope> envelopes;
  Budgets budgets;
  bool check_shm = true;
};

std::string fmt_s(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

SystemSpec load_system(const std::string& path, const std::string& plan_path) {
  SystemSpec s;
  common::YamlSchema y("");
  const std::string name_re = "[A-Za-z0-9_/.-]{1,64}";
  y.section(
      "names",
      [&](common::YamlSchema& n) {
        n.text("device", &s.device, {.pattern = name_re, .optional = true, .doc = "topic prefix"});
        n.text("robot", &s.robot, {.pattern = name_re, .optional = true});
        n.text("env", &s.env, {.pattern = name_re, .optional = true});
        n.text("mapper", &s.mapper, {.pattern = name_re, .optional = true});
      },
      {.optional = true, .doc = "the names the ${device}, ${robot}, ${env}, ${mapper} args get"});
  y.section("dds",
            [&](common::YamlSchema& d) {
              d.text("profile", &s.profile, {.optional = true, .doc = "participant profile"});
              d.integer("domain", &s.domain, {.min = 0, .max = 232, .optional = true});
              d.integer("test_drop_percent", &s.test_drop_percent,
                        {.min = 0,
                         .max = 100,
                         .optional = true,
                         .doc = "test only: every node drops this share of its DDS data "
                                "messages (--test-drop-percent)"});
            },
            {.optional = true});
  y.number("duration_s", &s.duration_s,
           {.min = 1, .max = 86400, .unit = "s", .optional = true, .doc = "from the first status"});
  y.number("stop_timeout_s", &s.stop_timeout_s,
           {.min = 0.5, .max = 120, .unit = "s", .optional = true, .doc = "SIGTERM, then SIGKILL"});
  y.number("startup_timeout_s", &s.startup_timeout_s,
           {.min = 1, .max = 600, .unit = "s", .optional = true, .doc = "until the first status"});
  // restart: (one SIGTERM fault, the older spelling) and faults: (a list).
  FaultSpec legacy;
  bool have_legacy = false;
  y.section(
      "restart",
      [&](common::YamlSchema& r) {
        r.text("node", &legacy.node, {.non_empty = false, .doc = "a node; \"\": none"});
        r.number("at_s", &legacy.at_s, {.min = 0, .max = 86400, .unit = "s"});
        r.number("down_s", &legacy.down_s,
                 {.min = 0, .max = 600, .unit = "s", .optional = true, .doc = "stopped this long"});
        r.number("grace_s", &legacy.grace_s,
                 {.min = 0,
                  .max = 600,
                  .unit = "s",
                  .optional = true,
                  .doc = "the outage's budget window ends this long after the source returned"});
      },
      {.optional = true,
       .doc = "one node stopped (SIGTERM) and started again: the same as one faults: entry",
       .present = &have_legacy});
  y.list("faults", &s.faults,
         [](common::YamlSchema& f, FaultSpec& e) {
           f.text("node", &e.node, {.doc = "a node of the list"});
           f.choice<std::string>("action", &e.action,
                                 {{"term", "term"}, {"kill", "kill"}, {"stop", "stop"}},
                                 {.optional = true,
                                  .doc = "term: SIGTERM, kill: SIGKILL (then started again), "
                                         "stop: SIGSTOP, SIGCONT after down_s"});
           f.number("at_s", &e.at_s, {.min = 0, .max = 86400, .unit = "s"});
           f.number("down_s", &e.down_s, {.min = 0, .max = 600, .unit = "s", .optional = true});
           f.boolean("restart", &e.restart,
                     {.optional = true, .doc = "term / kill: start it again after down_s"});
           f.number("grace_s", &e.grace_s,
                    {.min = 0,
                     .max = 600,
                     .unit = "s",
                     .optional = true,
                     .doc = "its budget window ends this long after the system is back"});
         },
         {.max_size = 64, .optional = true, .doc = "planned faults, session time"});
  y.list("nodes", &s.nodes,
         [&](common::YamlSchema& n, NodeSpec& e) {
           n.text("name", &e.name, {.pattern = "[A-Za-z0-9_-]{1,32}"});
           n.boolean("enabled", &e.enabled, {.optional = true});
           n.choice<std::string>("kind", &e.kind,
                                 {{"master", "master"}, {"source", "source"}, {"node", "node"}},
                                 {.optional = true});
           n.text("executable", &e.executable, {.doc = "a path, or a name beside cdhd-launch"});
           n.text("args", &e.args, {.non_empty = false, .optional = true});
           n.text(
               "cpus", &e.cpus,
               {.non_empty = false, .pattern = "[0-9,-]*", .optional = true, .doc = "taskset -c"});
           n.integer("fifo_priority", &e.fifo_priority,
                     {.min = 0,
                      .max = 99,
                      .optional = true,
                      .doc = "SCHED_FIFO for the whole process (0: normal); its loop thread "
                             "may raise itself further"});
           n.integer("source_id", &e.source_id, {.min = 0, .max = 4294967295LL, .optional = true});
           n.text("status", &e.status,
                  {.non_empty = false, .optional = true, .doc = "NodeStatus topic prefix"});
           n.text("path", &e.path, {.non_empty = false, .optional = true});
           n.text("path_adds", &e.path_adds,
                  {.non_empty = false,
                   .pattern = "([A-Za-z0-9_-]+:[A-Za-z0-9_]+ *)*",
                   .optional = true,
                   .doc = "node:summary_key of hops the master's round trip does not include"});
           n.boolean("summary_file", &e.summary,
                     {.optional = true, .doc = "the node takes --summary-file FILE"});
         },
         {.min_size = 1, .max_size = 16});
  y.list("envelopes", &s.envelopes,
         [](common::YamlSchema& n, Envelope& e) {
           n.text("node", &e.node, {.doc = "master (rendered) or a node's name"});
           n.choice<std::string>("quantity", &e.quantity, {{"force", "force"}, {"grasp", "grasp"}},
                                 {.optional = true, .doc = "force |F| [N] or grasp |τρ| [N·m]"});
           n.number("from_s", &e.from_s, {.min = 0, .max = 86400, .unit = "s"});
           n.number("to_s", &e.to_s, {.min = 0, .max = 86400, .unit = "s"});
           n.number("min", &e.min_n, {.min = 0, .max = 100, .unit = "N or N·m"});
           n.number("max", &e.max_n, {.min = 0, .max = 100, .unit = "N or N·m"});
         },
         {.optional = true, .doc = "force ranges during contact, script time"});
  const auto bind_budgets = [&](common::YamlSchema& b) {
    Budgets& g = s.budgets;
    b.number("deadline_miss_fraction", &g.deadline_miss_fraction,
             {.min = 0, .max = 1, .optional = true});
    b.number("lost_fraction", &g.lost_fraction, {.min = 0, .max = 1, .optional = true});
    b.number("rtt_p99_us", &g.rtt_p99_us, {.min = 1, .max = 1e7, .unit = "us", .optional = true});
    b.number("composed_rtt_p99_us", &g.composed_rtt_p99_us,
             {.min = 1, .max = 1e7, .unit = "us", .optional = true});
    b.number("outage_step_fraction", &g.outage_step_fraction,
             {.min = 0, .max = 10, .optional = true});
    b.number("max_force_step_n", &g.max_force_step_n,
             {.min = 0, .max = 100, .unit = "N", .optional = true});
    b.number("tension_tolerance_n", &g.tension_tolerance_n,
             {.min = 0, .max = 10, .unit = "N", .optional = true});
    b.number("min_rate_fraction", &g.min_rate_fraction, {.min = 0, .max = 1, .optional = true});
    b.number("fault_step_floor_n", &g.fault_step_floor_n,
             {.min = 0, .max = 100, .unit = "N", .optional = true});
    b.integer("max_unplanned_stalls", &g.max_unplanned_stalls,
              {.min = 0,
               .max = 1000,
               .optional = true,
               .doc = "loop stalls of the master nobody planned (RT throttling of a loaded "
                      "machine) allowed"});
    b.integer("max_machine_stalls", &g.max_machine_stalls,
              {.min = -1,
               .max = 100000,
               .optional = true,
               .doc = "loop stalls of the master the stall witness saw too (the machine "
                      "stalled) allowed; -1: any number"});
  };
  y.section("budgets", bind_budgets, {.optional = true});
  y.boolean("check_shm", &s.check_shm,
            {.optional = true, .doc = "no Fast DDS shared-memory segment left after the run"});
  y.read(YAML::LoadFile(path), path);
  if (!plan_path.empty()) {
    // A fault plan (--plan): replaces the system file's faults (and restart), and whichever
    // of duration_s, envelopes, budgets, dds.test_drop_percent, check_shm it gives.
    std::vector<FaultSpec> plan_faults;
    bool plan_has_faults = false;
    common::YamlSchema p("");
    p.number("duration_s", &s.duration_s, {.min = 1, .max = 86400, .unit = "s", .optional = true});
    p.list("faults", &plan_faults,
           [](common::YamlSchema& f, FaultSpec& e) {
             f.text("node", &e.node);
             f.choice<std::string>("action", &e.action,
                                   {{"term", "term"}, {"kill", "kill"}, {"stop", "stop"}},
                                   {.optional = true});
             f.number("at_s", &e.at_s, {.min = 0, .max = 86400, .unit = "s"});
             f.number("down_s", &e.down_s, {.min = 0, .max = 600, .unit = "s", .optional = true});
             f.boolean("restart", &e.restart, {.optional = true});
             f.number("grace_s", &e.grace_s, {.min = 0, .max = 600, .unit = "s", .optional = true});
           },
           {.max_size = 64, .optional = true, .present = &plan_has_faults});
    p.list("envelopes", &s.envelopes,
           [](common::YamlSchema& n, Envelope& e) {
             n.text("node", &e.node);
             n.choice<std::string>("quantity", &e.quantity,
                                   {{"force", "force"}, {"grasp", "grasp"}}, {.optional = true});
             n.number("from_s", &e.from_s, {.min = 0, .max = 86400, .unit = "s"});
             n.number("to_s", &e.to_s, {.min = 0, .max = 86400, .unit = "s"});
             n.number("min", &e.min_n, {.min = 0, .max = 100, .unit = "N or N·m"});
             n.number("max", &e.max_n, {.min = 0, .max = 100, .unit = "N or N·m"});
           },
           {.optional = true});
    p.section("budgets", bind_budgets, {.optional = true});
    p.section("dds",
              [&](common::YamlSchema& d) {
                d.integer("test_drop_percent", &s.test_drop_percent,
                          {.min = 0, .max = 100, .optional = true});
              },
              {.optional = true});
    p.boolean("check_shm", &s.check_shm, {.optional = true});
    p.read(YAML::LoadFile(plan_path), plan_path);
    if (plan_has_faults) {
      have_legacy = false;
      s.faults = plan_faults;
    }
  }

  std::set<std::string> names;
  int masters = 0;
  for (std::size_t i = 0; i < s.nodes.size(); ++i) {
    const NodeSpec& n = s.nodes[i];
    const std::string at = "nodes[" + std::to_string(i) + "]";
    if (!names.insert(n.name).second) throw common::ConfigError(at + ".name", "duplicate");
    if (n.kind == "master") ++masters;
    if (n.kind == "source" && n.source_id == 0) {
      throw common::ConfigError(at + ".source_id", "a source needs its servo_cf id");
    }
  }
  if (masters != 1) throw common::ConfigError("nodes", "exactly one node of kind: master");
  if (have_legacy && !legacy.node.empty()) {
    if (!s.faults.empty())
      throw common::ConfigError("restart", "use faults: or restart:, not both");
    s.faults.push_back(legacy);
  }
  std::stable_sort(s.faults.begin(), s.faults.end(),
                   [](const FaultSpec& a, const FaultSpec& b) { return a.at_s < b.at_s; });
  for (std::size_t i = 0; i < s.faults.size(); ++i) {
    const FaultSpec& f = s.faults[i];
    const std::string at =
        have_legacy ? std::string("restart") : "faults[" + std::to_string(i) + "]";
    const auto it = std::find_if(s.nodes.begin(), s.nodes.end(),
                                 [&](const NodeSpec& n) { return n.name == f.node; });
    if (it == s.nodes.end()) throw common::ConfigError(at + ".node", "not a node of the list");
    if (it->kind == "master" && f.action != "stop") {
      throw common::ConfigError(at + ".action", "the master can only be frozen (stop)");
    }
    if (i > 0 && f.at_s < s.faults[i - 1].at_s + s.faults[i - 1].down_s) {
      throw common::ConfigError(at + ".at_s", "overlaps the fault before (at " +
                                                  fmt_s(s.faults[i - 1].at_s) + " s for " +
                                                  fmt_s(s.faults[i - 1].down_s) + " s)");
    }
  }
  for (std::size_t i = 0; i < s.envelopes.size(); ++i) {
    const Envelope& e = s.envelopes[i];
    const std::string at = "envelopes[" + std::to_string(i) + "]";
    if (!(e.to_s > e.from_s)) throw common::ConfigError(at + ".to_s", "must exceed from_s");
    if (!(e.max_n >= e.min_n)) throw common::ConfigError(at + ".max", "must be >= min");
  }
  return s;
}

// ---------------------------------------------------------------------------------------
// Processes

std::vector<std::string> split(const std::string& text) {
  std::istringstream in(text);
  std::vector<std::string> out;
  for (std::string w; in >> w;) out.push_back(w);
  return out;
}

std::string expand(std::string text, const std::map<std::string, std::string>& vars,
                   const std::string& field) {
  std::string out;
  std::size_t i = 0;
  while (i < text.size()) {
    if (text.compare(i, 2, "${") == 0) {
      const std::size_t end = text.find('}', i);
      if (end == std::string::npos) throw common::ConfigError(field, "unclosed ${");
      const std::string key = text.substr(i + 2, end - i - 2);
      const auto it = vars.find(key);
      if (it == vars.end()) throw common::ConfigError(field, "unknown placeholder ${" + key + "}");
      out += it->second;
      i = end + 1;
    } else {
      out += text[i++];
    }
  }
  return out;
}

bool on_path(const std::string& exe) {
  const char* path = std::getenv("PATH");
  std::string dirs = path != nullptr ? path : "";
  std::replace(dirs.begin(), dirs.end(), ':', ' ');
  for (const std::string& dir : split(dirs)) {
    if (::access((dir + "/" + exe).c_str(), X_OK) == 0) return true;
  }
  return false;
}

/// An executable name beside this one (the install's bin/), in the build tree's module
/// folders (build/master, build/remote, ...), or on PATH.
std::string find_executable(const std::string& exe, const std::string& field) {
  if (exe.find('/') != std::string::npos) {
    if (::access(exe.c_str(), X_OK) == 0) return exe;
    throw common::ConfigError(field, "'" + exe + "' is not an executable");
  }
  const std::string here = common::executable_dir();
  for (const std::string& dir : {here, here + "/../remote", here + "/../master",
                                 here + "/../device", here + "/../tools", here + "/../bin"}) {
    const std::string p = dir + "/" + exe;
    if (::access(p.c_str(), X_OK) == 0) return fs::weakly_canonical(p).string();
  }
  if (on_path(exe)) return exe;
  throw common::ConfigError(field, "'" + exe + "' not found beside cdhd-launch (" + here +
                                       ", ../remote, ../master) nor on PATH");
}

struct Node {
  NodeSpec spec;
  std::vector<std::string> argv;  // without --summary-file
  common::ChildProcess child;
  int runs = 0;
  bool planned_stop = false;
  std::optional<int> exit_code;               // of the current / last run
  std::vector<std::string> summaries;         // one file per run
  std::vector<int> exit_codes;                // one per finished run
  std::vector<std::string> unexpected_exits;  // runs that ended on their own
  std::vector<int> killed_codes;              // runs ended by a planned SIGKILL
  std::set<std::size_t> killed_summaries;     // their summary files (never written)
  std::string log_dir;
  bool fifo = true;  // false: --no-fifo, or SCHED_FIFO refused

  void start() {
    ++runs;
    const std::string tag = runs == 1 ? spec.name : spec.name + ".run" + std::to_string(runs);
    std::vector<std::string> args = argv;
    if (spec.summary) {
      const std::string summary = log_dir + "/" + tag + ".json";
      std::error_code ec;
      fs::remove(summary, ec);
      summaries.push_back(summary);
      args.push_back("--summary-file");
      args.push_back(summary);
    }
    common::SpawnOptions o;
    o.log_file = log_dir + "/" + tag + ".log";
    o.fifo_priority = fifo ? spec.fifo_priority : 0;
    try {
      child = common::ChildProcess::spawn(args, o);
    } catch (const std::exception& e) {
      if (o.fifo_priority == 0) throw;
      spdlog::warn("cdhd-launch: {} not started SCHED_FIFO {} ({}): normal scheduling", spec.name,
                   o.fifo_priority, e.what());
      fifo = false;
      o.fifo_priority = 0;
      child = common::ChildProcess::spawn(args, o);
    }
    planned_stop = false;
    exit_code.reset();
    spdlog::info("cdhd-launch: started {} (pid {}): {}", spec.name, child.pid(), [&] {
      std::string s;
      for (const std::string& a : args) s += (s.empty() ? "" : " ") + a;
      return s;
    }());
  }

  /// SIGTERM, then SIGKILL after `timeout`; records the exit code.
  void stop(std::chrono::milliseconds timeout) {
    if (!child.running()) return;
    planned_stop = true;
    child.signal(SIGTERM);
    std::optional<int> rc = child.wait_for(timeout);
    if (!rc) {
      spdlog::error("cdhd-launch: {} did not stop within {} ms of SIGTERM: killed", spec.name,
                    timeout.count());
      rc = child.kill_and_wait();
    }
    exit_code = rc;
    exit_codes.push_back(*rc);
  }

  /// A planned SIGKILL (a fault): reaped, its status kept apart from the clean stops.
  void kill() {
    if (!child.running()) return;
    planned_stop = true;
    killed_codes.push_back(child.kill_and_wait());
    if (spec.summary && !summaries.empty()) killed_summaries.insert(summaries.size() - 1);
  }

  /// Non-blocking: true when the child ended without being told to.
  bool check_exited() {
    if (!child.running()) return false;
    if (const std::optional<int> rc = child.wait_for(std::chrono::milliseconds(0)); rc) {
      exit_code = rc;
      exit_codes.push_back(*rc);
      unexpected_exits.push_back("run " + std::to_string(runs) + " exited with " +
                                 std::to_string(*rc));
      return true;
    }
    return false;
  }
};

std::set<std::string> shm_segments() {
  std::set<std::string> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator("/dev/shm", ec)) {
    const std::string n = e.path().filename().string();
    if (n.rfind("fastrtps_", 0) == 0 || n.rfind("sem.fastrtps_", 0) == 0) out.insert(n);
  }
  return out;
}

/// The /dev/shm files some live process has mapped (from /proc/*/maps).
std::set<std::string> mapped_shm() {
  std::set<std::string> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator("/proc", ec)) {
    std::ifstream maps(e.path() / "maps");
    for (std::string line; std::getline(maps, line);) {
      const std::size_t at = line.find("/dev/shm/");
      if (at != std::string::npos) out.insert(line.substr(at + 9));
    }
  }
  return out;
}

/// Of the segments new since `before`, those no live process maps: left behind. (Other
/// programs on the machine may hold segments of their own meanwhile; those are mapped.)
std::vector<std::string> stale_segments(const std::set<std::string>& before) {
  const std::set<std::string> mapped = mapped_shm();
  std::vector<std::string> out;
  for (const std::string& s : shm_segments()) {
    if (before.count(s) != 0) continue;
    if (s.rfind("sem.", 0) == 0 || (s.size() > 3 && s.compare(s.size() - 3, 3, "_el") == 0)) {
      continue;  // a segment's lock files: they go with it
    }
    if (mapped.count(s) == 0) out.push_back(s);
  }
  return out;
}

/// Resident set size of a process (VmRSS of /proc/<pid>/status) in kB; 0 when unknown.
std::uint64_t rss_kb(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("VmRSS:", 0) == 0) return std::strtoull(line.c_str() + 6, nullptr, 10);
  }
  return 0;
}

// ---------------------------------------------------------------------------------------
// Status monitor (DDS threads write, the main thread reads under a mutex)

struct SourceTick {
  std::vector<double> rtt_us;  // the status' last round trip, one per status sample
};

struct Monitor {
  std::mutex m;
  bool have_status = false;
  Clock::time_point first_status{};
  msg::DeviceStatus last{};
  Clock::time_point last_at{};                         // when `last` arrived
  std::map<std::string, Clock::time_point> node_seen;  // last NodeStatus arrival by prefix
  std::map<std::uint32_t, SourceTick> tick;            // by source id, since the last line
  double tick_tension_min = 1e300, tick_tension_max = -1e300, tick_force_max = 0;
  std::uint64_t statuses = 0;
  // Whole run, from the status samples (the master's summary has every cycle).
  double run_tension_min = 1e300, run_tension_max = -1e300;
  std::map<std::string, msg::NodeStatus> nodes;  // last NodeStatus by prefix
  std::map<std::string, std::uint64_t> node_samples;
  // Force samples for the envelopes: (script time s, node / "master", |F| N).
  struct ForceSample {
    double t;
    std::string who;
    double f;                 // |F| N
    double grasp;             // |τρ| N·m
    std::uint32_t state = 0;  // a node's NodeState (the master: its OperatingStateKind)
    std::uint32_t flags = 0;  // a node's NODE_FLAG_* bits
  };
  std::vector<ForceSample> forces;
  /// The rendered force of every status sample: (session time s, status seq, F).
  struct StatusForce {
    double t;
    std::uint64_t seq;
    std::array<double, 3> f;
    std::uint32_t sources = 0;  // the per-source state of this status
    std::array<std::uint32_t, msg::kMaxForceSources> id{};
    std::array<float, msg::kMaxForceSources> weight{};
    std::array<msg::SourceMode, msg::kMaxForceSources> mode{};
    double tension_min = 0, tension_max = 0;  // this status' cables (ENABLED only; else 0)
    std::uint64_t skipped = 0;                // the master's skipped periods so far
  };
  std::vector<StatusForce> status_forces;

  /// Sample times are seconds since `epoch`; the session's start (the master's first cycle)
  /// is estimated from every status as its arrival minus the master's cycles so far: the
  /// earliest estimate (the least delayed status) wins.
  Clock::time_point epoch = Clock::now();
  double raw(Clock::time_point now) const {
    return std::chrono::duration<double>(now - epoch).count();
  }
  /// Session time of a raw sample time.
  double session(double raw_s) const {
    return raw_s - std::chrono::duration<double>(first_status - epoch).count();
  }
};

double force_norm(const msg::Wrench7& w) {
  return std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
}

double norm3(const msg::Vec3& v) {
  return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

// ---------------------------------------------------------------------------------------
// Per-stream accounting (outside the planned outage)

struct StreamBudget {
  std::string stream;  // "master <- mapper servo_cf", "psm1 <- servo_cp"...
  std::uint64_t samples = 0, missed = 0, lost = 0;
  std::uint64_t excused_missed = 0;  // during the planned outage
  bool counted = false;              // at least one tick seen
  /// A node's NodeStatus sums the gaps of all its inputs but counts the samples of one
  /// (the mapper: three streams), so its loss is reported, not budgeted; the master's
  /// per-source counters are exact.
  bool check_lost = true;
};

}  // namespace

int main(int argc, char** argv) {
  const sigset_t signals = common::block_termination_signals();
  CLI::App app{
      "cdhd-launch: the whole cdhd system (master, mapper, robot simulator, virtual "
      "environment, echo) from one YAML, with a per-second line and a final report"};
  cdhd::common::add_version_flag(app, "cdhd-launch");
  std::string system_path;
  std::string report_dir = "cdhd_system";
  std::optional<double> duration;
  std::optional<std::uint32_t> domain;
  std::optional<std::string> profile;
  std::vector<std::string> disable;
  bool no_restart = false;
  bool no_fifo = false;
  bool quiet = false;
  try {
    system_path = common::deploy_file("system/system.yaml");
  } catch (const std::exception&) {
  }
  app.add_option("--system", system_path, "system YAML (deploy/system/system.yaml)")
      ->check(CLI::ExistingFile)
      ->capture_default_str();
  std::string plan_path;
  app.add_option("--plan", plan_path,
                 "a fault plan YAML (deploy/system/faults_*.yaml): its faults replace the "
                 "system file's; duration_s, envelopes, budgets, dds.test_drop_percent too")
      ->check(CLI::ExistingFile);
  app.add_option("--report-dir", report_dir, "node logs, summaries and the report go here")
      ->capture_default_str();
  app.add_option("--duration", duration, "run this long [s] (system: duration_s)")
      ->check(common::finite_in(1.0, 86400.0));
  app.add_option("--domain", domain, "DDS domain id (system: dds.domain)")
      ->check(CLI::Range(0, 232));
  app.add_option("--profile", profile, "participant profile (system: dds.profile)");
  app.add_option("--disable", disable, "do not start this node (repeatable)");
  app.add_flag("--no-faults,--no-restart", no_restart,
               "no planned fault (the system file's faults: / restart:)");
  std::optional<int> drop_percent;
  app.add_option("--test-drop-percent", drop_percent,
                 "test only: every node drops this share of its DDS data messages "
                 "(system: dds.test_drop_percent)")
      ->check(CLI::Range(0, 100));
  app.add_flag("--quiet", quiet, "no per-second line");
  app.add_flag("--no-fifo", no_fifo,
               "start every node without its fifo_priority: the remote nodes with normal "
               "scheduling (their shipped configs ask for no SCHED_FIFO: loop and DDS 0); the "
               "master keeps its own realtime settings (loop 80, DDS threads 40)");
  app.footer(
      "\nThe system YAML names the nodes (executable, args with ${device} ${robot} ${env} "
      "${mapper} ${profile} ${domain} ${system_dir} ${deploy_dir} placeholders, cpus, kind, "
      "source_id, status prefix), the faults, force envelopes and the budgets "
      "(docs/system.md). Exit: 0 every budget met, 1 a budget missed or a node failed, 2 a "
      "config error, 130 interrupted.");
  CLI11_PARSE(app, argc, argv);

  SystemSpec sys;
  std::vector<std::unique_ptr<Node>> nodes;
  try {
    if (system_path.empty()) throw common::ConfigError("--system", "no system YAML found");
    sys = load_system(system_path, plan_path);
    if (duration) sys.duration_s = *duration;
    if (domain) sys.domain = *domain;
    if (profile) sys.profile = *profile;
    if (drop_percent) sys.test_drop_percent = *drop_percent;
    if (no_restart) sys.faults.clear();
    for (std::size_t i = 0; i < sys.faults.size(); ++i) {
      if (!(sys.faults[i].at_s + sys.faults[i].down_s < sys.duration_s)) {
        throw common::ConfigError(
            "faults[" + std::to_string(i) + "].at_s",
            "the fault must end before the duration (" + fmt_s(sys.duration_s) + " s)");
      }
    }
    fs::create_directories(report_dir);
    report_dir = fs::canonical(report_dir).string();
    std::string deploy;
    try {
      deploy = common::deploy_dir();
    } catch (const std::exception&) {
    }
    const std::map<std::string, std::string> vars = {
        {"device", sys.device},
        {"robot", sys.robot},
        {"env", sys.env},
        {"mapper", sys.mapper},
        {"profile", sys.profile},
        {"domain", std::to_string(sys.domain)},
        {"system_dir", fs::absolute(system_path).parent_path().string()},
        {"deploy_dir", deploy}};
    const bool taskset = on_path("taskset");
    for (std::size_t i = 0; i < sys.nodes.size(); ++i) {
      NodeSpec spec = sys.nodes[i];
      const std::string at = "nodes[" + std::to_string(i) + "]";
      if (std::find(disable.begin(), disable.end(), spec.name) != disable.end()) {
        spec.enabled = false;
      }
      if (!spec.enabled) continue;
      if (spec.kind == "master" && !spec.enabled) {
        throw common::ConfigError(at + ".enabled", "the master cannot be switched off");
      }
      auto n = std::make_unique<Node>();
      spec.status = expand(spec.status, vars, at + ".status");
      n->spec = spec;
      n->log_dir = report_dir;
      n->fifo = !no_fifo;
      if (!spec.cpus.empty() && taskset) n->argv = {"taskset", "-c", spec.cpus};
      n->argv.push_back(find_executable(spec.executable, at + ".executable"));
      for (const std::string& a : split(expand(spec.args, vars, at + ".args"))) {
        n->argv.push_back(a);
      }
      if (sys.test_drop_percent > 0) {
        n->argv.push_back("--test-drop-percent");
        n->argv.push_back(std::to_string(sys.test_drop_percent));
      }
      nodes.push_back(std::move(n));
    }
    if (std::none_of(nodes.begin(), nodes.end(),
                     [](const auto& n) { return n->spec.kind == "master"; })) {
      throw common::ConfigError("nodes", "the master is switched off");
    }
    std::erase_if(sys.faults, [&](const FaultSpec& f) {
      const bool off = std::none_of(nodes.begin(), nodes.end(),
                                    [&](const auto& n) { return n->spec.name == f.node; });
      if (off) spdlog::warn("cdhd-launch: fault of '{}': the node is switched off", f.node);
      return off;
    });
    if (sys.test_drop_percent > 0) {
      spdlog::warn(
          "cdhd-launch: TEST ONLY: every node drops {} % of its DDS data messages "
          "(dds.test_drop_percent)",
          sys.test_drop_percent);
    }
  } catch (const common::ConfigError& e) {
    std::cerr << "cdhd-launch: config error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "cdhd-launch: error: " << e.what() << "\n";
    return 2;
  }

  const std::set<std::string> shm_before = shm_segments();
  Monitor mon;
  std::unique_ptr<common::Participant> participant;
  std::unique_ptr<common::Reader<cdhd::DeviceStatus>> status_reader;
  std::vector<std::unique_ptr<common::Reader<cdhd::NodeStatus>>> node_readers;
  int rc = 0;
  bool interrupted = false;
  json report;
  try {
    common::DdsCli cli;
    cli.profile = sys.profile;
    cli.domain = sys.domain;
    participant =
        std::make_unique<common::Participant>(common::participant_options(cli, "cdhd-launch"));
    common::ReaderOptions<cdhd::DeviceStatus> so;
    so.on_sample = [&mon](const msg::DeviceStatus& s, std::size_t) {
      const auto now = Clock::now();
      std::lock_guard<std::mutex> lock(mon.m);
      const double rate = s.timing.rate_hz > 0.0 ? s.timing.rate_hz : 1000.0;
      const auto since_start =
          std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(
              static_cast<double>(s.timing.cycles + s.timing.skipped_periods) / rate));
      const Clock::time_point start = now - since_start;
      if (!mon.have_status || start < mon.first_status) mon.first_status = start;
      mon.have_status = true;
      mon.last = s;
      mon.last_at = now;
      ++mon.statuses;
      for (std::uint32_t i = 0; i < s.source_count && i < s.sources.size(); ++i) {
        const msg::SourceState& src = s.sources[i];
        if (src.round_trip_us > 0.0 && src.mode == msg::SourceMode::kActive) {
          mon.tick[src.source_id].rtt_us.push_back(src.round_trip_us);
        }
      }
      if (s.state == msg::OperatingStateKind::kEnabled) {
        for (std::size_t j = 0; j < s.tensions.size(); ++j) {
          const double t = s.tensions[j];
          if (j >= msg::kActiveCables && t == 0.0) continue;  // passive: not distributed
          mon.tick_tension_min = std::min(mon.tick_tension_min, t);
          mon.tick_tension_max = std::max(mon.tick_tension_max, t);
          mon.run_tension_min = std::min(mon.run_tension_min, t);
          mon.run_tension_max = std::max(mon.run_tension_max, t);
        }
      }
      const double f = force_norm(s.wrench);
      mon.tick_force_max = std::max(mon.tick_force_max, f);
      mon.forces.push_back({mon.raw(now), "master", f, std::abs(s.wrench[6])});
      Monitor::StatusForce sf{mon.raw(now), s.header.seq, {s.wrench[0], s.wrench[1], s.wrench[2]}};
      sf.skipped = s.timing.skipped_periods;
      sf.sources = std::min<std::uint32_t>(s.source_count, msg::kMaxForceSources);
      for (std::uint32_t i = 0; i < sf.sources; ++i) {
        sf.id[i] = s.sources[i].source_id;
        sf.weight[i] = static_cast<float>(s.sources[i].weight);
        sf.mode[i] = s.sources[i].mode;
      }
      if (s.state == msg::OperatingStateKind::kEnabled) {
        double lo = 1e300, hi = -1e300;
        for (std::size_t j = 0; j < s.tensions.size(); ++j) {
          const double t = s.tensions[j];
          if (j >= msg::kActiveCables && t == 0.0) continue;
          lo = std::min(lo, t);
          hi = std::max(hi, t);
        }
        if (lo <= hi) {
          sf.tension_min = lo;
          sf.tension_max = hi;
        }
      }
      mon.status_forces.push_back(sf);
    };
    status_reader = std::make_unique<common::Reader<cdhd::DeviceStatus>>(
        *participant, topics::topic_name(sys.device, topics::kStatus),
        topics::kStatus.reader_profile, so);
    for (const auto& n : nodes) {
      if (n->spec.status.empty()) continue;
      const std::string prefix = n->spec.status;
      common::ReaderOptions<cdhd::NodeStatus> no;
      no.on_sample = [&mon, prefix](const msg::NodeStatus& s, std::size_t) {
        const auto now = Clock::now();
        std::lock_guard<std::mutex> lock(mon.m);
        mon.nodes[prefix] = s;
        mon.node_seen[prefix] = now;
        ++mon.node_samples[prefix];
        if (mon.have_status) {
          mon.forces.push_back({mon.raw(now), prefix, norm3(s.force), std::abs(s.grasp_moment),
                                static_cast<std::uint32_t>(s.state), s.flags});
        }
      };
      node_readers.push_back(std::make_unique<common::Reader<cdhd::NodeStatus>>(
          *participant, topics::topic_name(prefix, topics::kNodeStatus),
          topics::kNodeStatus.reader_profile, no));
    }
  } catch (const std::exception& e) {
    std::cerr << "cdhd-launch: DDS set-up failed: " << e.what() << "\n";
    return 1;
  }

  // A witness of machine stalls (a thread per CPU, SCHED_FIFO 1): a loop stall of the
  // master it saw too is the machine's, not the stack's.
  common::StallWitness witness;
  if (!witness.fifo() || !witness.pinned())
    spdlog::warn(
        "cdhd-launch: the stall witness runs {}: the master's stalls are not told apart "
        "from the machine's",
        witness.fifo() ? "unpinned" : "without SCHED_FIFO");

  // Start order: the file's, the master last (the remote nodes discover it while it starts).
  Node* master = nullptr;
  for (auto& n : nodes) {
    if (n->spec.kind == "master") master = n.get();
  }
  std::vector<std::string> failures;
  const auto stop_timeout = std::chrono::milliseconds(std::llround(sys.stop_timeout_s * 1000.0));
  try {
    for (auto& n : nodes) {
      if (n.get() != master) n->start();
    }
    master->start();
  } catch (const std::exception& e) {
    std::cerr << "cdhd-launch: " << e.what() << "\n";
    for (auto& n : nodes) n->stop(stop_timeout);
    return 1;
  }
  // The session's clock starts with the master's first status (its first cycles: the scripted
  // operator starts there too); until then only the start-up timeout runs.
  const Clock::time_point spawned = Clock::now();
  Clock::time_point t0 = spawned;
  const auto since = [&](Clock::time_point t) {
    return std::chrono::duration<double>(t - t0).count();
  };

  // Per-stream budget accounting, tick by tick.
  std::map<std::string, StreamBudget> streams;
  std::map<std::uint32_t, msg::SourceState> prev_sources;
  std::map<std::string, msg::NodeStatus> prev_nodes;
  std::map<std::string, std::string> node_of_prefix;
  std::map<std::uint32_t, std::string> name_of_source;
  for (const auto& n : nodes) {
    if (!n->spec.status.empty()) node_of_prefix[n->spec.status] = n->spec.name;
    if (n->spec.kind == "source") name_of_source[n->spec.source_id] = n->spec.name;
  }
  // The planned faults. Each one's window (its streams are not charged) runs from the fault
  // until grace_s after the system is back: the faulted source (every source for the master
  // or a node without a source) at full weight again, the node's status back in its state
  // from before, no peer reporting a lost master or peer it did not report before.
  struct FaultRun {
    FaultSpec spec;
    Node* node = nullptr;
    std::uint32_t source = 0;  // its servo_cf id, 0: not a source
    enum class Phase { kPending, kDown, kResumed, kBack, kDone } phase = Phase::kPending;
    Clock::time_point start{}, resume{}, back{};
    std::set<std::uint32_t> full_before;                     // sources at full weight at the fault
    std::uint32_t state_before = 0;                          // the node's NodeState at the fault
    std::map<std::string, std::uint32_t> lost_flags_before;  // by prefix
    bool affects_all = false;  // master or a node without a source: every stream excused
    std::vector<std::string> silent_statuses;  // not heard since the resume when it was back
  };
  std::vector<FaultRun> fault_runs;
  for (const FaultSpec& f : sys.faults) {
    FaultRun r;
    r.spec = f;
    for (auto& n : nodes) {
      if (n->spec.name == f.node) r.node = n.get();
    }
    r.source = r.node->spec.kind == "source" ? r.node->spec.source_id : 0;
    r.affects_all = r.node->spec.kind != "source";
    fault_runs.push_back(r);
  }
  const auto excused = [&](const std::string& node_name) {
    for (const FaultRun& r : fault_runs) {
      if (r.phase == FaultRun::Phase::kPending || r.phase == FaultRun::Phase::kDone) continue;
      if (r.affects_all || r.node->spec.name == node_name) return true;
    }
    return false;
  };
  constexpr std::uint32_t kLostFlags = msg::kNodeMasterLost | msg::kNodePeerLost;

  bool started = false;
  Clock::time_point next_line{}, end{};
  std::vector<json> lines;
  std::uint64_t prev_poses = 0;
  while (true) {
    const int sig = common::wait_termination_signal(signals, std::chrono::milliseconds(20));
    if (sig != 0) {
      spdlog::warn("cdhd-launch: {} received: stopping every process",
                   sig == SIGINT ? "SIGINT" : "SIGTERM");
      interrupted = true;
      break;
    }
    const Clock::time_point now = Clock::now();
    if (!started) {
      bool have = false;
      {
        std::lock_guard<std::mutex> lock(mon.m);
        have = mon.have_status;
        if (have) t0 = mon.first_status;
      }
      // (t0 follows later estimates below, while the session runs.)
      if (have) {
        started = true;
        next_line = t0 + std::chrono::seconds(1);
        end = t0 + std::chrono::milliseconds(std::llround(sys.duration_s * 1e3));
        spdlog::info(
            "cdhd-launch: {}/status received {:.2f} s after the master's start: the "
            "session runs {} s from here",
            sys.device, std::chrono::duration<double>(t0 - spawned).count(), sys.duration_s);
      } else if (now - spawned >
                 std::chrono::milliseconds(std::llround(sys.startup_timeout_s * 1e3))) {
        failures.push_back("no " + sys.device + "/status within " + fmt_s(sys.startup_timeout_s) +
                           " s of the master's start");
        spdlog::error("cdhd-launch: {}", failures.back());
        break;
      }
    }
    if (started) {
      std::lock_guard<std::mutex> lock(mon.m);
      if (mon.first_status < t0) {  // a less delayed status: the session started earlier
        end -= t0 - mon.first_status;
        next_line -= t0 - mon.first_status;
        t0 = mon.first_status;
      }
    }
    if (started && now >= end) break;
    for (auto& n : nodes) {
      if (n->check_exited()) {
        failures.push_back(n->spec.name + " exited on its own with " +
                           std::to_string(*n->exit_code) + " (log: " + n->log_dir + "/" +
                           n->spec.name + ".log)");
        spdlog::error("cdhd-launch: {}", failures.back());
      }
    }
    if (!master->child.running()) break;
    // The planned faults.
    for (FaultRun& r : fault_runs) {
      if (!started) break;
      using Phase = FaultRun::Phase;
      if (r.phase == Phase::kPending && since(now) >= r.spec.at_s) {
        {
          std::lock_guard<std::mutex> lock(mon.m);
          for (std::uint32_t i = 0; i < mon.last.source_count; ++i) {
            const msg::SourceState& s = mon.last.sources[i];
            if (s.weight >= 1.0 && s.mode == msg::SourceMode::kActive) {
              r.full_before.insert(s.source_id);
            }
          }
          if (const auto it = mon.nodes.find(r.node->spec.status); it != mon.nodes.end()) {
            r.state_before = static_cast<std::uint32_t>(it->second.state);
          }
          for (const auto& [prefix, ns] : mon.nodes)
            r.lost_flags_before[prefix] = ns.flags & kLostFlags;
        }
        spdlog::info("cdhd-launch: fault: {} {} for {} s{}", r.spec.action, r.node->spec.name,
                     r.spec.down_s,
                     r.spec.action != "stop" && !r.spec.restart ? " (no restart)" : "");
        r.start = Clock::now();
        if (r.spec.action == "stop") {
          r.node->child.signal(SIGSTOP);
        } else if (r.spec.action == "kill") {
          r.node->kill();
        } else {
          r.node->stop(stop_timeout);
        }
        r.phase = Phase::kDown;
      } else if (r.phase == Phase::kDown &&
                 now >= r.start + std::chrono::milliseconds(std::llround(r.spec.down_s * 1e3))) {
        if (r.spec.action == "stop") {
          r.node->child.signal(SIGCONT);
        } else if (r.spec.restart) {
          try {
            r.node->start();
          } catch (const std::exception& e) {
            failures.push_back("restart of " + r.node->spec.name + ": " + e.what());
          }
        }
        r.resume = Clock::now();
        r.phase = (r.spec.action == "stop" || r.spec.restart) ? Phase::kResumed : Phase::kDone;
      } else if (r.phase == Phase::kResumed) {
        bool back = true;
        {
          std::lock_guard<std::mutex> lock(mon.m);
          if (mon.last_at <= r.resume) back = false;
          for (std::uint32_t i = 0; back && i < mon.last.source_count; ++i) {
            const msg::SourceState& s = mon.last.sources[i];
            const bool wanted =
                r.source != 0 ? s.source_id == r.source : r.full_before.count(s.source_id) != 0;
            if (wanted && !(s.weight >= 1.0 && s.mode == msg::SourceMode::kActive)) back = false;
          }
          // A node without a source (the robot) must be heard again in its state from
          // before; a source is back when the master has it at full weight. Peers: no lost
          // master / peer they did not report before, among the statuses heard since the
          // resume (a status this launcher no longer receives is listed, not waited for).
          const std::string& st = r.node->spec.status;
          if (back && !st.empty() && r.source == 0) {
            const auto it = mon.nodes.find(st);
            back = it != mon.nodes.end() && mon.node_seen[st] > r.resume &&
                   static_cast<std::uint32_t>(it->second.state) == r.state_before;
          }
          for (const auto& [prefix, ns] : mon.nodes) {
            if (!back) break;
            const std::uint32_t before =
                r.lost_flags_before.count(prefix) ? r.lost_flags_before[prefix] : 0u;
            if (mon.node_seen[prefix] > r.resume && (ns.flags & kLostFlags & ~before) != 0) {
              back = false;
            }
          }
          if (back) {
            for (const auto& [prefix, ns] : mon.nodes) {
              if (mon.node_seen[prefix] <= r.resume) r.silent_statuses.push_back(prefix);
            }
          }
        }
        if (back) {
          r.back = now;
          r.phase = Phase::kBack;
          spdlog::info("cdhd-launch: {} {}: the system is back {:.2f} s after the resume",
                       r.spec.action, r.node->spec.name,
                       std::chrono::duration<double>(now - r.resume).count());
        }
      } else if (r.phase == Phase::kBack &&
                 now >= r.back + std::chrono::milliseconds(std::llround(r.spec.grace_s * 1e3))) {
        r.phase = Phase::kDone;
      }
    }
    if (!started || now < next_line) continue;
    next_line += std::chrono::seconds(1);

    // One line per second.
    std::lock_guard<std::mutex> lock(mon.m);
    const msg::DeviceStatus& st = mon.last;
    std::ostringstream line;
    json jl = {{"t_s", std::round(since(now))}};
    char head[96];
    std::snprintf(head, sizeof head, "[%3.0f s] %-8s poses %4llu/s", since(now),
                  mon.have_status ? std::string(msg::to_string(st.state)).c_str() : "-",
                  static_cast<unsigned long long>(st.counters.poses -
                                                  std::min(prev_poses, st.counters.poses)));
    prev_poses = st.counters.poses;
    line << head;
    jl["poses"] = st.counters.poses;
    jl["state"] = mon.have_status ? std::string(msg::to_string(st.state)) : std::string("-");
    std::uint64_t lost_total = 0;
    for (std::uint32_t i = 0; i < st.source_count && mon.have_status; ++i) {
      const msg::SourceState& s = st.sources[i];
      const auto it = name_of_source.find(s.source_id);
      const std::string name =
          it != name_of_source.end() ? it->second : "id" + std::to_string(s.source_id);
      const msg::SourceState prev =
          prev_sources.count(s.source_id) ? prev_sources[s.source_id] : msg::SourceState{};
      const std::uint64_t acc = s.accepted - std::min(prev.accepted, s.accepted);
      const std::uint64_t miss =
          s.deadline_missed - std::min(prev.deadline_missed, s.deadline_missed);
      const std::uint64_t lost = s.lost - std::min(prev.lost, s.lost);
      lost_total += lost;
      std::vector<double>& r = mon.tick[s.source_id].rtt_us;
      std::sort(r.begin(), r.end());
      const double p50 = common::sorted_percentile(r, 0.5),
                   p99 = common::sorted_percentile(r, 0.99);
      char buf[160];
      std::snprintf(buf, sizeof buf, " | %s %4llu/s w%.1f rtt %.0f/%.0f us miss %llu", name.c_str(),
                    static_cast<unsigned long long>(acc), s.weight, p50, p99,
                    static_cast<unsigned long long>(miss));
      line << buf;
      jl["sources"][name] = {{"rate", acc},       {"weight", s.weight},      {"rtt_p50_us", p50},
                             {"rtt_p99_us", p99}, {"deadline_missed", miss}, {"lost", lost}};
      r.clear();
      if (it != name_of_source.end()) {
        StreamBudget& b = streams["master <- " + name + " servo_cf"];
        b.stream = "master <- " + name + " servo_cf";
        if (excused(name)) {
          b.excused_missed += miss;
        } else {
          b.samples += acc;
          b.missed += miss;
          b.lost += lost;
          b.counted = true;
        }
      }
      prev_sources[s.source_id] = s;
    }
    for (const auto& [prefix, ns] : mon.nodes) {
      const std::string name = node_of_prefix.count(prefix) ? node_of_prefix[prefix] : prefix;
      msg::NodeStatus prev = prev_nodes.count(prefix) ? prev_nodes[prefix] : msg::NodeStatus{};
      if (ns.received < prev.received || ns.cycles < prev.cycles)
        prev = msg::NodeStatus{};  // restarted
      const std::uint64_t rx = ns.received - prev.received;
      const std::uint64_t miss =
          ns.deadline_missed - std::min(prev.deadline_missed, ns.deadline_missed);
      const std::uint64_t lost = ns.lost - std::min(prev.lost, ns.lost);
      lost_total += lost;
      char buf[160];
      std::snprintf(buf, sizeof buf, " | %s %s rx %llu/s miss %llu", name.c_str(),
                    std::string(msg::to_string(ns.state)).c_str(),
                    static_cast<unsigned long long>(rx), static_cast<unsigned long long>(miss));
      line << buf;
      jl["nodes"][name] = {{"state", std::string(msg::to_string(ns.state))},
                           {"received", rx},
                           {"deadline_missed", miss},
                           {"lost", lost},
                           {"force_n", norm3(ns.force)}};
      StreamBudget& b = streams[name + " inputs"];
      b.stream = name + " inputs";
      b.check_lost = false;
      if (excused(name)) {
        b.excused_missed += miss;
      } else if (prev_nodes.count(prefix)) {
        b.samples += rx;
        b.missed += miss;
        b.lost += lost;
        b.counted = true;
      }
      prev_nodes[prefix] = ns;
    }
    char tail[160];
    std::snprintf(tail, sizeof tail, " | lost %llu | F %.2f N | T %.2f..%.2f N",
                  static_cast<unsigned long long>(lost_total), force_norm(st.wrench),
                  mon.tick_tension_min < 1e299 ? mon.tick_tension_min : 0.0,
                  mon.tick_tension_max > -1e299 ? mon.tick_tension_max : 0.0);
    line << tail;
    jl["lost"] = lost_total;
    jl["force_n"] = force_norm(st.wrench);
    jl["force_max_n"] = mon.tick_force_max;
    jl["tension_min_n"] = mon.tick_tension_min < 1e299 ? mon.tick_tension_min : 0.0;
    jl["tension_max_n"] = mon.tick_tension_max > -1e299 ? mon.tick_tension_max : 0.0;
    for (const auto& n : nodes) {
      if (n->child.running()) jl["rss_kb"][n->spec.name] = rss_kb(n->child.pid());
    }
    mon.tick_tension_min = 1e300;
    mon.tick_tension_max = -1e300;
    mon.tick_force_max = 0.0;
    if (!quiet) std::printf("%s\n", line.str().c_str());
    std::fflush(stdout);
    lines.push_back(jl);
  }

  // Stop: the master first (its summary then covers the run with every source up), then the
  // others in reverse start order.
  const double elapsed = since(Clock::now());
  std::string state_before_stop = "-", reason_before_stop = "-";
  {
    std::lock_guard<std::mutex> lock(mon.m);
    if (mon.have_status) {
      state_before_stop = std::string(msg::to_string(mon.last.state));
      reason_before_stop = std::string(msg::to_string(mon.last.reason));
    }
  }
  for (FaultRun& r : fault_runs) {
    if (r.phase == FaultRun::Phase::kDown && r.spec.action == "stop") r.node->child.signal(SIGCONT);
  }
  master->stop(stop_timeout);
  for (auto it = nodes.rbegin(); it != nodes.rend(); ++it) (*it)->stop(stop_timeout);
  node_readers.clear();
  status_reader.reset();
  participant.reset();
  std::this_thread::sleep_for(std::chrono::milliseconds(100));

  // ---- Report ----
  struct Check {
    std::string name;
    bool ok;
    std::string detail;
  };
  std::vector<Check> checks;
  const auto check = [&](std::string name, bool ok, std::string detail) {
    checks.push_back({std::move(name), ok, std::move(detail)});
  };
  const auto fmt2 = [](double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%.3g", v);
    return std::string(b);
  };
  report["system"] = {{"file", system_path},  {"device", sys.device},      {"robot", sys.robot},
                      {"env", sys.env},       {"domain", sys.domain},      {"profile", sys.profile},
                      {"elapsed_s", elapsed}, {"interrupted", interrupted}};
  report["lines"] = lines;
  json jnodes = json::object();
  json master_summary;
  for (const auto& n : nodes) {
    json jn = {{"kind", n->spec.kind},
               {"runs", n->runs},
               {"exit_codes", n->exit_codes},
               {"unexpected_exits", n->unexpected_exits},
               {"killed_exit_codes", n->killed_codes},
               {"summaries", json::array()}};
    for (std::size_t i = 0; i < n->summaries.size(); ++i) {
      const std::string& f = n->summaries[i];
      if (n->killed_summaries.count(i) != 0) {  // a killed run writes none
        jn["summaries"].push_back({{"killed", true}, {"file", f}});
        continue;
      }
      std::ifstream in(f);
      json s;
      if (in) {
        try {
          in >> s;
        } catch (const std::exception& e) {
          s = {{"error", std::string("unreadable: ") + e.what()}};
        }
      } else {
        s = {{"error", "not written: " + f}};
      }
      jn["summaries"].push_back(s);
    }
    if (n.get() == master && !jn["summaries"].empty()) master_summary = jn["summaries"].back();
    const std::size_t killed_runs = n->killed_summaries.size();
    const bool clean =
        std::all_of(n->exit_codes.begin(), n->exit_codes.end(), [](int c) { return c == 0; }) &&
        n->unexpected_exits.empty();
    std::string codes;
    for (int c : n->exit_codes) codes += (codes.empty() ? "" : ",") + std::to_string(c);
    check(n->spec.name + " ran and stopped cleanly", clean,
          "exit code(s) " + codes + (n->unexpected_exits.empty() ? "" : ", ended on its own") +
              (n->killed_codes.empty()
                   ? ""
                   : ", " + std::to_string(n->killed_codes.size()) + " run(s) killed as planned"));
    bool summaries_ok = true;
    for (const json& s : jn["summaries"]) summaries_ok = summaries_ok && !s.contains("error");
    check(n->spec.name + " wrote its summary", summaries_ok,
          std::to_string(n->summaries.size() - killed_runs) + " file(s)" +
              (killed_runs > 0 ? " (" + std::to_string(killed_runs) + " killed run(s) wrote none)"
                               : ""));
    jnodes[n->spec.name] = jn;
  }
  report["nodes"] = jnodes;
  for (const std::string& f : failures) check("no node failed", false, f);

  // Streams: the master's sources and the nodes' inputs, outside the planned outage.
  json jstreams = json::array();
  for (const auto& [key, b] : streams) {
    const double miss_frac =
        b.samples + b.missed > 0
            ? static_cast<double>(b.missed) / static_cast<double>(b.samples + b.missed)
            : 0.0;
    const double lost_frac =
        b.samples > 0 ? static_cast<double>(b.lost) / static_cast<double>(b.samples) : 0.0;
    jstreams.push_back({{"stream", key},
                        {"samples", b.samples},
                        {"deadline_missed", b.missed},
                        {"lost", b.lost},
                        {"excused_deadline_missed", b.excused_missed},
                        {"deadline_miss_fraction", miss_frac},
                        {"lost_fraction", lost_frac}});
    check(key + ": deadline misses within budget",
          b.counted && b.samples > 0 && miss_frac <= sys.budgets.deadline_miss_fraction,
          fmt2(miss_frac) + " of " + std::to_string(b.samples + b.missed) + " (budget " +
              fmt2(sys.budgets.deadline_miss_fraction) + ")");
    if (b.check_lost) {
      check(key + ": lost samples within budget", lost_frac <= sys.budgets.lost_fraction,
            fmt2(lost_frac) + " (" + std::to_string(b.lost) + ", budget " +
                fmt2(sys.budgets.lost_fraction) + ")");
    }
  }
  report["streams"] = jstreams;

  // Round-trip paths, side by side, from the master's summary.
  json jpaths = json::array();
  const std::uint64_t cycles =
      master_summary.contains("cycles") ? master_summary["cycles"].get<std::uint64_t>() : 0;
  for (const auto& n : nodes) {
    if (n->spec.kind != "source") continue;
    json src;
    if (master_summary.contains("sources")) {
      for (const json& s : master_summary["sources"]) {
        if (s.value("id", 0u) == n->spec.source_id) src = s;
      }
    }
    const double p50 = src.is_null() ? 0.0 : src["rtt_us"].value("p50", 0.0);
    const double p99 = src.is_null() ? 0.0 : src["rtt_us"].value("p99", 0.0);
    const std::uint64_t count = src.is_null() ? 0 : src.value("rtt_count", std::uint64_t{0});
    jpaths.push_back(
        {{"source", n->spec.name},
         {"id", n->spec.source_id},
         {"path", n->spec.path.empty() ? "pose -> " + n->spec.name + " -> master" : n->spec.path},
         {"count", count},
         {"p50_us", p50},
         {"p99_us", p99},
         {"p999_us", src.is_null() ? 0.0 : src["rtt_us"].value("p999", 0.0)},
         {"max_us", src.is_null() ? 0.0 : src["rtt_us"].value("max", 0.0)},
         {"deadline_misses", src.is_null() ? 0 : src.value("deadline_misses", 0)},
         {"dip_cycles", src.is_null() ? 0 : src.value("dip_cycles", 0)}});
    if (!n->spec.path_adds.empty()) {
      // The composed path: the master's round trip plus each hop's latency from the nodes'
      // summaries (percentiles do not add exactly: p50s add to a typical figure, p99s to a
      // bound of the tail).
      double c50 = p50, c99 = p99;
      json hops = json::array();
      bool complete = count > 0;
      for (const std::string& hop : split(n->spec.path_adds)) {
        const std::string node_name = hop.substr(0, hop.find(':'));
        const std::string key = hop.substr(hop.find(':') + 1);
        json h;
        if (jnodes.contains(node_name) && !jnodes[node_name]["summaries"].empty()) {
          const json& sm = jnodes[node_name]["summaries"].back();
          if (sm.contains(key)) h = sm[key];
        }
        if (h.is_null() || !h.contains("p50")) {
          complete = false;
          hops.push_back({{"hop", hop}, {"missing", true}});
          continue;
        }
        c50 += h.value("p50", 0.0);
        c99 += h.value("p99", 0.0);
        hops.push_back(
            {{"hop", hop}, {"p50_us", h.value("p50", 0.0)}, {"p99_us", h.value("p99", 0.0)}});
      }
      jpaths.back()["composed"] = {
          {"path", n->spec.path}, {"p50_us", c50},
          {"p99_us", c99},        {"measured", "pose -> " + n->spec.name + " -> master"},
          {"hops", hops},         {"complete", complete}};
      check(n->spec.name + ": composed path " + n->spec.path + " p99 within budget",
            complete && c99 <= sys.budgets.composed_rtt_p99_us,
            fmt2(c99) + " us (p50 " + fmt2(c50) + " us, budget " +
                fmt2(sys.budgets.composed_rtt_p99_us) + " us)" +
                (complete ? "" : ", a hop is missing"));
    }
    check(n->spec.name + ": round trip p99 within budget",
          count > 0 && p99 <= sys.budgets.rtt_p99_us,
          fmt2(p99) + " us over " + std::to_string(count) + " answers (budget " +
              fmt2(sys.budgets.rtt_p99_us) + " us)");
    const double share =
        cycles > 0 ? static_cast<double>(count) / static_cast<double>(cycles) : 0.0;
    check(n->spec.name + ": answered most poses", share >= sys.budgets.min_rate_fraction,
          fmt2(share) + " of " + std::to_string(cycles) + " cycles used (budget " +
              fmt2(sys.budgets.min_rate_fraction) + ")");
  }
  report["paths"] = jpaths;

  // The master's loop stalls, from its status: a jump of its skipped periods between two
  // statuses of more than 50 periods (50 ms at 1 kHz; its stall threshold is
  // loop.stall_periods). In a window of a planned freeze of the master: planned. Else, when
  // the stall witness was stalled in the same window for at least half the stall: the
  // machine's.
  witness.stop();
  struct WitnessGap {
    double from_s, to_s;
    int cpu;
  };
  std::vector<WitnessGap> witness_gaps;
  for (const common::StallWitness::Gap& g : witness.gaps()) {
    const auto at = [&](std::int64_t ns) {
      return mon.session(mon.raw(Clock::time_point(std::chrono::nanoseconds(ns))));
    };
    witness_gaps.push_back({at(g.from_ns), at(g.to_ns), g.cpu});
  }
  const double master_rate = master_summary.value("rate_hz", 1000.0);
  struct StallSeen {
    double from_s, to_s;
    std::uint64_t periods;
    bool planned;
    bool machine = false;
  };
  std::vector<StallSeen> stalls_seen;
  for (std::size_t i = 1; i < mon.status_forces.size(); ++i) {
    const Monitor::StatusForce& a = mon.status_forces[i - 1];
    const Monitor::StatusForce& b = mon.status_forces[i];
    if (b.seq <= a.seq || b.skipped < a.skipped + 50) continue;
    StallSeen st{mon.session(a.t), mon.session(b.t) + 0.1, b.skipped - a.skipped, false};
    for (const FaultRun& r : fault_runs) {
      if (r.node != master || r.phase == FaultRun::Phase::kPending) continue;
      const double fs = std::chrono::duration<double>(r.start - t0).count();
      const double fe = r.resume != Clock::time_point{}
                            ? std::chrono::duration<double>(r.resume - t0).count()
                            : elapsed;
      if (st.to_s >= fs - 0.05 && st.from_s <= fe + 0.1) st.planned = true;
    }
    const double stall_s = static_cast<double>(st.periods) / master_rate;
    st.machine =
        !st.planned && witness.fifo() &&
        std::any_of(witness_gaps.begin(), witness_gaps.end(), [&](const WitnessGap& g) {
          return g.to_s >= st.from_s && g.from_s <= st.to_s && g.to_s - g.from_s >= 0.5 * stall_s;
        });
    stalls_seen.push_back(st);
  }
  json jstalls = json::array();
  int unplanned = 0, machine_stalls = 0;
  for (const StallSeen& st : stalls_seen) {
    unplanned += st.planned || st.machine ? 0 : 1;
    machine_stalls += st.machine ? 1 : 0;
    jstalls.push_back({{"from_s", st.from_s},
                       {"to_s", st.to_s},
                       {"periods", st.periods},
                       {"planned", st.planned},
                       {"machine", st.machine}});
  }
  report["loop_stalls"] = jstalls;
  json jgaps = json::array();
  for (const WitnessGap& g : witness_gaps)
    jgaps.push_back({{"from_s", g.from_s}, {"to_s", g.to_s}, {"cpu", g.cpu}});
  report["machine_stalls"] = {{"witness_fifo", witness.fifo()},
                              {"witness_pinned", witness.pinned()},
                              {"gaps", jgaps},
                              {"gaps_not_kept", witness.dropped()}};
  const auto in_stall = [&](double a, double b) {
    return std::any_of(stalls_seen.begin(), stalls_seen.end(),
                       [&](const StallSeen& st) { return b >= st.from_s - 0.05 && a <= st.to_s; });
  };

  // The master's view: state, tensions in bounds, force steps.
  if (master_summary.contains("extremes")) {
    const json& x = master_summary["extremes"];
    const double tmin = x.value("t_min_n", 0.0), tmax = x.value("t_max_n", 0.0),
                 tol = sys.budgets.tension_tolerance_n;
    const double lo = std::min(x.value("motor_tension_min_n", 0.0), x.value("tension_min_n", 0.0));
    const double hi = std::max(x.value("motor_tension_max_n", 0.0), x.value("tension_max_n", 0.0));
    check("every cable in [t_min, t_max] throughout (every cycle)",
          lo >= tmin - tol && hi <= tmax + tol && x.value("distributed_cycles", 0) > 0,
          "[" + fmt2(lo) + ", " + fmt2(hi) + "] N in [" + fmt2(tmin) + ", " + fmt2(tmax) + "] N, " +
              std::to_string(x.value("distributed_cycles", 0)) + " distributed cycles");
    const double step = x.value("max_force_step_n", 1e9);
    // Freezes of the master drop its force to the pretension (its stall: see the faults):
    // then the whole run's largest change between two cycles is that drop, and the check
    // takes the status samples outside those freezes instead.
    std::vector<std::pair<double, double>> master_windows;
    for (const FaultRun& r : fault_runs) {
      if (r.node != master || r.phase == FaultRun::Phase::kPending) continue;
      const double a = std::chrono::duration<double>(r.start - t0).count() - 0.05;
      const double b = r.resume != Clock::time_point{}
                           ? std::chrono::duration<double>(r.resume - t0).count() + 0.1
                           : elapsed;
      master_windows.emplace_back(a, b);
    }
    for (const StallSeen& st : stalls_seen) master_windows.emplace_back(st.from_s - 0.05, st.to_s);
    if (master_windows.empty()) {
      check("no force step (largest change between two cycles)",
            step <= sys.budgets.max_force_step_n,
            fmt2(step) + " N (budget " + fmt2(sys.budgets.max_force_step_n) + " N)");
    } else {
      double outside = 0.0;
      for (std::size_t i = 1; i < mon.status_forces.size(); ++i) {
        const Monitor::StatusForce& a = mon.status_forces[i - 1];
        const Monitor::StatusForce& b = mon.status_forces[i];
        const double ta = mon.session(a.t), tb = mon.session(b.t);
        if (b.seq <= a.seq ||
            std::any_of(master_windows.begin(), master_windows.end(),
                        [&](const auto& w) { return tb >= w.first && ta <= w.second; })) {
          continue;
        }
        outside = std::max(outside, std::sqrt((b.f[0] - a.f[0]) * (b.f[0] - a.f[0]) +
                                              (b.f[1] - a.f[1]) * (b.f[1] - a.f[1]) +
                                              (b.f[2] - a.f[2]) * (b.f[2] - a.f[2])) /
                                        static_cast<double>(b.seq - a.seq));
      }
      check("no force step outside the master's freezes and loop stalls (per status period)",
            outside <= sys.budgets.max_force_step_n,
            fmt2(outside) + " N (budget " + fmt2(sys.budgets.max_force_step_n) +
                " N); whole run between two cycles " + fmt2(step) +
                " N (the stalls' drops to pretension)");
    }
    report["tensions"] = x;
  } else {
    check("master summary has the tension extremes", false, "no master summary");
  }
  if (mon.run_tension_min < 1e299) {
    report["status_tension_range_n"] = {mon.run_tension_min, mon.run_tension_max};
  }
  check("master ENABLED until the stop", state_before_stop == "ENABLED",
        "last status " + state_before_stop + " (" + reason_before_stop + ")");
  // A frozen master (a stop fault of it) stalls its loop once per freeze longer than its
  // stall period: those stalls are planned; any other is not.
  const int planned_stalls =
      static_cast<int>(std::count_if(fault_runs.begin(), fault_runs.end(), [&](const FaultRun& r) {
        return r.node == master && r.phase != FaultRun::Phase::kPending;
      }));
  check("master saw no unplanned stall of its own (beyond the budget) and no second master",
        master_summary.value("stalls", 1000) <=
                planned_stalls + machine_stalls + sys.budgets.max_unplanned_stalls &&
            master_summary.value("foreign_masters", 1) == 0,
        "stalls " + std::to_string(master_summary.value("stalls", -1)) + " (" +
            std::to_string(planned_stalls) + " planned freezes, " + std::to_string(machine_stalls) +
            " the machine's, " + std::to_string(unplanned) + " of its own, budget " +
            std::to_string(sys.budgets.max_unplanned_stalls) + "), foreign masters " +
            std::to_string(master_summary.value("foreign_masters", -1)));
  if (sys.budgets.max_machine_stalls >= 0 || machine_stalls > 0 || !witness_gaps.empty()) {
    check(
        "machine stalls within budget (the stall witness stalled too)",
        sys.budgets.max_machine_stalls < 0 || machine_stalls <= sys.budgets.max_machine_stalls,
        std::to_string(machine_stalls) + " of the master's stalls, " +
            std::to_string(witness_gaps.size()) + " witness gap(s) over 20 ms in all (budget " +
            (sys.budgets.max_machine_stalls < 0 ? std::string("none")
                                                : std::to_string(sys.budgets.max_machine_stalls)) +
            ")");
  }
  // The planned faults: detection, pick-up, fade-in, the largest rendered force change per
  // status period, the cables, from the status samples.
  json jfaults = json::array();
  const double t_lo =
      master_summary.contains("extremes") ? master_summary["extremes"].value("t_min_n", 0.0) : 0.0;
  const double t_hi =
      master_summary.contains("extremes") ? master_summary["extremes"].value("t_max_n", 0.0) : 0.0;
  for (std::size_t k = 0; k < fault_runs.size(); ++k) {
    const FaultRun& r = fault_runs[k];
    const std::string what = r.spec.action + " " + r.node->spec.name + " at " + fmt2(r.spec.at_s) +
                             " s for " + fmt2(r.spec.down_s) + " s";
    json jf = {{"node", r.node->spec.name}, {"action", r.spec.action},
               {"at_s", r.spec.at_s},       {"down_s", r.spec.down_s},
               {"restart", r.spec.restart}, {"kind", r.node->spec.kind},
               {"source_id", r.source}};
    if (r.phase == FaultRun::Phase::kPending) {
      jf["happened"] = false;
      jfaults.push_back(jf);
      check("fault " + what + ": happened", false, "the run ended before it");
      continue;
    }
    jf["happened"] = true;
    const auto sess = [&](Clock::time_point t) {
      return std::chrono::duration<double>(t - t0).count();
    };
    const double ts = sess(r.start);
    const double tr = r.phase >= FaultRun::Phase::kResumed || r.phase == FaultRun::Phase::kDone
                          ? sess(r.resume)
                          : elapsed;
    const bool is_back = r.back != Clock::time_point{};
    const double tb = is_back ? sess(r.back) : elapsed;
    const double t_end = std::min(elapsed, tb + r.spec.grace_s);
    jf["start_s"] = ts;
    jf["resume_s"] = tr;
    jf["back"] = is_back;
    jf["statuses_not_heard_since"] = r.silent_statuses;
    // Detection: a source: the master's state of it leaves full weight; the master: a peer
    // reports it lost; another node: a peer reports its peer lost (or holds).
    double detect = -1.0;
    std::string detected_by;
    if (r.source != 0) {
      for (const Monitor::StatusForce& f : mon.status_forces) {
        const double t = mon.session(f.t);
        if (t < ts) continue;
        for (std::uint32_t i = 0; i < f.sources; ++i) {
          if (f.id[i] == r.source &&
              (f.weight[i] < 1.0F || f.mode[i] != msg::SourceMode::kActive)) {
            detect = t - ts;
            detected_by = "master";
          }
        }
        if (detect >= 0.0) break;
      }
    } else {
      json peers = json::object();
      const std::uint32_t flag = r.node == master ? msg::kNodeMasterLost : msg::kNodePeerLost;
      for (const Monitor::ForceSample& f : mon.forces) {
        const double t = mon.session(f.t);
        if (f.who == "master" || f.who == r.node->spec.status || t < ts || t > tb) continue;
        const std::uint32_t before =
            r.lost_flags_before.count(f.who) ? r.lost_flags_before.at(f.who) : 0u;
        if ((f.flags & flag & ~before) != 0 && !peers.contains(f.who)) {
          peers[f.who] = t - ts;
          if (detect < 0.0 || t - ts < detect) {
            detect = t - ts;
            detected_by = f.who;
          }
        }
      }
      jf["peer_detection_s"] = peers;
    }
    jf["detection_s"] = detect;
    jf["detected_by"] = detected_by;
    jf["pickup_s"] = is_back ? tb - tr : -1.0;
    // Fade-in after the resume: first status with a weight above 0 to full weight, per source.
    json fades = json::object();
    double fade_min = -1.0;
    if (r.phase != FaultRun::Phase::kPending && (r.spec.action == "stop" || r.spec.restart)) {
      std::set<std::uint32_t> ids =
          r.source != 0 ? std::set<std::uint32_t>{r.source} : r.full_before;
      for (const std::uint32_t id : ids) {
        double first = -1.0, full = -1.0, w_first = 0.0;
        bool dipped = false;
        for (const Monitor::StatusForce& f : mon.status_forces) {
          const double t = mon.session(f.t);
          if (t < ts || t > tb + 0.05) continue;
          for (std::uint32_t i = 0; i < f.sources; ++i) {
            if (f.id[i] != id) continue;
            if (f.weight[i] < 1.0F) dipped = true;
            if (t >= tr && f.weight[i] > 0.0F && f.weight[i] < 1.0F && first < 0.0) {
              first = t;
              w_first = f.weight[i];
            }
            if (t >= tr && dipped && f.weight[i] >= 1.0F && full < 0.0) full = t;
          }
        }
        const std::string name = name_of_source.count(id) ? name_of_source[id] : std::to_string(id);
        // The weight rises linearly: from the first status seen with it above 0 (the
        // launcher may hear the master again only after the fade began, after a freeze
        // beyond the lease), the whole fade is (t_full - t_first) / (1 - w_first).
        if (first >= 0.0 && full >= first && w_first <= 0.8) {
          const double fade = (full - first) / (1.0 - w_first);
          fades[name] = fade;
          fade_min = fade_min < 0.0 ? fade : std::min(fade_min, fade);
        } else {
          fades[name] = dipped ? -1.0 : 0.0;  // 0: never left full weight
        }
      }
    }
    jf["fade_in_s"] = fades;
    jf["fade_in_min_s"] = fade_min;
    // Force: the rendered force before the fault (mean over 0.3 s), the source's own force
    // (its NodeStatus) if it has one, the largest change per status period over the window.
    double before = 0.0, own = -1.0;
    std::size_t nb = 0;
    for (const Monitor::StatusForce& f : mon.status_forces) {
      const double t = mon.session(f.t);
      if (t >= ts - 0.3 && t < ts) {
        before += std::sqrt(f.f[0] * f.f[0] + f.f[1] * f.f[1] + f.f[2] * f.f[2]);
        ++nb;
      }
    }
    before = nb > 0 ? before / static_cast<double>(nb) : 0.0;
    if (r.source != 0 && !r.node->spec.status.empty()) {
      double sum = 0.0;
      std::size_t n = 0;
      for (const Monitor::ForceSample& f : mon.forces) {
        const double t = mon.session(f.t);
        if (f.who == r.node->spec.status && t >= ts - 0.3 && t < ts) {
          sum += f.f;
          ++n;
        }
      }
      if (n > 0) own = sum / static_cast<double>(n);
    }
    double worst = 0.0, worst_at = 0.0, lo = 1e300, hi = -1e300, rise = 0.0, rise_at = 0.0;
    for (std::size_t i = 1; i < mon.status_forces.size(); ++i) {
      const Monitor::StatusForce& a = mon.status_forces[i - 1];
      const Monitor::StatusForce& b = mon.status_forces[i];
      const double tb_s = mon.session(b.t);
      if (tb_s < ts - 0.1 || mon.session(a.t) > t_end || b.seq <= a.seq) continue;
      if (b.tension_max > 0.0) {
        lo = std::min(lo, b.tension_min);
        hi = std::max(hi, b.tension_max);
      }
      const double d =
          std::sqrt((b.f[0] - a.f[0]) * (b.f[0] - a.f[0]) + (b.f[1] - a.f[1]) * (b.f[1] - a.f[1]) +
                    (b.f[2] - a.f[2]) * (b.f[2] - a.f[2])) /
          static_cast<double>(b.seq - a.seq);
      if (d > worst) {
        worst = d;
        worst_at = tb_s;
      }
      const double up = (std::sqrt(b.f[0] * b.f[0] + b.f[1] * b.f[1] + b.f[2] * b.f[2]) -
                         std::sqrt(a.f[0] * a.f[0] + a.f[1] * a.f[1] + a.f[2] * a.f[2])) /
                        static_cast<double>(b.seq - a.seq);
      if (up > rise) {
        rise = up;
        rise_at = tb_s;
      }
    }
    const double ref = own >= 0.0 ? own : before;
    const double step_budget =
        sys.budgets.outage_step_fraction * ref + sys.budgets.fault_step_floor_n;
    jf["rendered_force_before_n"] = before;
    jf["source_force_before_n"] = own;
    jf["largest_status_step_n"] = worst;
    jf["largest_status_step_at_s"] = worst_at;
    jf["largest_status_rise_n"] = rise;
    jf["largest_status_rise_at_s"] = rise_at;
    jf["step_budget_n"] = step_budget;
    jf["window_s"] = {ts - 0.1, t_end};
    jf["tension_range_n"] = {lo < 1e299 ? lo : 0.0, hi > -1e299 ? hi : 0.0};
    jf["loop_stall_in_window"] = r.node != master && in_stall(ts - 0.1, t_end);
    jfaults.push_back(jf);
    if (r.spec.down_s >= 0.1 || r.spec.action != "stop") {
      check("fault " + what + ": detected", detect >= 0.0,
            detect >= 0.0 ? fmt2(detect) + " s after it (" + detected_by + ")" : "not detected");
    }
    if (r.spec.action == "stop" || r.spec.restart) {
      check("fault " + what + ": picked up again", is_back,
            is_back ? "back " + fmt2(tb - tr) + " s after the " +
                          (r.spec.action == "stop" ? "SIGCONT" : "restart") +
                          (fade_min >= 0.0 ? ", fade-in " + fmt2(fade_min) + " s" : "")
                    : "not back by the end");
    }
    const bool stalled = r.node != master && in_stall(ts - 0.1, t_end);
    if (r.node == master || stalled) {
      // The master's own freeze (or a loop stall of it in this window): its loop stalled, so it
      // drops to the pretension (its pose is re-estimated from a cold start, the sources' commands
      // are as old as the freeze) and fades every source in again: the drop is the safe state, like
      // a fault's; what must not happen is a rise at once (a stale source at full force).
      check("fault " + what + ": no resumption at full force (through a fade)" +
                (stalled ? " (a loop stall of the master in its window)" : ""),
            rise <= step_budget,
            "largest rise " + fmt2(rise) + " N per status period at " + fmt2(rise_at) +
                " s (budget " + fmt2(sys.budgets.outage_step_fraction) + " x " + fmt2(ref) +
                " N + " + fmt2(sys.budgets.fault_step_floor_n) + " N); the stall's drop to " +
                "pretension " + fmt2(worst) + " N");
    } else {
      check("fault " + what + ": no force step (through a fade)", worst <= step_budget,
            "largest change " + fmt2(worst) + " N per status period at " + fmt2(worst_at) +
                " s (budget " + fmt2(sys.budgets.outage_step_fraction) + " x " + fmt2(ref) +
                " N + " + fmt2(sys.budgets.fault_step_floor_n) + " N)");
    }
    if (lo < 1e299) {
      const double tol = sys.budgets.tension_tolerance_n;
      check("fault " + what + ": every cable in [t_min, t_max]",
            lo >= t_lo - tol && hi <= t_hi + tol,
            "[" + fmt2(lo) + ", " + fmt2(hi) + "] N over its window's status samples");
    }
  }
  report["faults"] = jfaults;

  // Per topic: received and lost (sequence gaps), from the last statuses.
  json jtopics = json::array();
  {
    std::lock_guard<std::mutex> lock(mon.m);
    for (std::uint32_t i = 0; i < mon.last.source_count; ++i) {
      const msg::SourceState& s = mon.last.sources[i];
      const std::string name = name_of_source.count(s.source_id)
                                   ? name_of_source[s.source_id]
                                   : "id" + std::to_string(s.source_id);
      jtopics.push_back(
          {{"topic",
            topics::topic_name(sys.device, topics::kServoCf) + " (" + name + " -> master)"},
           {"received", s.received},
           {"lost", s.lost},
           {"superseded", s.superseded},
           {"lost_fraction", s.received + s.lost > 0 ? static_cast<double>(s.lost) /
                                                           static_cast<double>(s.received + s.lost)
                                                     : 0.0}});
    }
    for (const auto& [prefix, ns] : mon.nodes) {
      const std::string name = node_of_prefix.count(prefix) ? node_of_prefix[prefix] : prefix;
      jtopics.push_back({{"topic", name + " inputs (its last run)"},
                         {"received", ns.received},
                         {"lost", ns.lost},
                         {"lost_fraction", ns.received + ns.lost > 0
                                               ? static_cast<double>(ns.lost) /
                                                     static_cast<double>(ns.received + ns.lost)
                                               : 0.0}});
    }
  }
  report["topics"] = jtopics;
  report["test_drop_percent"] = sys.test_drop_percent;
  // Force envelopes during contact.
  json jenv = json::array();
  for (const Envelope& e : sys.envelopes) {
    std::string who = e.node;
    for (const auto& n : nodes) {
      if (n->spec.name == e.node && !n->spec.status.empty()) who = n->spec.status;
    }
    double lo = 1e300, hi = -1e300;
    std::size_t count = 0;
    for (const Monitor::ForceSample& f : mon.forces) {
      const double t = mon.session(f.t);
      if (f.who != who || t < e.from_s || t > e.to_s) continue;
      const double v = e.quantity == "grasp" ? f.grasp : f.f;
      lo = std::min(lo, v);
      hi = std::max(hi, v);
      ++count;
    }
    const bool ok = count > 0 && lo >= e.min_n && hi <= e.max_n;
    jenv.push_back({{"node", e.node},
                    {"quantity", e.quantity},
                    {"from_s", e.from_s},
                    {"to_s", e.to_s},
                    {"min", e.min_n},
                    {"max", e.max_n},
                    {"samples", count},
                    {"seen_min", count ? lo : 0.0},
                    {"seen_max", count ? hi : 0.0}});
    const std::string unit = e.quantity == "grasp" ? " N·m" : " N";
    check(e.quantity + " of " + e.node + " in [" + fmt2(e.min_n) + ", " + fmt2(e.max_n) + "]" +
              unit + " during " + fmt2(e.from_s) + "-" + fmt2(e.to_s) + " s",
          ok,
          count ? "seen [" + fmt2(lo) + ", " + fmt2(hi) + "]" + unit + " over " +
                      std::to_string(count) + " samples"
                : "no samples");
  }
  report["envelopes"] = jenv;
  // Shared memory.
  const std::vector<std::string> left = stale_segments(shm_before);
  report["shm_segments_left"] = left;
  const bool killed = std::any_of(fault_runs.begin(), fault_runs.end(), [](const FaultRun& r) {
    return r.spec.action == "kill" && r.phase != FaultRun::Phase::kPending;
  });
  report["shm_left_by_kill"] = killed && !left.empty();
  if (sys.check_shm) {
    std::string names;
    for (const std::string& n : left) names += " " + n;
    // A process killed with SIGKILL cannot remove its segments: they are left, mapped by no
    // process (harmless to the restart; tests/tool/check_system_shm.sh). Without a kill a
    // left segment is a failure.
    check("no Fast DDS shared-memory segment left in /dev/shm", left.empty() || killed,
          std::to_string(left.size()) + " new segment(s) no process maps" + names +
              (killed && !left.empty() ? " (after a planned SIGKILL: harmless, see docs/system.md)"
                                       : ""));
  }
  if (interrupted) check("ran to the end", false, "interrupted");

  bool all_ok = true;
  json jchecks = json::array();
  for (const Check& c : checks) {
    all_ok = all_ok && c.ok;
    jchecks.push_back({{"check", c.name}, {"ok", c.ok}, {"detail", c.detail}});
  }
  report["checks"] = jchecks;
  report["ok"] = all_ok;

  // Text report.
  std::ostringstream txt;
  txt << "cdhd system report (" << system_path << "), " << fmt2(elapsed) << " s\n\n";
  txt << "round trip per path (the master's, pose seq echoed back):\n";
  for (const json& p : jpaths) {
    char b[320];
    const std::string measured = p.contains("composed")
                                     ? p["composed"]["measured"].get<std::string>() + " (measured)"
                                     : p["path"].get<std::string>();
    std::snprintf(b, sizeof b, "  %-52s n=%-7llu p50 %7.0f us  p99 %7.0f us  max %7.0f us\n",
                  measured.c_str(),
                  static_cast<unsigned long long>(p["count"].get<std::uint64_t>()),
                  p["p50_us"].get<double>(), p["p99_us"].get<double>(), p["max_us"].get<double>());
    txt << b;
    if (p.contains("composed")) {
      const json& c = p["composed"];
      std::snprintf(b, sizeof b, "  %-52s           p50 %7.0f us  p99 %7.0f us  (+ the hops:",
                    c["path"].get<std::string>().c_str(), c["p50_us"].get<double>(),
                    c["p99_us"].get<double>());
      txt << b;
      for (const json& h : c["hops"]) {
        txt << " " << h["hop"].get<std::string>();
        if (h.contains("p50_us")) {
          std::snprintf(b, sizeof b, " %.0f/%.0f", h["p50_us"].get<double>(),
                        h["p99_us"].get<double>());
          txt << b;
        } else {
          txt << " missing";
        }
      }
      txt << ")\n";
    }
  }
  txt << "\nstreams (outside the planned outage):\n";
  for (const json& s : jstreams) {
    char b[256];
    std::snprintf(b, sizeof b, "  %-36s samples %8llu  deadline missed %6llu (%.4f)  lost %6llu\n",
                  s["stream"].get<std::string>().c_str(),
                  static_cast<unsigned long long>(s["samples"].get<std::uint64_t>()),
                  static_cast<unsigned long long>(s["deadline_missed"].get<std::uint64_t>()),
                  s["deadline_miss_fraction"].get<double>(),
                  static_cast<unsigned long long>(s["lost"].get<std::uint64_t>()));
    txt << b;
  }
  if (!jfaults.empty()) {
    txt << "\nfaults (session s; detection from the fault, pick-up from the restart / SIGCONT "
           "to full weight):\n";
    for (const json& f : jfaults) {
      if (!f.value("happened", false)) continue;
      char b[320];
      std::snprintf(b, sizeof b,
                    "  %-5s %-7s at %6.2f s for %5.2f s: detected %6.3f s, picked up %6.3f s, "
                    "fade-in %5.3f s, largest step %5.2f N/period (budget %5.2f), cables "
                    "%.2f..%.2f N\n",
                    f["action"].get<std::string>().c_str(), f["node"].get<std::string>().c_str(),
                    f["start_s"].get<double>(), f["down_s"].get<double>(),
                    f["detection_s"].get<double>(), f["pickup_s"].get<double>(),
                    f["fade_in_min_s"].get<double>(), f["largest_status_step_n"].get<double>(),
                    f["step_budget_n"].get<double>(), f["tension_range_n"][0].get<double>(),
                    f["tension_range_n"][1].get<double>());
      txt << b;
      if (!f["statuses_not_heard_since"].empty()) {
        txt << "        (statuses not heard again since: " << f["statuses_not_heard_since"].dump()
            << ")\n";
      }
    }
  }
  txt << "\ntopics (received, lost by sequence gaps" +
             (sys.test_drop_percent > 0
                  ? ", TEST drop " + std::to_string(sys.test_drop_percent) + " % of data messages"
                  : std::string()) +
             "):\n";
  for (const json& t : jtopics) {
    char b[256];
    std::snprintf(b, sizeof b, "  %-44s received %8llu  lost %7llu (%.4f)\n",
                  t["topic"].get<std::string>().c_str(),
                  static_cast<unsigned long long>(t["received"].get<std::uint64_t>()),
                  static_cast<unsigned long long>(t["lost"].get<std::uint64_t>()),
                  t["lost_fraction"].get<double>());
    txt << b;
  }
  txt << "\nchecks:\n";
  for (const Check& c : checks) {
    txt << "  [" << (c.ok ? " ok " : "FAIL") << "] " << c.name << ": " << c.detail << "\n";
  }
  txt << "\nresult: " << (all_ok ? "every budget met" : "BUDGET MISSED") << "\n";
  {
    if (!common::write_summary_file(report_dir + "/report.json", report)) {
      std::fprintf(stderr, "cdhd-launch: cannot write %s/report.json\n", report_dir.c_str());
    }
    std::ofstream t(report_dir + "/report.txt");
    t << txt.str();
  }
  std::printf("\n%s", txt.str().c_str());
  std::printf("report: %s/report.json, %s/report.txt\n", report_dir.c_str(), report_dir.c_str());
  if (interrupted) return 130;
  rc = all_ok ? 0 : 1;
  return rc;
}
