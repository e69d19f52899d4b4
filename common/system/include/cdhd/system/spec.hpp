#pragma once
// The system file (deploy/system/system.yaml) and a fault plan (--plan,
// deploy/system/faults_*.yaml): the nodes, the planned faults, the force envelopes and the
// budgets, read through the table-driven YAML binding (an error names the field and the
// reason, common::ConfigError). Configure time only.

#include <chrono>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

namespace cdhd::system {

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

/// One planned fault (faults: in the system file or a plan): a node stopped (term: SIGTERM;
/// kill: SIGKILL) and started again down_s later (restart), or frozen (stop: SIGSTOP,
/// SIGCONT down_s later); or a process of its own run during a window (process: `command`
/// started at at_s, SIGTERM at at_s + for_s, SIGKILL kill_after_s later if still running).
struct FaultSpec {
  std::string node;             // term | kill | stop: the node
  std::string action = "term";  // term | kill | stop | process
  double at_s = 0;
  double down_s = 1;
  bool restart = true;  // term / kill: start it again after down_s
  double grace_s = 1;   // the fault's window ends this long after the system is back
  // action: process
  std::string name;            // its name in the report and its log file ("" : process<i>)
  std::string command;         // whitespace-separated, with ${...} placeholders
  double for_s = -1;           // runs this long (required)
  double kill_after_s = 2;     // SIGKILL this long after the SIGTERM
  std::size_t file_index = 0;  // its place in the file, for errors after sorting

  [[nodiscard]] bool is_process() const { return action == "process"; }
  /// When it is over, session seconds: a node's fault when it resumes, a process at its
  /// SIGTERM.
  [[nodiscard]] double end_s() const { return at_s + (is_process() ? for_s : down_s); }
  /// "faults[i]" (the file's index) or "restart" (the older one-fault section).
  [[nodiscard]] std::string field() const;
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

/// Reads the system file and, when `plan_path` is not empty, the plan over it (its faults
/// replace the system file's; duration_s, envelopes, budgets, dds.test_drop_percent and
/// check_shm too). Checks the nodes (one master, unique names, a source's id), the faults
/// (a known node, the master only frozen, no two node faults at once; process faults may
/// overlap anything) and the envelopes. Throws common::ConfigError naming the field.
SystemSpec load_system(const std::string& path, const std::string& plan_path = "");

/// Every fault must be over before the run's end: the first that is not is refused with its
/// end time and the ways out (ConfigError on its field).
void check_faults_end(const SystemSpec& spec);

/// Seconds as "%g" (20, 2.5, 0.05).
std::string fmt_s(double v);

/// Seconds of the files as a duration (rounded to the millisecond).
inline std::chrono::milliseconds to_ms(double s) {
  return std::chrono::milliseconds(std::llround(s * 1e3));
}

}  // namespace cdhd::system
