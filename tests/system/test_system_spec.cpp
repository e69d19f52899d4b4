// The system file and the fault plan: a valid one reads back as written, a broken one is
// refused with the field named, the plan's faults are scheduled (order, overlaps, the run's
// end).
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "cdhd/common/config_error.hpp"
#include "cdhd/system/spec.hpp"
#include "system_test_support.hpp"

namespace cdhd::system {
namespace {

using test::TempDir;

// Values chosen away from every default, so a key read into the wrong member (or not read)
// shows.
const char* kSystem = R"(
names: {device: dev7, robot: psm3, env: env2, mapper: map2}
dds: {profile: my.profile, domain: 17, test_drop_percent: 3}
duration_s: 33
stop_timeout_s: 4
startup_timeout_s: 9
nodes:
  - {name: master, kind: master, executable: cdhd-master, args: "--device-name ${device}",
     cpus: "1", fifo_priority: 7}
  - {name: echo, kind: source, executable: cdhd-echo, source_id: 5, status: echo_st,
     path: "pose -> echo -> master", path_adds: "env:latency_us", summary_file: false}
  - {name: env, executable: cdhd-virtual-env, enabled: false}
faults:
  - {node: echo, action: kill, at_s: 12, down_s: 2, restart: false, grace_s: 0.5}
  - {node: master, action: stop, at_s: 3, down_s: 0.25}
envelopes:
  - {node: echo, quantity: grasp, from_s: 1.5, to_s: 2.5, min: 0.25, max: 3}
budgets: {rtt_p99_us: 1234, deadline_miss_fraction: 0.02, max_unplanned_stalls: 4,
          max_machine_stalls: 6}
check_shm: false
)";

/// The message of the ConfigError that reading `system` (and `plan`) throws; "" if none.
std::string load_error(const TempDir& dir, const std::string& system,
                       const std::string& plan = "") {
  try {
    load_system(dir.write("system.yaml", system), plan.empty() ? "" : dir.write("plan.yaml", plan));
  } catch (const common::ConfigError& e) {
    return e.what();
  }
  return "";
}

std::string with_faults(const std::string& faults) {
  const std::string s = kSystem;
  const auto a = s.find("faults:\n"), b = s.find("envelopes:");
  return s.substr(0, a) + "faults:\n" + faults + "\n" + s.substr(b);
}

TEST(SystemSpec, AValidFileReadsBackAsWritten) {
  TempDir dir;
  const SystemSpec s = load_system(dir.write("system.yaml", kSystem));
  EXPECT_EQ(s.device, "dev7");
  EXPECT_EQ(s.robot, "psm3");
  EXPECT_EQ(s.env, "env2");
  EXPECT_EQ(s.mapper, "map2");
  EXPECT_EQ(s.profile, "my.profile");
  EXPECT_EQ(s.domain, 17u);
  EXPECT_EQ(s.test_drop_percent, 3);
  EXPECT_DOUBLE_EQ(s.duration_s, 33);
  EXPECT_DOUBLE_EQ(s.stop_timeout_s, 4);
  EXPECT_DOUBLE_EQ(s.startup_timeout_s, 9);
  ASSERT_EQ(s.nodes.size(), 3u);
  EXPECT_EQ(s.nodes[0].kind, "master");
  EXPECT_EQ(s.nodes[0].args, "--device-name ${device}");
  EXPECT_EQ(s.nodes[0].cpus, "1");
  EXPECT_EQ(s.nodes[0].fifo_priority, 7);
  EXPECT_EQ(s.nodes[1].source_id, 5u);
  EXPECT_EQ(s.nodes[1].status, "echo_st");
  EXPECT_EQ(s.nodes[1].path_adds, "env:latency_us");
  EXPECT_FALSE(s.nodes[1].summary);
  EXPECT_FALSE(s.nodes[2].enabled);
  EXPECT_EQ(s.nodes[2].kind, "node");
  // Faults in session order, each keeping its place in the file for its errors.
  ASSERT_EQ(s.faults.size(), 2u);
  EXPECT_EQ(s.faults[0].node, "master");
  EXPECT_EQ(s.faults[0].action, "stop");
  EXPECT_DOUBLE_EQ(s.faults[0].down_s, 0.25);
  EXPECT_EQ(s.faults[0].field(), "faults[1]");
  EXPECT_EQ(s.faults[1].action, "kill");
  EXPECT_FALSE(s.faults[1].restart);
  EXPECT_DOUBLE_EQ(s.faults[1].grace_s, 0.5);
  EXPECT_DOUBLE_EQ(s.faults[1].end_s(), 14);
  ASSERT_EQ(s.envelopes.size(), 1u);
  EXPECT_EQ(s.envelopes[0].quantity, "grasp");
  EXPECT_DOUBLE_EQ(s.envelopes[0].min_n, 0.25);
  EXPECT_DOUBLE_EQ(s.budgets.rtt_p99_us, 1234);
  EXPECT_DOUBLE_EQ(s.budgets.deadline_miss_fraction, 0.02);
  EXPECT_EQ(s.budgets.max_unplanned_stalls, 4);
  EXPECT_EQ(s.budgets.max_machine_stalls, 6);
  EXPECT_FALSE(s.check_shm);
}

TEST(SystemSpec, APlanReplacesTheFaultsAndWhatItGives) {
  TempDir dir;
  const SystemSpec s = load_system(dir.write("system.yaml", kSystem), dir.write("plan.yaml", R"(
duration_s: 50
faults: [{node: echo, action: term, at_s: 20}]
budgets: {rtt_p99_us: 999}
)"));
  EXPECT_DOUBLE_EQ(s.duration_s, 50);
  ASSERT_EQ(s.faults.size(), 1u);
  EXPECT_EQ(s.faults[0].action, "term");
  EXPECT_DOUBLE_EQ(s.budgets.rtt_p99_us, 999);
  // What the plan does not give stays the system file's.
  EXPECT_DOUBLE_EQ(s.budgets.deadline_miss_fraction, 0.02);
  EXPECT_EQ(s.envelopes.size(), 1u);
}

TEST(SystemSpec, TheShippedSystemAndPlansLoad) {
  const std::string dir = std::string(CDHD_SOURCE_DIR) + "/deploy/system";
  const SystemSpec s = load_system(dir + "/system.yaml");
  EXPECT_NO_THROW(check_faults_end(s));
  int plans = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("faults_", 0) != 0 && name != "loss.yaml") continue;
    SCOPED_TRACE(name);
    const SystemSpec p = load_system(dir + "/system.yaml", e.path().string());
    EXPECT_NO_THROW(check_faults_end(p));
    ++plans;
  }
  EXPECT_GE(plans, 3);
}

