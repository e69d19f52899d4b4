// cdhd-launch from outside, on configurations it must refuse before it starts anything:
// exit 2 and the field named (a fault ending after the run with its end time and the way
// out; a mistyped key of a plan).
#include <gtest/gtest.h>

#include <string>

#include "cdhd/common/process.hpp"
#include "system_test_support.hpp"

namespace cdhd::system {
namespace {

using test::TempDir;

/// Runs cdhd-launch on the shipped system with `plan` and `extra` options; its exit code and
/// everything it wrote.
std::pair<int, std::string> launch_with_plan(const TempDir& dir, const std::string& plan,
                                             std::vector<std::string> extra = {}) {
  std::vector<std::string> args = {std::string(CDHD_BINARY_DIR) + "/master/cdhd-launch",
                                   "--system",
                                   std::string(CDHD_SOURCE_DIR) + "/deploy/system/system.yaml",
                                   "--plan",
                                   dir.write("plan.yaml", plan),
                                   "--report-dir",
                                   dir.file("report")};
  args.insert(args.end(), extra.begin(), extra.end());
  common::SpawnOptions o;
  o.log_file = dir.file("launch.out");
  common::ChildProcess p = common::ChildProcess::spawn(args, o);
  const int rc = p.wait();
  return {rc, test::read_text(dir.file("launch.out"))};
}

TEST(LaunchCli, AFaultEndingAfterTheRunIsRefusedBeforeAnythingStarts) {
  TempDir dir;
  const auto [rc, out] = launch_with_plan(
      dir, "faults: [{action: process, name: flood, at_s: 5, for_s: 30, command: sleep 60}]\n",
      {"--duration", "20"});
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("faults[0].at_s: the fault ends at 35 s"), std::string::npos) << out;
  EXPECT_NE(out.find("(20 s)"), std::string::npos) << out;
  EXPECT_NE(out.find("--no-faults"), std::string::npos) << out;
  EXPECT_EQ(out.find("started"), std::string::npos) << out;  // no node was started
}

TEST(LaunchCli, AMistypedPlanKeyIsRefusedWithItsField) {
  TempDir dir;
  const auto [rc, out] =
      launch_with_plan(dir, "faults: [{action: process, at_s: 1, for_s: 2, comand: sleep 5}]\n");
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("faults[0].comand"), std::string::npos) << out;
}

}  // namespace
}  // namespace cdhd::system
