#pragma once
// The master's verdict on a run: the run's figures (loop timing, streams, sources) against
// the configured budgets (master.yaml `budgets:`). cdhd-master prints every check in its
// summary and exits with kExitBudgetMissed when one was missed (docs/master.md).
// Configure time and after the run only: not used on the loop thread.

#include <cstdint>
#include <string>
#include <vector>

namespace cdhd::master {

/// Exit code of cdhd-master when the run ended but missed a budget (common::Exit::kBudget).
inline constexpr int kExitBudgetMissed = 4;

/// How a run of cdhd-master ended, for its exit code (run_exit_code).
struct RunOutcome {
  bool budgets_met = true;
  bool refused_by_peer = false;  // another master wrote this device's topics during the run
  bool ended_in_fault = false;   // the final operating state was FAULT
  bool enable_asked = false;     // --enable / enable_on_start
  bool ever_enabled = false;     // at least one cycle ENABLED
};

/// The exit code of a run that ended (the common table, common/app.hpp): 5 when another
/// master on the device was seen (this master was refused: it cannot have rendered safely);
/// 1 when the run ended in FAULT, or enabling was asked and never happened (no force was
/// rendered: a launcher or a script must not take that run for a good one); 4 when a budget
/// was missed; 0 otherwise. The first that holds wins (the cause before its consequences).
[[nodiscard]] constexpr int run_exit_code(const RunOutcome& o) noexcept {
  if (o.refused_by_peer) return 5;
  if (o.ended_in_fault) return 1;
  if (o.enable_asked && !o.ever_enabled) return 1;
  if (!o.budgets_met) return kExitBudgetMissed;
  return 0;
}

/// Limits of a run; -1 (any negative value): not checked. By default only the losses are
/// checked, generously: loop timing and deadline misses follow the machine's load more than
/// anything the master does (a loaded 2-core CI machine starves a process for hundreds of ms:
/// a p99 jitter of 135 ms and 15 % overruns in a 1.5 s run without real-time priority), so
/// they are budgets to set per deployment, on the machine that runs it.
struct RunBudgets {
  long long max_overruns = -1;              // cycles that overran their period
  double max_overrun_fraction = -1.0;       // overruns / cycles
  double max_jitter_p99_us = -1.0;          // period jitter p99 (µs)
  double max_deadline_misses_per_s = -1.0;  // per stream; a stream silent all run: 500 / s
  double max_lost_fraction = 0.25;          // per source: lost on the wire / (received + lost)
  double max_superseded_fraction = 0.25;    // poses superseded before sending / poses posted
};

/// One stream's deadline misses over the run (servo_cf of a source, measured_cp offered).
struct StreamFigure {
  std::string name;
  std::uint64_t deadline_misses = 0;
};
/// One configured source's samples over the run.
struct SourceFigure {
  std::string name;
  std::uint64_t received = 0;
  std::uint64_t lost_on_wire = 0;  // sequence gaps seen by the master's reader
};

/// What the verdict is taken on.
struct RunFigures {
  double elapsed_s = 0.0;
  std::uint64_t cycles = 0;
  std::uint64_t overruns = 0;
  double jitter_p99_us = 0.0;
  std::uint64_t poses_posted = 0;
  std::uint64_t poses_superseded = 0;  // before sending (hand-off to the publisher thread)
  std::vector<StreamFigure> streams;
  std::vector<SourceFigure> sources;
};

/// One check of one budget.
struct BudgetCheck {
  std::string budget;  // the config key, "budgets.max_jitter_p99_us"
  std::string what;    // what was measured ("period jitter p99", "servo_cf[1] deadline misses")
  double value = 0.0;
  double limit = 0.0;
  bool ok = true;
  std::string why;  // a sentence: value, unit, limit
};

/// Every applicable check (a budget of -1 is not checked); ok false for the missed ones.
std::vector<BudgetCheck> check_budgets(const RunBudgets& budgets, const RunFigures& figures);

}  // namespace cdhd::master