TEST(SystemSpec, ABrokenSystemFileNamesTheField) {
  TempDir dir;
  std::string s = kSystem;
  const auto bad = [&](const std::string& from, const std::string& to) {
    std::string t = s;
    const auto at = t.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return t.replace(at, from.size(), to);
  };
  EXPECT_NE(
      load_error(dir, bad("source_id: 5,", "source_id: 5, colour: red,")).find("nodes[1].colour"),
      std::string::npos);
  EXPECT_NE(load_error(dir, bad("source_id: 5,", "")).find("nodes[1].source_id"),
            std::string::npos);
  EXPECT_NE(load_error(dir, bad("domain: 17", "domain: 300")).find("dds.domain"),
            std::string::npos);
  EXPECT_NE(load_error(dir, bad("name: env,", "name: echo,")).find("nodes[2].name: duplicate"),
            std::string::npos);
  EXPECT_NE(load_error(dir, bad("kind: master,", "")).find("exactly one node of kind: master"),
            std::string::npos);
  EXPECT_NE(load_error(dir, bad("from_s: 1.5, to_s: 2.5", "from_s: 2.5, to_s: 1.5"))
                .find("envelopes[0].to_s"),
            std::string::npos);
}

TEST(SystemSpec, ABrokenFaultNamesItsPlaceInTheFile) {
  TempDir dir;
  // Not a node, the master killed, a wrong type: each names faults[i] as written.
  EXPECT_NE(load_error(dir, kSystem, "faults: [{node: echo, at_s: 1}, {node: ghost, at_s: 5}]")
                .find("faults[1].node: not a node of the list"),
            std::string::npos);
  EXPECT_NE(load_error(dir, kSystem, "faults: [{node: master, action: kill, at_s: 5}]")
                .find("faults[0].action: the master can only be frozen"),
            std::string::npos);
  const std::string typed = load_error(dir, kSystem, "faults: [{node: echo, at_s: soon}]");
  EXPECT_NE(typed.find("faults[0].at_s"), std::string::npos) << typed;
  EXPECT_NE(load_error(dir, kSystem, "faults: [{node: echo, action: explode, at_s: 1}]")
                .find("faults[0].action"),
            std::string::npos);
}

