#pragma once
// The master's verdict on a run: the run's figures (loop timing, streams, sources) against
// the configured budgets (master.yaml `budgets:`). cdhd-master prints every check in its
// summary and exits with kExitBudgetMissed when one was missed (docs/master.md).
// Configure time and after the run only: not used on the loop thread.

#include <cstdint>
#include <string>
#include <vector>

namespace cdhd::master {

/// Exit code of cdhd-master when the run ended but missed a budget.
inline constexpr int kExitBudgetMissed = 4;

/// Limits of a run. The defaults are generous (a loaded 2-core machine without real-time
/// priority, a source frozen for a third of the run, passes); tighten them per deployment.
struct RunBudgets {
  long long max_overruns = -1;         // cycles that overran their period (-1: no count budget)
  double max_overrun_fraction = 0.2;   // overruns / cycles
  double max_jitter_p99_us = 20000.0;  // period jitter p99 (µs)
  // Per stream (-1: not checked). Deadline misses depend on the machine's load more than on
  // anything the master does (40 % of the 2 ms windows missed on a 2-core VM loaded by
  // builds, with the echo answering every pose): a budget to set per deployment.
  double max_deadline_misses_per_s = -1.0;
  double max_lost_fraction = 0.25;        // per source: lost on the wire / (received + lost)
  double max_superseded_fraction = 0.25;  // poses superseded before sending / poses posted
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
