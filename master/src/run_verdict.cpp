// The run's figures against the configured budgets.
#include "cdhd/master/run_verdict.hpp"

#include <cstdio>

namespace cdhd::master {

namespace {

std::string num(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

double fraction(double part, double whole) {
  return whole > 0.0 ? part / whole : 0.0;
}

BudgetCheck check(std::string budget, std::string what, double value, double limit,
                  const std::string& unit) {
  BudgetCheck c;
  c.budget = "budgets." + std::move(budget);
  c.what = std::move(what);
  c.value = value;
  c.limit = limit;
  c.ok = value <= limit;
  c.why = c.what + " " + num(value) + unit + (c.ok ? " within " : " over ") + c.budget + " " +
          num(limit) + unit;
  return c;
}

}  // namespace

std::vector<BudgetCheck> check_budgets(const RunBudgets& b, const RunFigures& f) {
  std::vector<BudgetCheck> out;
  const double cycles = static_cast<double>(f.cycles);
  if (b.max_overruns >= 0) {
    out.push_back(check("max_overruns", "overruns", static_cast<double>(f.overruns),
                        static_cast<double>(b.max_overruns), ""));
  }
  if (b.max_overrun_fraction >= 0.0) {
    out.push_back(check("max_overrun_fraction", "overrun fraction",
                        fraction(static_cast<double>(f.overruns), cycles), b.max_overrun_fraction,
                        ""));
  }
  if (b.max_jitter_p99_us >= 0.0) {
    out.push_back(check("max_jitter_p99_us", "period jitter p99", f.jitter_p99_us,
                        b.max_jitter_p99_us, " us"));
  }
  if (b.max_superseded_fraction >= 0.0 && f.poses_posted > 0) {
    out.push_back(check(
        "max_superseded_fraction", "poses superseded before sending",
        fraction(static_cast<double>(f.poses_superseded), static_cast<double>(f.poses_posted)),
        b.max_superseded_fraction, ""));
  }
  if (b.max_deadline_misses_per_s >= 0.0) {
    for (const StreamFigure& s : f.streams) {
      const double rate =
          f.elapsed_s > 0.0 ? static_cast<double>(s.deadline_misses) / f.elapsed_s : 0.0;
      out.push_back(check("max_deadline_misses_per_s", s.name + " deadline misses", rate,
                          b.max_deadline_misses_per_s, " /s"));
    }
  }
  if (b.max_lost_fraction >= 0.0) {
    for (const SourceFigure& s : f.sources) {
      const double total = static_cast<double>(s.received + s.lost_on_wire);
      if (total == 0.0) continue;  // a configured source that never sent: nothing to lose
      out.push_back(check("max_lost_fraction", "source '" + s.name + "' lost on the wire",
                          fraction(static_cast<double>(s.lost_on_wire), total), b.max_lost_fraction,
                          ""));
    }
  }
  return out;
}

}  // namespace cdhd::master
