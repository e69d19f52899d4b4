// cdhd-master's exit code after a run (run_verdict.hpp, run_exit_code): the one table
// (common/app.hpp), the cause before its consequences.
#include <gtest/gtest.h>

#include "cdhd/master/run_verdict.hpp"

namespace cdhd::master {
namespace {

TEST(RunExitCode, AGoodRunIsZero) {
  EXPECT_EQ(run_exit_code({}), 0);
  EXPECT_EQ(run_exit_code({.enable_asked = true, .ever_enabled = true}), 0);
  // Never asked to enable, never enabled: a loop-timing or monitoring run, not a failure.
  EXPECT_EQ(run_exit_code({.enable_asked = false, .ever_enabled = false}), 0);
}

TEST(RunExitCode, ARefusedMasterIsFiveWhateverElseHappened) {
  EXPECT_EQ(run_exit_code({.refused_by_peer = true}), 5);
  // Refused: it also never enabled, faulted or missed a budget; the refusal is the cause.
  EXPECT_EQ(run_exit_code({.budgets_met = false,
                           .refused_by_peer = true,
                           .ended_in_fault = true,
                           .enable_asked = true,
                           .ever_enabled = false}),
            5);
}

TEST(RunExitCode, FaultOrNeverEnabledIsOne) {
  EXPECT_EQ(run_exit_code({.ended_in_fault = true}), 1);
  EXPECT_EQ(run_exit_code({.ended_in_fault = true, .enable_asked = true, .ever_enabled = true}), 1);
  EXPECT_EQ(run_exit_code({.enable_asked = true, .ever_enabled = false}), 1);
  // Before a missed budget (a faulted run misses budgets as a consequence).
  EXPECT_EQ(run_exit_code({.budgets_met = false, .ended_in_fault = true}), 1);
}

TEST(RunExitCode, AMissedBudgetIsFour) {
  EXPECT_EQ(run_exit_code({.budgets_met = false}), kExitBudgetMissed);
  EXPECT_EQ(kExitBudgetMissed, 4);
}

}  // namespace
}  // namespace cdhd::master
