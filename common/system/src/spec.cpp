#include "cdhd/system/spec.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cstdio>
#include <numeric>
#include <set>

#include "cdhd/common/config_error.hpp"
#include "cdhd/common/yaml_binding.hpp"

namespace cdhd::system {

namespace {

using common::ConfigError;
using common::YamlSchema;

void bind_fault(YamlSchema& f, FaultSpec& e) {
  f.text("node", &e.node,
         {.non_empty = false, .optional = true, .doc = "term / kill / stop: a node of the list"});
  f.choice<std::string>(
      "action", &e.action,
      {{"term", "term"}, {"kill", "kill"}, {"stop", "stop"}, {"process", "process"}},
      {.optional = true,
       .doc = "term: SIGTERM, kill: SIGKILL (then started again), stop: "
              "SIGSTOP, SIGCONT after down_s; process: run `command` for for_s"});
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
  f.text("name", &e.name,
         {.non_empty = false,
          .pattern = "[A-Za-z0-9_-]{0,32}",
          .optional = true,
          .doc = "process: its name in the report and its log file"});
  f.text("command", &e.command,
         {.non_empty = false,
          .optional = true,
          .doc = "process: executable and arguments, whitespace-separated, with the node "
                 "args' ${...} placeholders"});
  f.number(
      "for_s", &e.for_s,
      {.min = 0.01, .max = 86400, .unit = "s", .optional = true, .doc = "process: runs this long"});
  f.number("kill_after_s", &e.kill_after_s,
           {.min = 0.1,
            .max = 60,
            .unit = "s",
            .optional = true,
            .doc = "process: SIGKILL this long after its SIGTERM"});
}

void bind_envelope(YamlSchema& n, Envelope& e) {
  n.text("node", &e.node, {.doc = "master (rendered) or a node's name"});
  n.choice<std::string>("quantity", &e.quantity, {{"force", "force"}, {"grasp", "grasp"}},
                        {.optional = true, .doc = "force |F| [N] or grasp |τρ| [N·m]"});
  n.number("from_s", &e.from_s, {.min = 0, .max = 86400, .unit = "s"});
  n.number("to_s", &e.to_s, {.min = 0, .max = 86400, .unit = "s"});
  n.number("min", &e.min_n, {.min = 0, .max = 100, .unit = "N or N·m"});
  n.number("max", &e.max_n, {.min = 0, .max = 100, .unit = "N or N·m"});
}

void bind_budgets(YamlSchema& b, Budgets& g) {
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
}

void bind_node(YamlSchema& n, NodeSpec& e) {
  n.text("name", &e.name, {.pattern = "[A-Za-z0-9_-]{1,32}"});
  n.boolean("enabled", &e.enabled, {.optional = true});
  n.choice<std::string>("kind", &e.kind,
                        {{"master", "master"}, {"source", "source"}, {"node", "node"}},
                        {.optional = true});
  n.text("executable", &e.executable, {.doc = "a path, or a name beside cdhd-launch"});
  n.text("args", &e.args, {.non_empty = false, .optional = true});
  n.text("cpus", &e.cpus,
         {.non_empty = false, .pattern = "[0-9,-]*", .optional = true, .doc = "taskset -c"});
  n.integer("fifo_priority", &e.fifo_priority,
            {.min = 0,
             .max = 99,
             .optional = true,
             .doc = "SCHED_FIFO for the whole process (0: normal); its loop thread may raise "
                    "itself further"});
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
}

void bind_system(YamlSchema& y, SystemSpec& s, FaultSpec& legacy, bool& have_legacy) {
  const std::string name_re = "[A-Za-z0-9_/.-]{1,64}";
  y.section(
      "names",
      [&](YamlSchema& n) {
        n.text("device", &s.device, {.pattern = name_re, .optional = true, .doc = "topic prefix"});
        n.text("robot", &s.robot, {.pattern = name_re, .optional = true});
        n.text("env", &s.env, {.pattern = name_re, .optional = true});
        n.text("mapper", &s.mapper, {.pattern = name_re, .optional = true});
      },
      {.optional = true, .doc = "the names the ${device}, ${robot}, ${env}, ${mapper} args get"});
  y.section("dds",
            [&](YamlSchema& d) {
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
  y.section(
      "restart",
      [&](YamlSchema& r) {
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
  y.list("faults", &s.faults, bind_fault,
         {.max_size = 64, .optional = true, .doc = "planned faults, session time"});
  y.list("nodes", &s.nodes, bind_node, {.min_size = 1, .max_size = 16});
  y.list("envelopes", &s.envelopes, bind_envelope,
         {.optional = true, .doc = "force ranges during contact, script time"});
  y.section("budgets", [&](YamlSchema& b) { bind_budgets(b, s.budgets); }, {.optional = true});
  y.boolean("check_shm", &s.check_shm,
            {.optional = true, .doc = "no Fast DDS shared-memory segment left after the run"});
}

/// A fault plan: replaces the system file's faults (and restart) when it has faults:, and
/// whichever of duration_s, envelopes, budgets, dds.test_drop_percent, check_shm it gives.
void read_plan(const std::string& plan_path, SystemSpec& s, bool& have_legacy) {
  std::vector<FaultSpec> plan_faults;
  bool plan_has_faults = false;
  YamlSchema p("");
  p.number("duration_s", &s.duration_s, {.min = 1, .max = 86400, .unit = "s", .optional = true});
  p.list("faults", &plan_faults, bind_fault,
         {.max_size = 64, .optional = true, .present = &plan_has_faults});
  p.list("envelopes", &s.envelopes, bind_envelope, {.optional = true});
  p.section("budgets", [&](YamlSchema& b) { bind_budgets(b, s.budgets); }, {.optional = true});
  p.section("dds",
            [&](YamlSchema& d) {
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

void check_nodes(const SystemSpec& s) {
  std::set<std::string> names;
  int masters = 0;
  for (std::size_t i = 0; i < s.nodes.size(); ++i) {
    const NodeSpec& n = s.nodes[i];
    const std::string at = "nodes[" + std::to_string(i) + "]";
    if (!names.insert(n.name).second) throw ConfigError(at + ".name", "duplicate");
    if (n.kind == "master") ++masters;
    if (n.kind == "source" && n.source_id == 0) {
      throw ConfigError(at + ".source_id", "a source needs its servo_cf id");
    }
  }
  if (masters != 1) throw ConfigError("nodes", "exactly one node of kind: master");
}

/// One fault on its own: its node (or its command) and the fields of its kind.
void check_fault(const SystemSpec& s, const FaultSpec& f) {
  const std::string at = f.field();
  if (f.is_process()) {
    if (!f.node.empty()) throw ConfigError(at + ".node", "not for action: process (name: it)");
    if (f.command.find_first_not_of(" \t") == std::string::npos) {
      throw ConfigError(at + ".command", "action: process needs a command");
    }
    if (f.for_s < 0) throw ConfigError(at + ".for_s", "action: process needs its window (for_s)");
    return;
  }
  if (!f.command.empty()) throw ConfigError(at + ".command", "only for action: process");
  if (f.for_s >= 0) throw ConfigError(at + ".for_s", "only for action: process");
  if (!f.name.empty()) throw ConfigError(at + ".name", "only for action: process");
  if (f.node.empty()) throw ConfigError(at + ".node", "action: " + f.action + " needs a node");
  const auto it = std::find_if(s.nodes.begin(), s.nodes.end(),
                               [&](const NodeSpec& n) { return n.name == f.node; });
  if (it == s.nodes.end()) throw ConfigError(at + ".node", "not a node of the list");
  if (it->kind == "master" && f.action != "stop") {
    throw ConfigError(at + ".action", "the master can only be frozen (stop)");
  }
}

/// In at_s order; names process faults without a name; no two node faults at once.
void check_faults(SystemSpec& s, bool legacy) {
  for (std::size_t i = 0; i < s.faults.size(); ++i) {
    s.faults[i].file_index = legacy ? static_cast<std::size_t>(-1) : i;
  }
  std::stable_sort(s.faults.begin(), s.faults.end(),
                   [](const FaultSpec& a, const FaultSpec& b) { return a.at_s < b.at_s; });
  const FaultSpec* last_node_fault = nullptr;
  for (FaultSpec& f : s.faults) {
    check_fault(s, f);
    if (f.is_process()) {
      if (f.name.empty()) f.name = "process" + std::to_string(f.file_index);
      continue;
    }
    if (last_node_fault != nullptr && f.at_s < last_node_fault->end_s()) {
      throw ConfigError(f.field() + ".at_s", "overlaps the fault before (" +
                                                 last_node_fault->field() + ", at " +
                                                 fmt_s(last_node_fault->at_s) + " s for " +
                                                 fmt_s(last_node_fault->down_s) + " s)");
    }
    last_node_fault = &f;
  }
  std::set<std::string> names;
  for (const FaultSpec& f : s.faults) {
    if (f.is_process() && !names.insert(f.name).second) {
      throw ConfigError(f.field() + ".name", "duplicate process name '" + f.name + "'");
    }
  }
}

}  // namespace

std::string FaultSpec::field() const {
  return file_index == static_cast<std::size_t>(-1) ? std::string("restart")
                                                    : "faults[" + std::to_string(file_index) + "]";
}

std::string fmt_s(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

SystemSpec load_system(const std::string& path, const std::string& plan_path) {
  SystemSpec s;
  FaultSpec legacy;
  bool have_legacy = false;
  YamlSchema y("");
  bind_system(y, s, legacy, have_legacy);
  y.read(YAML::LoadFile(path), path);
  if (!plan_path.empty()) read_plan(plan_path, s, have_legacy);
  check_nodes(s);
  bool use_legacy = false;
  if (have_legacy && !legacy.node.empty()) {
    if (!s.faults.empty()) throw ConfigError("restart", "use faults: or restart:, not both");
    s.faults.push_back(legacy);
    use_legacy = true;
  }
  check_faults(s, use_legacy);
  for (std::size_t i = 0; i < s.envelopes.size(); ++i) {
    const Envelope& e = s.envelopes[i];
    const std::string at = "envelopes[" + std::to_string(i) + "]";
    if (!(e.to_s > e.from_s)) throw ConfigError(at + ".to_s", "must exceed from_s");
    if (!(e.max_n >= e.min_n)) throw ConfigError(at + ".max", "must be >= min");
  }
  return s;
}

void check_faults_end(const SystemSpec& spec) {
  for (const FaultSpec& f : spec.faults) {
    if (f.end_s() < spec.duration_s) continue;
    throw ConfigError(f.field() + ".at_s", "the fault ends at " + fmt_s(f.end_s()) +
                                               " s, not before the run's end (" +
                                               fmt_s(spec.duration_s) +
                                               " s): move or shorten it, run longer "
                                               "(--duration), or run without faults (--no-faults)");
  }
}

}  // namespace cdhd::system
