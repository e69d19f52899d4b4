// What the master's summary is made of: the rendered wrench statistics and the tension range
// the loop accumulates (HapticLoop::extremes()), the budgets section of the config and the
// verdict against it (run_verdict.hpp).
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "cdhd/common/config_error.hpp"
#include "cdhd/master/config.hpp"
#include "cdhd/master/run_verdict.hpp"
#include "loop_fixture.hpp"

namespace cdhd::master::test {
namespace {

using Kind = msg::OperatingStateKind;

class RunSummaryTest : public LoopFixture {};

void expect_ordered(const HapticLoop::Range& r, std::uint64_t n, const char* what) {
  EXPECT_LE(r.min, r.mean(n)) << what;
  EXPECT_LE(r.mean(n), r.max) << what;
}

// |F| = 5 N, |M| = 0.05 N*m, τρ = 0.02 N*m at full weight after the fade-in: the maxima are
// those, the minima those of the first rendered cycle of the fade, and the running figures
// match what the test sees cycle by cycle.
TEST_F(RunSummaryTest, RenderedWrenchStatisticsFollowTheRenderedCycles) {
  build();
  enable();
  const std::array<double, 7> w{3.0, -4.0, 0.0, 0.03, 0.0, -0.04, 0.02};
  double fmin = 1e9, fmax = -1e9, fsum = 0.0, gmin = 1e9, gmax = -1e9;
  std::uint64_t rendered = 0;
  for (int i = 0; i < 600; ++i) {
    send(w);
    const Kind s = step();
    if (s != Kind::kEnabled) continue;
    const double f = loop->commanded_wrench().head<3>().norm();
    const double g = loop->commanded_wrench()[6] / 1000.0;
    fmin = std::min(fmin, f);
    fmax = std::max(fmax, f);
    fsum += f;
    gmin = std::min(gmin, g);
    gmax = std::max(gmax, g);
    ++rendered;
  }
  const HapticLoop::Extremes& x = loop->extremes();
  const std::uint64_t n = x.rendered_cycles;
  ASSERT_GT(n, 500u);
  EXPECT_GE(x.enabled_cycles, n);
  EXPECT_EQ(n, rendered + 1);  // and the cycle of the enable()
  EXPECT_NEAR(x.force_n.max, 5.0, 1e-9);
  EXPECT_NEAR(x.moment_nm.max, 0.05, 1e-9);
  EXPECT_NEAR(x.grasp_nm.max, 0.02, 1e-9);
  EXPECT_NEAR(fmax, x.force_n.max, 1e-12);
  EXPECT_NEAR(gmax, x.grasp_nm.max, 1e-12);
  EXPECT_LE(x.force_n.min, fmin);  // the enable() cycle rendered (nearly) nothing
  EXPECT_LE(x.grasp_nm.min, gmin);
  EXPECT_NEAR(x.force_n.sum, fsum, 5.0 + 1e-9);  // within one cycle of the test's sum
  expect_ordered(x.force_n, n, "|F|");
  expect_ordered(x.moment_nm, n, "|M|");
  expect_ordered(x.grasp_nm, n, "grasp");
  EXPECT_LT(x.force_n.mean(n), 5.0);  // the soft start
  // The commanded tensions stayed within the geometry's bounds, and moved off pretension.
  EXPECT_GE(x.motor_min_n, geometry.t_min());
  EXPECT_LE(x.motor_max_n, geometry.t_max());
  EXPECT_GT(x.motor_max_n, geometry.t_min());
  EXPECT_EQ(x.t_min_n, geometry.t_min());
  EXPECT_EQ(x.t_max_n, geometry.t_max());
  EXPECT_EQ(loop->counters().scaled_cycles, 0u);  // 5 N is feasible at the centre
}

TEST_F(RunSummaryTest, ScaledCyclesAreAShareOfTheRenderedOnes) {
  LoopConfig cfg;
  SourceConfig s = test_source();
  s.max_force_n = 1000.0;
  s.reject_force_n = 2000.0;
  s.fade_in_s = 0.01;
  cfg.sources.push_back(s);
  build({}, cfg);
  enable();
  for (int i = 0; i < 50; ++i) {
    send({0.0, 0.0, i < 25 ? 1.0 : 600.0, 0, 0, 0, 0});  // feasible, then beyond t_max
    (void)step();
  }
  const HapticLoop::Extremes& x = loop->extremes();
  const std::uint64_t scaled = loop->counters().scaled_cycles;
  EXPECT_GT(scaled, 0u);
  EXPECT_LT(scaled, x.rendered_cycles);
  EXPECT_NEAR(x.all_max_n, geometry.t_max(), 1e-6);  // a scaled wrench puts a cable at t_max
  EXPECT_LE(x.motor_max_n, geometry.t_max());
  EXPECT_GE(x.motor_min_n, geometry.t_min());
}

TEST_F(RunSummaryTest, NeverEnabledRendersNothingAndHoldsPretension) {
  build();
  for (int i = 0; i < 200; ++i) {
    send({3.0, 0, 0, 0, 0, 0, 0});  // a source talking to a disabled master
    EXPECT_EQ(step(), Kind::kDisabled);
  }
  const HapticLoop::Extremes& x = loop->extremes();
  EXPECT_EQ(x.enabled_cycles, 0u);
  EXPECT_EQ(x.rendered_cycles, 0u);
  EXPECT_EQ(x.force_n.max, 0.0);
  EXPECT_EQ(x.force_n.mean(x.rendered_cycles), 0.0);
  EXPECT_EQ(x.max_force_n, 0.0);
  // Zero wrench: the tension distribution's pretension, within the bounds.
  EXPECT_LT((loop->commanded_wrench()).norm(), 1e-12);
  EXPECT_GE(x.motor_min_n, geometry.t_min());
  EXPECT_LE(x.motor_max_n, geometry.t_max());
}

// --- Budgets ---------------------------------------------------------------------------

RunFigures nominal() {
  RunFigures f;
  f.elapsed_s = 10.0;
  f.cycles = 10000;
  f.overruns = 5;
  f.jitter_p99_us = 300.0;
  f.poses_posted = 10000;
  f.poses_superseded = 0;
  f.streams = {{"cdhd/measured_cp", 10}, {"servo_cf[1] ('echo')", 20}};
  f.sources = {{"echo", 9990, 10}, {"mapper", 0, 0}};
  return f;
}

const BudgetCheck* find(const std::vector<BudgetCheck>& checks, const std::string& budget,
                        const std::string& what = "") {
  for (const BudgetCheck& c : checks) {
    if (c.budget == budget && c.what.find(what) != std::string::npos) return &c;
  }
  return nullptr;
}
// A pointer into a temporary vector dangles at the end of the full expression: keep the
// vector (found by ASan as a heap-use-after-free).
const BudgetCheck* find(std::vector<BudgetCheck>&& checks, const std::string& budget,
                        const std::string& what = "") = delete;

// Every budget set: the order and the values of the checks.
RunBudgets all_set() {
  RunBudgets b;
  b.max_overrun_fraction = 0.01;
  b.max_jitter_p99_us = 1000.0;
  b.max_deadline_misses_per_s = 100.0;
  return b;
}

TEST(RunVerdictTest, TheDefaultsCheckOnlyTheLossesAndPassANominalRun) {
  const std::vector<BudgetCheck> defaults = check_budgets(RunBudgets{}, nominal());
  for (const BudgetCheck& c : defaults) EXPECT_TRUE(c.ok) << c.why;
  // Load-dependent budgets are not checked unless set (-1).
  for (const char* off : {"budgets.max_overruns", "budgets.max_overrun_fraction",
                          "budgets.max_jitter_p99_us", "budgets.max_deadline_misses_per_s"}) {
    EXPECT_EQ(find(defaults, off), nullptr) << off;
  }
  EXPECT_NE(find(defaults, "budgets.max_superseded_fraction"), nullptr);
  EXPECT_NE(find(defaults, "budgets.max_lost_fraction", "'echo'"), nullptr);

  const std::vector<BudgetCheck> checks = check_budgets(all_set(), nominal());
  for (const BudgetCheck& c : checks) EXPECT_TRUE(c.ok) << c.why;
  EXPECT_EQ(find(checks, "budgets.max_overruns"), nullptr);  // still -1
  ASSERT_NE(find(checks, "budgets.max_overrun_fraction"), nullptr);
  EXPECT_DOUBLE_EQ(find(checks, "budgets.max_overrun_fraction")->value, 5.0 / 10000.0);
  ASSERT_NE(find(checks, "budgets.max_deadline_misses_per_s", "servo_cf[1]"), nullptr);
  EXPECT_DOUBLE_EQ(find(checks, "budgets.max_deadline_misses_per_s", "servo_cf[1]")->value, 2.0);
  ASSERT_NE(find(checks, "budgets.max_lost_fraction", "'echo'"), nullptr);
  EXPECT_DOUBLE_EQ(find(checks, "budgets.max_lost_fraction", "'echo'")->value, 10.0 / 10000.0);
  EXPECT_EQ(find(checks, "budgets.max_lost_fraction", "'mapper'"), nullptr);  // never sent
  RunBudgets none = all_set();
  none.max_overrun_fraction = none.max_jitter_p99_us = none.max_deadline_misses_per_s =
      none.max_lost_fraction = none.max_superseded_fraction = -1.0;
  EXPECT_TRUE(check_budgets(none, nominal()).empty());
}

TEST(RunVerdictTest, EachMissedBudgetIsNamedWithValueAndLimit) {
  struct Case {
    const char* budget;
    void (*tighten)(RunBudgets&);
  };
  const Case cases[] = {
      {"budgets.max_overruns", [](RunBudgets& b) { b.max_overruns = 4; }},
      {"budgets.max_overrun_fraction", [](RunBudgets& b) { b.max_overrun_fraction = 1e-4; }},
      {"budgets.max_jitter_p99_us", [](RunBudgets& b) { b.max_jitter_p99_us = 299.0; }},
      {"budgets.max_deadline_misses_per_s",
       [](RunBudgets& b) { b.max_deadline_misses_per_s = 1.5; }},
      {"budgets.max_lost_fraction", [](RunBudgets& b) { b.max_lost_fraction = 1e-4; }},
  };
  for (const Case& c : cases) {
    RunBudgets b = all_set();
    c.tighten(b);
    int missed = 0;
    for (const BudgetCheck& k : check_budgets(b, nominal())) {
      if (k.ok) continue;
      ++missed;
      EXPECT_EQ(k.budget, c.budget);
      EXPECT_GT(k.value, k.limit);
      EXPECT_NE(k.why.find(c.budget), std::string::npos) << k.why;
      EXPECT_NE(k.why.find(" over "), std::string::npos) << k.why;
    }
    EXPECT_EQ(missed, 1) << c.budget;  // only the stream over 1.5 / s: servo_cf (2 / s)
  }
  // The superseded share: one pose in ten never went out.
  RunFigures f = nominal();
  f.poses_superseded = 1000;
  RunBudgets b;
  b.max_superseded_fraction = 0.05;
  const std::vector<BudgetCheck> superseded = check_budgets(b, f);
  const BudgetCheck* k = find(superseded, "budgets.max_superseded_fraction");
  ASSERT_NE(k, nullptr);
  EXPECT_FALSE(k->ok);
  EXPECT_DOUBLE_EQ(k->value, 0.1);
  // A value equal to its limit is within it.
  b = all_set();
  b.max_jitter_p99_us = 300.0;
  const std::vector<BudgetCheck> at_limit = check_budgets(b, nominal());
  ASSERT_NE(find(at_limit, "budgets.max_jitter_p99_us"), nullptr);
  EXPECT_TRUE(find(at_limit, "budgets.max_jitter_p99_us")->ok);
}

TEST(RunVerdictTest, BudgetsSectionIsReadWithRanges) {
  const MasterConfig d = parse_master_config("enable_on_start: false\n");
  EXPECT_EQ(d.budgets.max_overruns, RunBudgets{}.max_overruns);
  EXPECT_EQ(d.budgets.max_jitter_p99_us, RunBudgets{}.max_jitter_p99_us);
  const MasterConfig c = parse_master_config(
      "budgets:\n  max_overruns: 3\n  max_jitter_p99_us: 0\n  max_lost_fraction: 0.5\n");
  EXPECT_EQ(c.budgets.max_overruns, 3);
  EXPECT_EQ(c.budgets.max_jitter_p99_us, 0.0);
  EXPECT_EQ(c.budgets.max_lost_fraction, 0.5);
  for (const char* bad : {"budgets:\n  max_overrun_fraction: 1.5\n",
                          "budgets:\n  max_jitter_p99_us: -2\n", "budgets:\n  max_overruns: -2\n",
                          "budgets:\n  max_lost_fraction: .nan\n", "budgets:\n  jitter: 1\n"}) {
    try {
      (void)parse_master_config(bad);
      ADD_FAILURE() << "accepted: " << bad;
    } catch (const common::ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("budgets."), std::string::npos) << e.what();
    }
  }
  EXPECT_NE(master_config_keys().find("max_deadline_misses_per_s"), std::string::npos);
}

}  // namespace
}  // namespace cdhd::master::test
