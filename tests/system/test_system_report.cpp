// The report's checks: a value printed with the digits its budget comparison needs, a check
// whose window lies outside the run "not run" (neither passed nor failed), a failing
// process fault named with its exit status, the stream budgets charged from the status.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "cdhd/system/report.hpp"
#include "system_test_support.hpp"

namespace cdhd::system {
namespace {

using json = nlohmann::json;
using test::TempDir;

TEST(ReportNumbers, AValueAndItsBudgetPrintApartWhenTheyDiffer) {
  // The round trip that failed as "5e+04 us (budget 5e+04 us)".
  EXPECT_EQ(fmt_pair(50008.7, 50000), (std::pair<std::string, std::string>{"50009", "50000"}));
  EXPECT_EQ(fmt_pair(0.1004, 0.1), (std::pair<std::string, std::string>{"0.1004", "0.1"}));
  EXPECT_EQ(fmt_pair(999.96, 1000), (std::pair<std::string, std::string>{"999.96", "1000"}));
  EXPECT_EQ(fmt_pair(20000, 20000), (std::pair<std::string, std::string>{"20000", "20000"}));
  EXPECT_EQ(fmt_pair(0, 0.1), (std::pair<std::string, std::string>{"0", "0.1"}));
  // Tiny numbers keep an exponent, with the digits to tell them apart.
  const auto [a, b] = fmt_pair(1.0004e-6, 1e-6);
  EXPECT_NE(a, b);
  // Three significant digits of a lone number, no exponent in the usual range.
  EXPECT_EQ(fmt_num(50008.7), "50009");
  EXPECT_EQ(fmt_num(0.0123456), "0.0123");
  EXPECT_EQ(fmt_num(2.5), "2.5");
  EXPECT_EQ(fmt_num(-1), "-1");
}

TEST(ReportChecks, NotRunIsNeitherPassedNorFailed) {
  Checks c;
  c.add("a", true, "fine");
  c.not_run("b", "the run ended at 5 s, before it");
  EXPECT_TRUE(c.all_ok());
  const json j = c.to_json();
  EXPECT_EQ(j[1]["status"], "not run");
  EXPECT_EQ(j[1]["ok"], true);
  EXPECT_NE(c.text().find("[not run] b: the run ended"), std::string::npos);
  c.add("c", false, "bad");
  EXPECT_FALSE(c.all_ok());
  EXPECT_EQ(c.to_json()[2]["status"], "failed");
  EXPECT_NE(c.text().find("[FAIL] c: bad"), std::string::npos);
}

/// A run of two nodes (a master, one source) that never started, with the master's summary
/// written by the test: what the report judges is what the test put there.
struct FakeRun {
  TempDir& dir;
  SystemSpec sys;
  std::vector<std::unique_ptr<SupervisedNode>> nodes;
  Monitor mon;
  std::vector<FaultRun> faults;
  StatusLine line{NodeNames{}, [](const std::string&) { return false; }};
  RunRecord rec;

  explicit FakeRun(TempDir& d, const json& master_summary) : dir(d) {
    auto master = std::make_unique<SupervisedNode>();
    master->spec.name = "master";
    master->spec.kind = "master";
    master->summaries = {dir.write("master.json", master_summary.dump())};
    master->exit_codes = {0};
    auto echo = std::make_unique<SupervisedNode>();
    echo->spec.name = "echo";
    echo->spec.kind = "source";
    echo->spec.source_id = 1;
    echo->spec.summary = false;
    echo->exit_codes = {0};
    nodes.push_back(std::move(master));
    nodes.push_back(std::move(echo));
    sys.budgets.rtt_p99_us = 50000;
    rec.sys = &sys;
    rec.nodes = &nodes;
    rec.master = nodes[0].get();
    rec.mon = &mon;
    rec.faults = &faults;
    rec.line = &line;
    rec.elapsed_s = 20;
    rec.state_before_stop = "ENABLED";
  }

