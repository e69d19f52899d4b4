// `cdhd-launch`: runs the whole system described by a YAML (deploy/system/system.yaml): the
// master on the simulated device and the remote nodes (mapper, robot simulator, virtual
// environment, echo) as separate processes on one DDS domain; stops and restarts one source
// mid-run; prints one line per second from the master's <dev>/status and the nodes'
// <node>/status; stops every process with SIGTERM (also on Ctrl-C); gathers every node's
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
#include "cdhd/common/topics.hpp"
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
  double outage_step_fraction = 0.5;    // restart: largest 10 ms force change / the source's force
  double max_force_step_n = 1.0;        // largest rendered force change between two cycles
  double tension_tolerance_n = 1e-6;    // cables in [t_min - tol, t_max + tol]
  double min_rate_fraction = 0.5;       // each source delivered at least this share of poses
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
  std::string restart_node;  // "" : none
  double restart_at_s = 0, restart_down_s = 1;
  double outage_grace_s = 2;  // after the source returned, its fade-in and first misses
  std::vector<NodeSpec> nodes;
  std::vector<Envelope> envelopes;
  Budgets budgets;
  bool check_shm = true;
};

SystemSpec load_system(const std::string& path) {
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
            },
            {.optional = true});
  y.number("duration_s", &s.duration_s,
           {.min = 1, .max = 86400, .unit = "s", .optional = true, .doc = "from the first status"});
  y.number("stop_timeout_s", &s.stop_timeout_s,
           {.min = 0.5, .max = 120, .unit = "s", .optional = true, .doc = "SIGTERM, then SIGKILL"});
  y.number("startup_timeout_s", &s.startup_timeout_s,
           {.min = 1, .max = 600, .unit = "s", .optional = true, .doc = "until the first status"});
  y.section(
      "restart",
      [&](common::YamlSchema& r) {
        r.text("node", &s.restart_node, {.non_empty = false, .doc = "a source node; \"\": none"});
        r.number("at_s", &s.restart_at_s, {.min = 0, .max = 86400, .unit = "s"});
        r.number("down_s", &s.restart_down_s,
                 {.min = 0, .max = 600, .unit = "s", .optional = true, .doc = "stopped this long"});
        r.number("grace_s", &s.outage_grace_s,
                 {.min = 0,
                  .max = 600,
                  .unit = "s",
                  .optional = true,
                  .doc = "the outage's budget window ends this long after the source returned"});
      },
      {.optional = true, .doc = "a source that stops and comes back"});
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
  y.section("budgets",
            [&](common::YamlSchema& b) {
              Budgets& g = s.budgets;
              b.number("deadline_miss_fraction", &g.deadline_miss_fraction,
                       {.min = 0, .max = 1, .optional = true});
              b.number("lost_fraction", &g.lost_fraction, {.min = 0, .max = 1, .optional = true});
              b.number("rtt_p99_us", &g.rtt_p99_us,
                       {.min = 1, .max = 1e7, .unit = "us", .optional = true});
              b.number("composed_rtt_p99_us", &g.composed_rtt_p99_us,
                       {.min = 1, .max = 1e7, .unit = "us", .optional = true});
              b.number("outage_step_fraction", &g.outage_step_fraction,
                       {.min = 0, .max = 10, .optional = true});
              b.number("max_force_step_n", &g.max_force_step_n,
                       {.min = 0, .max = 100, .unit = "N", .optional = true});
              b.number("tension_tolerance_n", &g.tension_tolerance_n,
                       {.min = 0, .max = 10, .unit = "N", .optional = true});
              b.number("min_rate_fraction", &g.min_rate_fraction,
                       {.min = 0, .max = 1, .optional = true});
            },
            {.optional = true});
  y.boolean("check_shm", &s.check_shm,
            {.optional = true, .doc = "no Fast DDS shared-memory segment left after the run"});
  y.read(YAML::LoadFile(path), path);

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
  if (!s.restart_node.empty()) {
    const auto it = std::find_if(s.nodes.begin(), s.nodes.end(),
                                 [&](const NodeSpec& n) { return n.name == s.restart_node; });
    if (it == s.nodes.end() || it->kind == "master") {
      throw common::ConfigError("restart.node", "not a node of the list other than the master");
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

std::string fmt_s(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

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
  std::map<std::uint32_t, SourceTick> tick;  // by source id, since the last line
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
    double f;      // |F| N
    double grasp;  // |τρ| N·m
  };
  std::vector<ForceSample> forces;
  /// The rendered force of every status sample: (session time s, status seq, F).
  struct StatusForce {
    double t;
    std::uint64_t seq;
    std::array<double, 3> f;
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
  app.add_option("--report-dir", report_dir, "node logs, summaries and the report go here")
      ->capture_default_str();
  app.add_option("--duration", duration, "run this long [s] (system: duration_s)")
      ->check(common::finite_in(1.0, 86400.0));
  app.add_option("--domain", domain, "DDS domain id (system: dds.domain)")
      ->check(CLI::Range(0, 232));
  app.add_option("--profile", profile, "participant profile (system: dds.profile)");
  app.add_option("--disable", disable, "do not start this node (repeatable)");
  app.add_flag("--no-restart", no_restart, "do not stop and restart the restart.node");
  app.add_flag("--quiet", quiet, "no per-second line");
  app.add_flag("--no-fifo", no_fifo, "start every node with normal scheduling (no fifo_priority)");
  app.footer(
      "\nThe system YAML names the nodes (executable, args with ${device} ${robot} ${env} "
      "${mapper} ${profile} ${domain} ${system_dir} ${deploy_dir} placeholders, cpus, kind, "
      "source_id, status prefix), the restart, force envelopes and the budgets "
      "(docs/system.md). Exit: 0 every budget met, 1 a budget missed or a node failed, 2 a "
      "config error, 130 interrupted.");
  CLI11_PARSE(app, argc, argv);

  SystemSpec sys;
  std::vector<std::unique_ptr<Node>> nodes;
  try {
    if (system_path.empty()) throw common::ConfigError("--system", "no system YAML found");
    sys = load_system(system_path);
    if (duration) sys.duration_s = *duration;
    if (domain) sys.domain = *domain;
    if (profile) sys.profile = *profile;
    if (no_restart) sys.restart_node.clear();
    if (!sys.restart_node.empty() && !(sys.restart_at_s < sys.duration_s)) {
      throw common::ConfigError("restart.at_s", "must be before the duration");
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
      nodes.push_back(std::move(n));
    }
    if (std::none_of(nodes.begin(), nodes.end(),
                     [](const auto& n) { return n->spec.kind == "master"; })) {
      throw common::ConfigError("nodes", "the master is switched off");
    }
    if (!sys.restart_node.empty() && std::none_of(nodes.begin(), nodes.end(), [&](const auto& n) {
          return n->spec.name == sys.restart_node;
        })) {
      spdlog::warn("cdhd-launch: restart.node '{}' is switched off: no restart", sys.restart_node);
      sys.restart_node.clear();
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
      mon.status_forces.push_back(
          {mon.raw(now), s.header.seq, {s.wrench[0], s.wrench[1], s.wrench[2]}});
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
        ++mon.node_samples[prefix];
        if (mon.have_status) {
          mon.forces.push_back({mon.raw(now), prefix, norm3(s.force), std::abs(s.grasp_moment)});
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
  // The planned outage: from the stop until grace_s after the source delivers at full weight.
  enum class Outage { kBefore, kDown, kStarted, kReturned, kDone } outage = Outage::kBefore;
  Clock::time_point outage_start{}, outage_returned{}, restart_at{};
  Node* restart = nullptr;
  std::uint32_t restart_source = 0;
  for (auto& n : nodes) {
    if (n->spec.name == sys.restart_node) {
      restart = n.get();
      restart_source = n->spec.kind == "source" ? n->spec.source_id : 0;
    }
  }
  double outage_s = 0.0;
  bool source_returned = restart == nullptr;
  const auto excused = [&](const std::string& node_name) {
    return restart != nullptr && node_name == restart->spec.name && outage != Outage::kBefore &&
           outage != Outage::kDone;
  };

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
    // The restart.
    if (restart != nullptr && started) {
      if (outage == Outage::kBefore && since(now) >= sys.restart_at_s) {
        spdlog::info("cdhd-launch: stopping {} (a source that stops and comes back)",
                     restart->spec.name);
        outage_start = now;
        restart->stop(stop_timeout);
        restart_at =
            Clock::now() + std::chrono::milliseconds(std::llround(sys.restart_down_s * 1e3));
        outage = Outage::kDown;
      } else if (outage == Outage::kDown && now >= restart_at) {
        try {
          restart->start();
        } catch (const std::exception& e) {
          failures.push_back("restart of " + restart->spec.name + ": " + e.what());
        }
        outage = Outage::kStarted;
      } else if (outage == Outage::kStarted) {
        bool back = restart_source == 0;
        {
          std::lock_guard<std::mutex> lock(mon.m);
          for (std::uint32_t i = 0; i < mon.last.source_count; ++i) {
            const msg::SourceState& s = mon.last.sources[i];
            if (s.source_id == restart_source && s.weight >= 1.0 &&
                s.mode == msg::SourceMode::kActive) {
              back = true;
            }
          }
        }
        if (back) {
          outage_returned = now;
          outage_s = std::chrono::duration<double>(now - outage_start).count();
          source_returned = true;
          spdlog::info("cdhd-launch: {} back at full weight {:.2f} s after its stop",
                       restart->spec.name, outage_s);
          outage = Outage::kReturned;
        }
      } else if (outage == Outage::kReturned &&
                 now >= outage_returned +
                            std::chrono::milliseconds(std::llround(sys.outage_grace_s * 1e3))) {
        outage = Outage::kDone;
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
               {"summaries", json::array()}};
    for (const std::string& f : n->summaries) {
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
    const bool clean =
        std::all_of(n->exit_codes.begin(), n->exit_codes.end(), [](int c) { return c == 0; }) &&
        n->unexpected_exits.empty();
    std::string codes;
    for (int c : n->exit_codes) codes += (codes.empty() ? "" : ",") + std::to_string(c);
    check(n->spec.name + " ran and stopped cleanly", clean,
          "exit code(s) " + codes + (n->unexpected_exits.empty() ? "" : ", ended on its own"));
    bool summaries_ok = true;
    for (const json& s : jn["summaries"]) summaries_ok = summaries_ok && !s.contains("error");
    check(n->spec.name + " wrote its summary", summaries_ok,
          std::to_string(n->summaries.size()) + " file(s)");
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
    check("no force step (largest change between two cycles)", step <= sys.budgets.max_force_step_n,
          fmt2(step) + " N (budget " + fmt2(sys.budgets.max_force_step_n) + " N)");
    report["tensions"] = x;
  } else {
    check("master summary has the tension extremes", false, "no master summary");
  }
  if (mon.run_tension_min < 1e299) {
    report["status_tension_range_n"] = {mon.run_tension_min, mon.run_tension_max};
  }
  check("master ENABLED until the stop", state_before_stop == "ENABLED",
        "last status " + state_before_stop + " (" + reason_before_stop + ")");
  check("master saw no stall and no second master",
        master_summary.value("stalls", 1) == 0 && master_summary.value("foreign_masters", 1) == 0,
        "stalls " + std::to_string(master_summary.value("stalls", -1)) + ", foreign masters " +
            std::to_string(master_summary.value("foreign_masters", -1)));
  if (!sys.restart_node.empty()) {
    check("the restarted source came back", source_returned && outage != Outage::kBefore,
          source_returned ? "back at full weight " + fmt2(outage_s) + " s after its stop"
                          : "not back at full weight by the end");
    // No force step when it stops and returns: over the outage (from just before the stop to
    // grace_s after it is back), the largest change of the rendered force between two status
    // samples (per status period, 10 ms at 100 Hz), against the force the source commanded
    // just before its stop: a fade moves a fraction of it per period, a step all of it.
    const double stop_t = std::chrono::duration<double>(outage_start - t0).count();
    const double end_t =
        source_returned
            ? std::chrono::duration<double>(outage_returned - t0).count() + sys.outage_grace_s
            : elapsed;
    double before = 0.0;
    std::size_t nb = 0;
    for (const Monitor::ForceSample& f : mon.forces) {
      const double t = mon.session(f.t);
      if (f.who == restart->spec.status && t >= stop_t - 0.3 && t < stop_t) {
        before += f.f;
        ++nb;
      }
    }
    before = nb > 0 ? before / static_cast<double>(nb) : 0.0;
    double worst = 0.0, worst_at = 0.0;
    for (std::size_t k = 1; k < mon.status_forces.size(); ++k) {
      const Monitor::StatusForce& a = mon.status_forces[k - 1];
      const Monitor::StatusForce& b = mon.status_forces[k];
      if (mon.session(b.t) < stop_t - 0.1 || mon.session(a.t) > end_t || b.seq <= a.seq) {
        continue;
      }
      const double d =
          std::sqrt((b.f[0] - a.f[0]) * (b.f[0] - a.f[0]) + (b.f[1] - a.f[1]) * (b.f[1] - a.f[1]) +
                    (b.f[2] - a.f[2]) * (b.f[2] - a.f[2])) /
          static_cast<double>(b.seq - a.seq);
      if (d > worst) {
        worst = d;
        worst_at = mon.session(b.t);
      }
    }
    check("no force step when " + sys.restart_node + " stops and returns",
          outage != Outage::kBefore && before >= 0.5 &&
              worst <= sys.budgets.outage_step_fraction * before,
          "largest change " + fmt2(worst) + " N per status period (at " + fmt2(worst_at) +
              " s) against its " + fmt2(before) + " N before the stop (budget " +
              fmt2(sys.budgets.outage_step_fraction) + " of it" +
              (before < 0.5 ? "; it was not in contact at its stop: no test" : "") + ")");
    report["restart_force"] = {{"source_force_before_stop_n", before},
                               {"largest_status_step_n", worst},
                               {"at_s", worst_at},
                               {"window_s", {stop_t - 0.1, end_t}}};
    report["restart"] = {{"node", sys.restart_node},
                         {"at_s", sys.restart_at_s},
                         {"down_s", sys.restart_down_s},
                         {"back_after_s", outage_s},
                         {"returned", source_returned}};
  }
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
  if (sys.check_shm) {
    std::string names;
    for (const std::string& n : left) names += " " + n;
    check("no Fast DDS shared-memory segment left in /dev/shm", left.empty(),
          std::to_string(left.size()) + " new segment(s) no process maps" + names);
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
  txt << "\nchecks:\n";
  for (const Check& c : checks) {
    txt << "  [" << (c.ok ? " ok " : "FAIL") << "] " << c.name << ": " << c.detail << "\n";
  }
  txt << "\nresult: " << (all_ok ? "every budget met" : "BUDGET MISSED") << "\n";
  {
    std::ofstream out(report_dir + "/report.json");
    out << report.dump(2) << "\n";
    std::ofstream t(report_dir + "/report.txt");
    t << txt.str();
  }
  std::printf("\n%s", txt.str().c_str());
  std::printf("report: %s/report.json, %s/report.txt\n", report_dir.c_str(), report_dir.c_str());
  if (interrupted) return 130;
  rc = all_ok ? 0 : 1;
  return rc;
}
