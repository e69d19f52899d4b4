#pragma once
// The fault plan while it runs: each planned fault's phases (pending, down, resumed, back,
// done) driven from the supervisor's loop in session time. A node's fault signals the node
// (SIGTERM / SIGKILL and a restart, SIGSTOP / SIGCONT) and watches the system come back
// (the sources at full weight again, the node's status in its state from before, no peer
// newly reporting a lost master or peer); its window, from the fault until grace_s after
// the system is back, excuses the streams it disturbs. A process fault runs its command
// from at_s for for_s (then SIGTERM, SIGKILL after kill_after_s) and excuses nothing: what
// it does to the system is what the report's other checks judge.

#include <chrono>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "cdhd/system/monitor.hpp"
#include "cdhd/system/spec.hpp"
#include "cdhd/system/supervision.hpp"

namespace cdhd::system {

struct FaultRun {
  FaultSpec spec;
  SupervisedNode* node = nullptr;  // a node's fault; nullptr: a process
  std::unique_ptr<ProcessRun> process;
  std::uint32_t source = 0;  // its servo_cf id, 0: not a source
  enum class Phase { kPending, kDown, kResumed, kBack, kDone } phase = Phase::kPending;
  Clock::time_point start{}, resume{}, back{};             // a process: resume is when it ended
  std::set<std::uint32_t> full_before;                     // sources at full weight at the fault
  std::uint32_t state_before = 0;                          // the node's NodeState at the fault
  std::map<std::string, std::uint32_t> lost_flags_before;  // by prefix
  bool frozen_seen = false;  // stop: the node was seen stopped ('T' in /proc) after SIGSTOP
  bool affects_all = false;  // master or a node without a source: every stream excused
  std::vector<std::string> silent_statuses;  // not heard since the resume when it was back

  [[nodiscard]] bool happened() const { return phase != Phase::kPending; }
};

class FaultPlan {
 public:
  /// Binds each fault to its node (by name; a fault of a node not in `nodes` is dropped
  /// with a warning: the node is switched off) or resolves its command (its ${...}
  /// placeholders from `vars`, the executable as a node's; ConfigError naming the field).
  /// A process writes its output to <log_dir>/<name>.log.
  FaultPlan(const std::vector<FaultSpec>& faults,
            const std::vector<std::unique_ptr<SupervisedNode>>& nodes,
            const std::map<std::string, std::string>& vars, const std::string& log_dir);

  /// Advances every fault to `now` (session time from `t0`); a restart that fails is added
  /// to `failures`.
  void step(Clock::time_point now, Clock::time_point t0, Monitor& mon,
            std::chrono::milliseconds stop_timeout, std::vector<std::string>& failures);
  /// True while a node fault's window excuses `node_name`'s streams.
  [[nodiscard]] bool excused(const std::string& node_name) const;
  /// At the end of the run: a frozen node is continued, a process still running is stopped
  /// (SIGTERM, SIGKILL after its kill_after_s).
  void finish();

  [[nodiscard]] std::vector<FaultRun>& runs() { return runs_; }
  [[nodiscard]] const std::vector<FaultRun>& runs() const { return runs_; }

 private:
  void begin_node_fault(FaultRun& r, Monitor& mon, std::chrono::milliseconds stop_timeout);
  void step_process(FaultRun& r, Clock::time_point now, double session_s);
  static bool system_back(FaultRun& r, Monitor& mon);

  std::vector<FaultRun> runs_;
};

}  // namespace cdhd::system
