// Process supervision from outside, as a user would disturb it: a real child started,
// killed with -9 behind the supervisor's back, seen dead and started again; frozen with
// SIGSTOP and seen frozen; stopped (also while frozen, also when it ignores SIGTERM) and
// gone. And the fault plan's process kind: started and stopped in its window, its exit
// status and its output kept.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <thread>

#include "cdhd/common/config_error.hpp"
#include "cdhd/system/faults.hpp"
#include "cdhd/system/supervision.hpp"
#include "system_test_support.hpp"

namespace cdhd::system {
namespace {

using namespace std::chrono_literals;
using test::read_text;
using test::TempDir;

bool gone(pid_t pid) {
  return ::kill(pid, 0) != 0 && errno == ESRCH;
}

/// Waits up to `limit` for `pred`.
template <class Pred>
bool eventually(Pred pred, std::chrono::milliseconds limit = 3000ms) {
  const auto until = std::chrono::steady_clock::now() + limit;
  while (!pred()) {
    if (std::chrono::steady_clock::now() > until) return false;
    std::this_thread::sleep_for(5ms);
  }
  return true;
}

SupervisedNode sleeper(const TempDir& dir, std::vector<std::string> argv = {"sleep", "30"}) {
  SupervisedNode n;
  n.spec.name = "sleeper";
  n.spec.summary = false;
  n.argv = std::move(argv);
  n.log_dir = dir.str();
  return n;
}

TEST(Supervision, AKilledNodeIsSeenDeadAndStartsAgain) {
  TempDir dir;
  SupervisedNode n = sleeper(dir);
  n.start();
  const pid_t first = n.child.pid();
  ASSERT_GT(first, 0);
  EXPECT_FALSE(n.check_exited());
  ASSERT_EQ(::kill(first, SIGKILL), 0);  // kill -9 from outside
  ASSERT_TRUE(eventually([&] { return n.check_exited(); }));
  ASSERT_EQ(n.unexpected_exits.size(), 1u);
  EXPECT_EQ(n.unexpected_exits[0], "run 1 exited with 137");
  EXPECT_EQ(n.exit_codes, std::vector<int>{137});
  EXPECT_TRUE(gone(first));  // reaped, no zombie
  n.start();
  EXPECT_EQ(n.runs, 2);
  EXPECT_NE(n.child.pid(), first);
  EXPECT_TRUE(std::filesystem::exists(dir.file("sleeper.run2.log")));
  const pid_t second = n.child.pid();
  n.stop(2000ms);
  EXPECT_EQ(n.exit_codes, (std::vector<int>{137, 128 + SIGTERM}));
  EXPECT_EQ(n.unexpected_exits.size(), 1u);  // the stop was asked for
  EXPECT_TRUE(gone(second));
}

TEST(Supervision, AFrozenNodeIsSeenFrozenAndStopsAtOnce) {
  TempDir dir;
  SupervisedNode n = sleeper(dir);
  n.start();
  const pid_t pid = n.child.pid();
  ASSERT_EQ(::kill(pid, SIGSTOP), 0);
  EXPECT_TRUE(eventually([&] { return process_state(pid) == 'T'; }));
  EXPECT_FALSE(n.check_exited());  // frozen is not dead
  // Stopping a frozen node: its SIGTERM is delivered (it is continued), no wait for the
  // timeout and no SIGKILL.
  const auto t = std::chrono::steady_clock::now();
  n.stop(10000ms);
  EXPECT_LT(std::chrono::steady_clock::now() - t, 5000ms);
  EXPECT_EQ(n.exit_codes, std::vector<int>{128 + SIGTERM});
  EXPECT_TRUE(gone(pid));
  EXPECT_EQ(process_state(pid), '\0');
}

TEST(Supervision, ANodeIgnoringSigtermIsKilledAfterTheTimeout) {
  TempDir dir;
  SupervisedNode n =
      sleeper(dir, {"sh", "-c", "trap '' TERM; echo ready; while :; do sleep 0.05; done"});
  n.start();
  const pid_t pid = n.child.pid();
  ASSERT_TRUE(eventually([&] { return read_text(dir.file("sleeper.log")).find("ready") == 0; }));
  n.stop(300ms);
  EXPECT_EQ(n.exit_codes, std::vector<int>{128 + SIGKILL});
  EXPECT_TRUE(gone(pid));
}

TEST(Supervision, APlannedKillIsKeptApartFromTheCleanStops) {
  TempDir dir;
  SupervisedNode n = sleeper(dir);
  n.spec.summary = true;
  n.argv = {"sh", "-c", "exec sleep 30", "--"};  // takes (and ignores) --summary-file FILE
  n.start();
  ASSERT_EQ(n.summaries.size(), 1u);
  EXPECT_EQ(n.summaries[0], dir.file("sleeper.json"));
  n.kill();
  EXPECT_EQ(n.killed_codes, std::vector<int>{128 + SIGKILL});
  EXPECT_TRUE(n.exit_codes.empty());
  EXPECT_EQ(n.killed_summaries.count(0), 1u);
  EXPECT_FALSE(n.check_exited());
}

TEST(Supervision, PlaceholdersAndExecutables) {
  const std::map<std::string, std::string> vars = {{"device_name", "dev7"}, {"domain", "9"}};
  EXPECT_EQ(expand("--device-name ${device_name} --domain ${domain}", vars, "f"),
            "--device-name dev7 --domain 9");
  try {
    expand("--x ${nope}", vars, "faults[2].command");
    FAIL();
  } catch (const common::ConfigError& e) {
    EXPECT_EQ(e.field(), "faults[2].command");
    EXPECT_NE(e.reason().find("${nope}"), std::string::npos);
  }
  EXPECT_THROW(expand("${domain", vars, "f"), common::ConfigError);
  EXPECT_EQ(split("  a  b\tc "), (std::vector<std::string>{"a", "b", "c"}));
  EXPECT_EQ(find_executable("sh", "f"), "sh");  // on PATH
  EXPECT_THROW(find_executable("cdhd-no-such-tool", "nodes[0].executable"), common::ConfigError);
  EXPECT_THROW(find_executable("/nonexistent/cdhd-tool", "nodes[0].executable"),
               common::ConfigError);
}

// ---------------------------------------------------------------------------------------
// The process kind of a fault plan

FaultSpec process_fault(const std::string& name, double at_s, double for_s,
                        const std::string& command, double kill_after_s = 2) {
  FaultSpec f;
  f.action = "process";
  f.name = name;
  f.at_s = at_s;
  f.for_s = for_s;
  f.command = command;
  f.kill_after_s = kill_after_s;
  return f;
}

/// Steps the plan every 10 ms from t0 = now until `until` (session s) or every fault is done.
void run_plan(FaultPlan& plan, double until_s, Monitor& mon) {
  const auto t0 = Clock::now();
  std::vector<std::string> failures;
  while (std::chrono::duration<double>(Clock::now() - t0).count() < until_s) {
    plan.step(Clock::now(), t0, mon, 1000ms, failures);
    if (std::all_of(plan.runs().begin(), plan.runs().end(),
                    [](const FaultRun& r) { return r.phase == FaultRun::Phase::kDone; })) {
      break;
    }
    std::this_thread::sleep_for(10ms);
  }
  EXPECT_TRUE(failures.empty());
}

TEST(ProcessFault, RunsDuringItsWindowWithItsPlaceholdersAndIsStoppedBySigterm) {
  TempDir dir;
  const std::string script = dir.write("fault.sh", R"(
echo "started for $1" > "$2"
trap 'echo "stopped by TERM" >> "$2"; echo bye; exit 0' TERM
echo "output of $1"
while :; do sleep 0.02; done
)");
  const std::string marker = dir.file("marker");
  std::vector<std::unique_ptr<SupervisedNode>> nodes;
  FaultPlan plan({process_fault("writer", 0.3, 0.5, "sh " + script + " ${device_name} " + marker)},
                 nodes, {{"device_name", "dev7"}}, dir.str());
  Monitor mon;
  const auto t0 = Clock::now();
  std::vector<std::string> failures;
  plan.step(t0, t0, mon, 1000ms, failures);
  EXPECT_EQ(plan.runs()[0].phase, FaultRun::Phase::kPending);  // not before its at_s
  std::this_thread::sleep_for(150ms);
  plan.step(Clock::now(), t0, mon, 1000ms, failures);
  EXPECT_FALSE(std::filesystem::exists(marker));
  run_plan(plan, 3.0, mon);
  const FaultRun& r = plan.runs()[0];
  ASSERT_EQ(r.phase, FaultRun::Phase::kDone);
  EXPECT_EQ(r.process->end(), ProcessRun::End::kTerminated);
  EXPECT_EQ(r.process->exit_code(), 0);  // its TERM trap's exit
  EXPECT_EQ(read_text(marker), "started for dev7\nstopped by TERM\n");
  EXPECT_NE(r.process->output_tail().find("output of dev7"), std::string::npos);
  EXPECT_NE(r.process->output_tail().find("bye"), std::string::npos);
  EXPECT_EQ(r.process->log_file(), dir.file("writer.log"));
  // It ran about for_s: from ~0.3 s to ~0.8 s of the plan.
  const double ran = std::chrono::duration<double>(r.resume - r.start).count();
  EXPECT_GE(ran, 0.45);
  EXPECT_LT(ran, 1.5);
  EXPECT_EQ(r.process->describe(), "stopped by SIGTERM (exit 0)");
  EXPECT_FALSE(plan.excused("echo"));  // a process excuses no stream
}

TEST(ProcessFault, OneIgnoringSigtermIsKilledAfterItsGrace) {
  TempDir dir;
  std::vector<std::unique_ptr<SupervisedNode>> nodes;
  Monitor mon;
  FaultPlan plan({process_fault("stubborn", 0, 0.2,
                                "sh " + dir.write("s.sh",
                                                  "trap '' TERM\nwhile :; do "
                                                  "sleep 0.02; done\n"),
                                0.3)},
                 nodes, {}, dir.str());
  run_plan(plan, 3.0, mon);
  const FaultRun& r = plan.runs()[0];
  ASSERT_EQ(r.phase, FaultRun::Phase::kDone);
  EXPECT_EQ(r.process->end(), ProcessRun::End::kKilled);
  EXPECT_EQ(r.process->exit_code(), 128 + SIGKILL);
  const double ran = std::chrono::duration<double>(r.resume - r.start).count();
  EXPECT_GE(ran, 0.45);  // 0.2 s, then 0.3 s of grace after the SIGTERM
}

TEST(ProcessFault, OneEndingOnItsOwnIsRecordedAndTheRunsEndStopsTheRest) {
  TempDir dir;
  std::vector<std::unique_ptr<SupervisedNode>> nodes;
  FaultPlan plan({process_fault("quick", 0, 5, "sh " + dir.write("quick.sh", "exit 3\n")),
                  process_fault("long", 0, 60, "sleep 60", 0.5)},
                 nodes, {}, dir.str());
  Monitor mon;
  run_plan(plan, 0.6, mon);
  const ProcessRun& quick = *plan.runs()[0].process;
  EXPECT_EQ(quick.end(), ProcessRun::End::kExited);
  EXPECT_EQ(quick.exit_code(), 3);
  EXPECT_FALSE(quick.stop_requested());
  ASSERT_TRUE(plan.runs()[1].process->running());
  const pid_t pid = plan.runs()[1].process->pid();
  plan.finish();
  EXPECT_EQ(plan.runs()[1].process->end(), ProcessRun::End::kTerminated);
  EXPECT_EQ(plan.runs()[1].phase, FaultRun::Phase::kDone);
  EXPECT_TRUE(gone(pid));
}

TEST(ProcessFault, ACommandThatCannotRunIsAConfigErrorOnItsField) {
  TempDir dir;
  std::vector<std::unique_ptr<SupervisedNode>> nodes;
  FaultSpec f = process_fault("x", 1, 1, "cdhd-no-such-tool --flood");
  f.file_index = 3;
  try {
    FaultPlan plan({f}, nodes, {}, dir.str());
    FAIL();
  } catch (const common::ConfigError& e) {
    EXPECT_EQ(e.field(), "faults[3].command");
  }
  f.command = "sleep ${nope}";
  EXPECT_THROW(FaultPlan({f}, nodes, {}, dir.str()), common::ConfigError);
}

}  // namespace
}  // namespace cdhd::system
