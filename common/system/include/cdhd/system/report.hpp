#pragma once
// The report of a run (report.json, report.txt): every check with its verdict (ok, failed,
// or not run: a check whose window lies outside the run, such as a fault planned after the
// run's end, judges nothing and fails nothing), the streams against their budgets, the
// round-trip paths, the master's loop stalls, each fault's detection, pick-up, fade-in and
// force steps, each process fault's end and output, the topics, the force envelopes and the
// shared-memory hygiene. A value is printed beside its budget with the digits needed to
// compare the two ("50009 us (budget 50000 us)", never "5e+04 us (budget
// 5e+04 us)"). Built after the run, from what the
// supervisor kept; the DDS readers are gone by then (the monitor is read without its lock).

#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "cdhd/common/stall_witness.hpp"
#include "cdhd/system/faults.hpp"
#include "cdhd/system/monitor.hpp"
#include "cdhd/system/spec.hpp"
#include "cdhd/system/status_line.hpp"
#include "cdhd/system/supervision.hpp"

namespace cdhd::system {

/// A number with 3 significant digits, in fixed notation from 0.001 to 1e9 (5.01e-05
/// outside it): 50000, 0.0123, 2.5.
std::string fmt_num(double v);
/// `value` and `budget` on one grid of decimals, 3 significant digits of the larger and
/// more (up to 6) until two different numbers print differently; trailing zeros dropped:
/// (50008.7, 50000) -> {"50009", "50000"}, (0.1004, 0.1) -> {"0.1004", "0.1"}.
std::pair<std::string, std::string> fmt_pair(double value, double budget);

struct Check {
  enum class Status { kOk, kFailed, kNotRun };
  std::string name;
  Status status = Status::kOk;
  std::string detail;
  [[nodiscard]] bool failed() const { return status == Status::kFailed; }
};

class Checks {
 public:
  void add(std::string name, bool ok, std::string detail);
  /// A check whose window lies outside the run: listed, neither passed nor failed.
  void not_run(std::string name, std::string detail);
  [[nodiscard]] const std::vector<Check>& list() const { return list_; }
  /// No check failed (checks not run do not count).
  [[nodiscard]] bool all_ok() const;
  /// [{"check", "ok", "status": "ok" | "failed" | "not run", "detail"}]; "ok" is false only
  /// for a failed check.
  [[nodiscard]] nlohmann::json to_json() const;
  /// "  [ ok ] name: detail" lines ("[FAIL]", "[not run]").
  [[nodiscard]] std::string text() const;

 private:
  std::vector<Check> list_;
};

/// What the supervisor kept of a run: the report's input.
struct RunRecord {
  const SystemSpec* sys = nullptr;
  std::string system_path;
  const std::vector<std::unique_ptr<SupervisedNode>>* nodes = nullptr;
  const SupervisedNode* master = nullptr;
  const Monitor* mon = nullptr;
  const std::vector<FaultRun>* faults = nullptr;
  const StatusLine* line = nullptr;
  std::vector<std::string> failures;
  Clock::time_point t0{};
  double elapsed_s = 0;
  bool interrupted = false;
  std::string state_before_stop = "-", reason_before_stop = "-";
  std::vector<common::StallWitness::Gap> witness_gaps;
  bool witness_fifo = false, witness_pinned = false;
  std::uint64_t witness_dropped = 0;
  std::vector<std::string> shm_left;  // stale_segments() after the stop

  /// Session seconds of a supervisor time point.
  [[nodiscard]] double session(Clock::time_point t) const {
    return std::chrono::duration<double>(t - t0).count();
  }
};

struct Report {
  nlohmann::json json;
  std::string text;
  bool ok = false;
};

/// Every check and section of the report.
Report build_report(const RunRecord& run);

/// The force envelopes: each one's samples in its window; a window that starts at or
/// after the run's end is not run.
nlohmann::json check_envelopes(const RunRecord& run, Checks& checks);
/// A loop stall of the master seen in its status: a jump of its skipped periods between two
/// statuses of more than 50 periods.
struct StallSeen {
  double from_s, to_s;  // session s
  std::uint64_t periods;
  bool planned;          // in the window of a planned freeze of the master
  bool machine = false;  // the stall witness stalled too: the machine's
};
std::vector<StallSeen> find_stalls(const RunRecord& run, double master_rate_hz);

/// The planned faults (the master's summary gives the cables' bounds: null when missing); a
/// fault the run ended before is not run.
nlohmann::json check_faults(const RunRecord& run, const nlohmann::json& master_summary,
                            const std::vector<StallSeen>& stalls, Checks& checks);
/// Each stream's deadline misses and losses against the budgets.
nlohmann::json check_streams(const RunRecord& run, Checks& checks);

}  // namespace cdhd::system