  [[nodiscard]] json check(const Report& r, const std::string& prefix) const {
    for (const json& c : r.json["checks"]) {
      if (c["check"].get<std::string>().rfind(prefix, 0) == 0) return c;
    }
    ADD_FAILURE() << "no check " << prefix;
    return json::object();
  }
};

json summary_with_p99(double p99) {
  return {
      {"cycles", 1000},
      {"rate_hz", 1000.0},
      {"stalls", 0},
      {"foreign_masters", 0},
      {"sources", {{{"id", 1}, {"rtt_count", 900}, {"rtt_us", {{"p50", 300.0}, {"p99", p99}}}}}}};
}

TEST(Report, ARoundTripJustOverItsBudgetFailsWithDigitsThatShowIt) {
  TempDir dir;
  FakeRun run(dir, summary_with_p99(50008.7));
  const Report r = build_report(run.rec);
  const json c = run.check(r, "echo: round trip p99 within budget");
  EXPECT_EQ(c["status"], "failed");
  EXPECT_EQ(c["detail"], "50009 us over 900 answers (budget 50000 us)");
  EXPECT_NE(r.text.find("[FAIL] echo: round trip p99 within budget: 50009 us over 900 answers "
                        "(budget 50000 us)"),
            std::string::npos)
      << r.text;
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.json["ok"], false);
  // At the budget it passes: the comparison is <=.
  TempDir dir2;
  FakeRun at(dir2, summary_with_p99(50000));
  EXPECT_EQ(at.check(build_report(at.rec), "echo: round trip p99")["status"], "ok");
}

TEST(Report, AWindowOutsideTheRunIsNotRunAndAWindowInsideIsJudged) {
  TempDir dir;
  FakeRun run(dir, summary_with_p99(300));
  run.sys.envelopes = {{"master", "force", 25, 30, 0.5, 3},   // after the 20 s run
                       {"master", "force", 10, 30, 0.5, 3}};  // starts inside: no samples
  FaultSpec late;
  late.node = "echo";
  late.action = "kill";
  late.at_s = 24;
  FaultRun pending;
  pending.spec = late;
  pending.node = run.nodes[1].get();
  pending.source = 1;
  run.faults.push_back(std::move(pending));
  FaultRun process;
  process.spec.action = "process";
  process.spec.name = "flood";
  process.spec.at_s = 22;
  process.spec.for_s = 3;
  process.process = std::make_unique<ProcessRun>("flood", std::vector<std::string>{"true"},
                                                 dir.file("flood.log"), std::chrono::seconds(1));
  run.faults.push_back(std::move(process));
  const Report r = build_report(run.rec);
  EXPECT_EQ(run.check(r, "force of master in [0.5, 3] N during 25-30 s")["status"], "not run");
  EXPECT_EQ(run.check(r, "force of master in [0.5, 3] N during 10-30 s")["status"], "failed");
  const json f = run.check(r, "fault kill echo at 24 s for 1 s: happened");
  EXPECT_EQ(f["status"], "not run");
  EXPECT_EQ(f["detail"], "the run ended at 20 s, before it");
  EXPECT_EQ(run.check(r, "fault process flood at 22 s for 3 s: ran its window")["status"],
            "not run");
  EXPECT_NE(r.text.find("[not run] fault kill echo"), std::string::npos);
  EXPECT_NE(r.text.find("check(s) not run"), std::string::npos);
}

TEST(Report, AProcessThatEndedOnItsOwnWithAnErrorFailsItsCheck) {
  TempDir dir;
  FakeRun run(dir, summary_with_p99(300));
  FaultRun r;
  r.spec.action = "process";
  r.spec.name = "dup";
  r.spec.at_s = 2;
  r.spec.for_s = 5;
  r.process = std::make_unique<ProcessRun>(
      "dup", std::vector<std::string>{"sh", "-c", "echo refused: bad option >&2; exit 2"},
      dir.file("dup.log"), std::chrono::seconds(1));
  ASSERT_TRUE(r.process->start());
  while (r.process->running()) r.process->poll();
  r.phase = FaultRun::Phase::kDone;
  r.start = run.rec.t0 + std::chrono::seconds(2);
  r.resume = r.start + std::chrono::milliseconds(10);
  run.faults.push_back(std::move(r));
  const Report rep = build_report(run.rec);
  const json c = run.check(rep, "fault process dup at 2 s for 5 s: ran its window");
  EXPECT_EQ(c["status"], "failed");
  EXPECT_NE(c["detail"].get<std::string>().find("exited on its own with 2"), std::string::npos);
  const json& p = rep.json["processes"][0];
  EXPECT_EQ(p["exit_code"], 2);
  EXPECT_NE(p["output_tail"].get<std::string>().find("refused: bad option"), std::string::npos);
}

TEST(Report, StreamsAreChargedFromTheStatusAndJudgedWithTheirDigits) {
  TempDir dir;
  FakeRun run(dir, summary_with_p99(300));
  std::set<std::string> excused_now;
  NodeNames names;
  names.of_source[1] = "echo";
  StatusLine line(names, [&](const std::string& n) { return excused_now.count(n) != 0; });
  run.rec.line = &line;
  common::msg::DeviceStatus s{};
  s.source_count = 1;
  s.sources[0].source_id = 1;
  const auto tick = [&](std::uint64_t accepted, std::uint64_t missed) {
    s.sources[0].accepted = accepted;
    s.sources[0].deadline_missed = missed;
    run.mon.on_device_status(s, Clock::now());
    line.tick(1.0, run.mon, run.nodes);
  };
  tick(0, 0);
  tick(9000, 1001);  // 1001 of 10001: 0.1001, just over a 0.1 budget
  excused_now.insert("echo");
  tick(9500, 5000);  // in a fault's window: not charged
  excused_now.clear();
  run.sys.budgets.deadline_miss_fraction = 0.1;
  const Report r = build_report(run.rec);
  const json c = run.check(r, "master <- echo servo_cf: deadline misses within budget");
  EXPECT_EQ(c["status"], "failed");
  EXPECT_EQ(c["detail"], "0.1001 of 10001 (budget 0.1)");
  const json& st = r.json["streams"][0];
  EXPECT_EQ(st["samples"], 9000);
  EXPECT_EQ(st["excused_deadline_missed"], 3999);
}

}  // namespace
}  // namespace cdhd::system