TEST(SystemSpec, AProcessFaultNeedsItsCommandAndWindow) {
  TempDir dir;
  EXPECT_NE(load_error(dir, kSystem, "faults: [{action: process, at_s: 1, for_s: 2}]")
                .find("faults[0].command"),
            std::string::npos);
  EXPECT_NE(load_error(dir, kSystem, "faults: [{action: process, at_s: 1, command: sleep 9}]")
                .find("faults[0].for_s"),
            std::string::npos);
  EXPECT_NE(load_error(dir, kSystem, "faults: [{node: echo, at_s: 1, command: sleep 9}]")
                .find("faults[0].command: only for action: process"),
            std::string::npos);
  EXPECT_NE(load_error(dir, kSystem,
                       "faults: [{action: process, node: echo, at_s: 1, for_s: 1, command: x}]")
                .find("faults[0].node"),
            std::string::npos);
  EXPECT_NE(load_error(dir, kSystem,
                       "faults: [{action: process, name: a, at_s: 1, for_s: 1, command: x},"
                       " {action: process, name: a, at_s: 2, for_s: 1, command: y}]")
                .find("faults[1].name: duplicate"),
            std::string::npos);
  TempDir d2;
  const SystemSpec s =
      load_system(d2.write("system.yaml", kSystem),
                  d2.write("plan.yaml",
                           "faults: [{action: process, at_s: 1, for_s: 2.5, kill_after_s: 0.5, "
                           "command: \"sleep ${domain}\"}]"));
  ASSERT_EQ(s.faults.size(), 1u);
  EXPECT_TRUE(s.faults[0].is_process());
  EXPECT_EQ(s.faults[0].name, "process0");  // a name from its place when it has none
  EXPECT_EQ(s.faults[0].command, "sleep ${domain}");
  EXPECT_DOUBLE_EQ(s.faults[0].end_s(), 3.5);
  EXPECT_DOUBLE_EQ(s.faults[0].kill_after_s, 0.5);
}

TEST(FaultSchedule, NodeFaultsMayNotOverlapAndTheErrorNamesBoth) {
  TempDir dir;
  // In the file the later fault comes first: the error names it by its place in the file.
  const std::string e = load_error(dir, with_faults("  - {node: echo, action: term, at_s: 10}\n"
                                                    "  - {node: master, action: stop, at_s: 2, "
                                                    "down_s: 9}"));
  EXPECT_NE(e.find("faults[0].at_s: overlaps the fault before (faults[1], at 2 s for 9 s)"),
            std::string::npos)
      << e;
  // Back to back is no overlap.
  EXPECT_EQ(load_error(dir, with_faults("  - {node: echo, action: term, at_s: 11}\n"
                                        "  - {node: master, action: stop, at_s: 2, down_s: 9}")),
            "");
}

TEST(FaultSchedule, AProcessMayOverlapAnyFault) {
  TempDir dir;
  const SystemSpec s = load_system(dir.write(
      "system.yaml",
      with_faults("  - {node: echo, action: kill, at_s: 4, down_s: 3}\n"
                  "  - {action: process, name: flood, at_s: 5, for_s: 10, command: sleep 60}\n"
                  "  - {node: master, action: stop, at_s: 8, down_s: 1}\n"
                  "  - {action: process, name: dup, at_s: 1, for_s: 20, command: sleep 60}")));
  ASSERT_EQ(s.faults.size(), 4u);
  EXPECT_EQ(s.faults[0].name, "dup");  // in session order
  EXPECT_EQ(s.faults[1].node, "echo");
  EXPECT_EQ(s.faults[2].name, "flood");
  EXPECT_EQ(s.faults[3].node, "master");
}

TEST(FaultSchedule, AFaultEndingAfterTheRunIsRefusedWithItsEndAndTheWayOut) {
  TempDir dir;
  SystemSpec s = load_system(dir.write(
      "system.yaml", with_faults("  - {node: echo, action: kill, at_s: 4, down_s: 1}\n"
                                 "  - {action: process, at_s: 6, for_s: 15, command: sleep 1}")));
  s.duration_s = 21.5;
  EXPECT_NO_THROW(check_faults_end(s));
  s.duration_s = 20;
  try {
    check_faults_end(s);
    FAIL() << "a process ending at 21 s accepted in a 20 s run";
  } catch (const common::ConfigError& e) {
    EXPECT_EQ(e.field(), "faults[1].at_s");
    EXPECT_NE(e.reason().find("ends at 21 s"), std::string::npos) << e.what();
    EXPECT_NE(e.reason().find("(20 s)"), std::string::npos) << e.what();
    EXPECT_NE(e.reason().find("--no-faults"), std::string::npos) << e.what();
  }
  s.duration_s = 21;  // ending exactly at the end is not before it
  EXPECT_THROW(check_faults_end(s), common::ConfigError);
  s.duration_s = 5;  // the node fault (4 + 1) is refused first
  try {
    check_faults_end(s);
    FAIL();
  } catch (const common::ConfigError& e) {
    EXPECT_EQ(e.field(), "faults[0].at_s");
    EXPECT_NE(e.reason().find("ends at 5 s"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace cdhd::system
