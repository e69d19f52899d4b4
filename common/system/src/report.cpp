#include "cdhd/system/report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>

#include "cdhd/common/topics.hpp"

namespace cdhd::system {

namespace msg = common::msg;
namespace topics = common::topics;
using json = nlohmann::json;

// ---------------------------------------------------------------------------------------
// Numbers

namespace {

std::string strip_zeros(std::string s) {
  if (s.find('.') == std::string::npos || s.find('e') != std::string::npos) return s;
  while (s.back() == '0') s.pop_back();
  if (s.back() == '.') s.pop_back();
  return s;
}

std::string printf_num(const char* f, int digits, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, digits, v);
  return b;
}

double norm(const std::array<double, 3>& f) {
  return std::sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]);
}

double distance(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return norm({b[0] - a[0], b[1] - a[1], b[2] - a[2]});
}

}  // namespace

std::pair<std::string, std::string> fmt_pair(double value, double budget) {
  const double mag = std::max(std::abs(value), std::abs(budget));
  const bool fixed = std::isfinite(mag) && mag >= 1e-3 && mag < 1e9;
  int digits = fixed ? std::max(0, 2 - static_cast<int>(std::floor(std::log10(mag)))) : 3;
  const int most = digits + 6;
  std::string a, b;
  for (; digits <= most; ++digits) {
    a = printf_num(fixed ? "%.*f" : "%.*g", digits, value);
    b = printf_num(fixed ? "%.*f" : "%.*g", digits, budget);
    if (a != b || value == budget) break;
  }
  return {strip_zeros(a), strip_zeros(b)};
}

std::string fmt_num(double v) {
  return fmt_pair(v, v).first;
}

// ---------------------------------------------------------------------------------------
// Checks

void Checks::add(std::string name, bool ok, std::string detail) {
  list_.push_back(
      {std::move(name), ok ? Check::Status::kOk : Check::Status::kFailed, std::move(detail)});
}

void Checks::not_run(std::string name, std::string detail) {
  list_.push_back({std::move(name), Check::Status::kNotRun, std::move(detail)});
}

bool Checks::all_ok() const {
  return std::none_of(list_.begin(), list_.end(), [](const Check& c) { return c.failed(); });
}

json Checks::to_json() const {
  json out = json::array();
  for (const Check& c : list_) {
    const char* status = c.status == Check::Status::kOk       ? "ok"
                         : c.status == Check::Status::kFailed ? "failed"
                                                              : "not run";
    out.push_back(
        {{"check", c.name}, {"ok", !c.failed()}, {"status", status}, {"detail", c.detail}});
  }
  return out;
}

std::string Checks::text() const {
  std::string out;
  for (const Check& c : list_) {
    const char* tag = c.status == Check::Status::kOk       ? "[ ok ]"
                      : c.status == Check::Status::kFailed ? "[FAIL]"
                                                           : "[not run]";
    out += std::string("  ") + tag + " " + c.name + ": " + c.detail + "\n";
  }
  return out;
}

// ---------------------------------------------------------------------------------------
// Nodes and their summaries

namespace {

json read_summary(const std::string& f) {
  std::ifstream in(f);
  if (!in) return {{"error", "not written: " + f}};
  json s;
  try {
    in >> s;
  } catch (const std::exception& e) {
    s = {{"error", std::string("unreadable: ") + e.what()}};
  }
  return s;
}

/// Each node's runs, exit codes and summaries; `master_summary` gets the master's last.
json check_nodes(const RunRecord& run, json& master_summary, Checks& checks) {
  json jnodes = json::object();
  for (const auto& n : *run.nodes) {
    json jn = {{"kind", n->spec.kind},
               {"runs", n->runs},
               {"exit_codes", n->exit_codes},
               {"unexpected_exits", n->unexpected_exits},
               {"killed_exit_codes", n->killed_codes},
               {"summaries", json::array()}};
    for (std::size_t i = 0; i < n->summaries.size(); ++i) {
      if (n->killed_summaries.count(i) != 0) {  // a killed run writes none
        jn["summaries"].push_back({{"killed", true}, {"file", n->summaries[i]}});
      } else {
        jn["summaries"].push_back(read_summary(n->summaries[i]));
      }
    }
    if (n.get() == run.master && !jn["summaries"].empty()) master_summary = jn["summaries"].back();
    const std::size_t killed_runs = n->killed_summaries.size();
    const bool clean =
        std::all_of(n->exit_codes.begin(), n->exit_codes.end(), [](int c) { return c == 0; }) &&
        n->unexpected_exits.empty();
    std::string codes;
    for (int c : n->exit_codes) {
      if (!codes.empty()) codes += ',';
      codes += std::to_string(c);
    }
    checks.add(
        n->spec.name + " ran and stopped cleanly", clean,
        "exit code(s) " + codes + (n->unexpected_exits.empty() ? "" : ", ended on its own") +
            (n->killed_codes.empty() ? std::string()
                                     : std::string(", ") + std::to_string(n->killed_codes.size()) +
                                           " run(s) killed as planned"));
    bool summaries_ok = true;
    for (const json& s : jn["summaries"]) summaries_ok = summaries_ok && !s.contains("error");
    checks.add(
        n->spec.name + " wrote its summary", summaries_ok,
        std::to_string(n->summaries.size() - killed_runs) + " file(s)" +
            (killed_runs > 0 ? " (" + std::to_string(killed_runs) + " killed run(s) wrote none)"
                             : ""));
    jnodes[n->spec.name] = jn;
  }
  for (const std::string& f : run.failures) checks.add("no node failed", false, f);
  return jnodes;
}

}  // namespace

json check_streams(const RunRecord& run, Checks& checks) {
  const Budgets& bg = run.sys->budgets;
  json jstreams = json::array();
  for (const auto& [key, b] : run.line->streams()) {
    const double miss_frac =
        b.samples + b.missed > 0
            ? static_cast<double>(b.missed) / static_cast<double>(b.samples + b.missed)
            : 0.0;
    const double lost_frac =
        b.samples > 0 ? static_cast<double>(b.lost) / static_cast<double>(b.samples) : 0.0;
    jstreams.push_back({{"stream", key},
                        {"samples", b.samples},
                        {"deadline_missed", b.missed},
                        {"lost", b.lost},
                        {"excused_deadline_missed", b.excused_missed},
                        {"deadline_miss_fraction", miss_frac},
                        {"lost_fraction", lost_frac}});
    const auto [miss_s, miss_b] = fmt_pair(miss_frac, bg.deadline_miss_fraction);
    checks.add(key + ": deadline misses within budget",
               b.counted && b.samples > 0 && miss_frac <= bg.deadline_miss_fraction,
               miss_s + " of " + std::to_string(b.samples + b.missed) + " (budget " + miss_b + ")");
    if (b.check_lost) {
      const auto [lost_s, lost_b] = fmt_pair(lost_frac, bg.lost_fraction);
      checks.add(key + ": lost samples within budget", lost_frac <= bg.lost_fraction,
                 lost_s + " (" + std::to_string(b.lost) + ", budget " + lost_b + ")");
    }
  }
  return jstreams;
}

// ---------------------------------------------------------------------------------------
// Round-trip paths

namespace {

/// The composed path: the master's round trip plus each hop's latency from the nodes'
/// summaries (percentiles do not add exactly: p50s add to a typical figure, p99s to a bound
/// of the tail).
json composed_path(const RunRecord& run, const SupervisedNode& n, const json& jnodes, double p50,
                   double p99, std::uint64_t count, Checks& checks) {
  double c50 = p50, c99 = p99;
  json hops = json::array();
  bool complete = count > 0;
  for (const std::string& hop : split(n.spec.path_adds)) {
    const std::string node_name = hop.substr(0, hop.find(':'));
    const std::string key = hop.substr(hop.find(':') + 1);
    json h;
    if (jnodes.contains(node_name) && !jnodes[node_name]["summaries"].empty()) {
      const json& sm = jnodes[node_name]["summaries"].back();
      if (sm.contains(key)) h = sm[key];
    }
    if (h.is_null() || !h.contains("p50")) {
      complete = false;
      hops.push_back({{"hop", hop}, {"missing", true}});
      continue;
    }
    c50 += h.value("p50", 0.0);
    c99 += h.value("p99", 0.0);
    hops.push_back(
        {{"hop", hop}, {"p50_us", h.value("p50", 0.0)}, {"p99_us", h.value("p99", 0.0)}});
  }
  const double budget = run.sys->budgets.composed_rtt_p99_us;
  const auto [v, b] = fmt_pair(c99, budget);
  checks.add(n.spec.name + ": composed path " + n.spec.path + " p99 within budget",
             complete && c99 <= budget,
             v + " us (p50 " + fmt_num(c50) + " us, budget " + b + " us)" +
                 (complete ? "" : ", a hop is missing"));
  return {{"path", n.spec.path}, {"p50_us", c50},
          {"p99_us", c99},       {"measured", "pose -> " + n.spec.name + " -> master"},
          {"hops", hops},        {"complete", complete}};
}

json check_paths(const RunRecord& run, const json& jnodes, const json& master_summary,
                 Checks& checks) {
  const Budgets& bg = run.sys->budgets;
  json jpaths = json::array();
  const std::uint64_t cycles =
      master_summary.contains("cycles") ? master_summary["cycles"].get<std::uint64_t>() : 0;
  for (const auto& n : *run.nodes) {
    if (n->spec.kind != "source") continue;
    json src;
    if (master_summary.contains("sources")) {
      for (const json& s : master_summary["sources"]) {
        if (s.value("id", 0u) == n->spec.source_id) src = s;
      }
    }
    const json rtt = src.is_null() ? json::object() : src["rtt_us"];
    const double p50 = rtt.value("p50", 0.0), p99 = rtt.value("p99", 0.0);
    const std::uint64_t count = src.is_null() ? 0 : src.value("rtt_count", std::uint64_t{0});
    jpaths.push_back(
        {{"source", n->spec.name},
         {"id", n->spec.source_id},
         {"path", n->spec.path.empty() ? "pose -> " + n->spec.name + " -> master" : n->spec.path},
         {"count", count},
         {"p50_us", p50},
         {"p99_us", p99},
         {"p999_us", rtt.value("p999", 0.0)},
         {"max_us", rtt.value("max", 0.0)},
         {"deadline_misses", src.is_null() ? 0 : src.value("deadline_misses", 0)},
         {"dip_cycles", src.is_null() ? 0 : src.value("dip_cycles", 0)}});
    if (!n->spec.path_adds.empty()) {
      jpaths.back()["composed"] = composed_path(run, *n, jnodes, p50, p99, count, checks);
    }
    const auto [v, b] = fmt_pair(p99, bg.rtt_p99_us);
    checks.add(n->spec.name + ": round trip p99 within budget", count > 0 && p99 <= bg.rtt_p99_us,
               v + " us over " + std::to_string(count) + " answers (budget " + b + " us)");
    const double share =
        cycles > 0 ? static_cast<double>(count) / static_cast<double>(cycles) : 0.0;
    const auto [sv, sb] = fmt_pair(share, bg.min_rate_fraction);
    checks.add(n->spec.name + ": answered most poses", share >= bg.min_rate_fraction,
               sv + " of " + std::to_string(cycles) + " cycles used (budget " + sb + ")");
  }
  return jpaths;
}

/// A planned freeze of the master: [start, resume] in session s (resume: the run's end
/// while it is still frozen).
std::vector<std::pair<double, double>> master_freezes(const RunRecord& run) {
  std::vector<std::pair<double, double>> out;
  for (const FaultRun& r : *run.faults) {
    if (r.node != run.master || !r.happened()) continue;
    out.emplace_back(run.session(r.start),
                     r.resume != Clock::time_point{} ? run.session(r.resume) : run.elapsed_s);
  }
  return out;
}

/// A stall witness gap in session s.
std::pair<double, double> witness_gap_s(const RunRecord& run, const common::StallWitness::Gap& g) {
  const auto at = [&](std::int64_t ns) {
    return run.mon->session(run.mon->raw(Clock::time_point(std::chrono::nanoseconds(ns))));
  };
  return {at(g.from_ns), at(g.to_ns)};
}

}  // namespace

// ---------------------------------------------------------------------------------------
// The master's loop stalls

std::vector<StallSeen> find_stalls(const RunRecord& run, double master_rate_hz) {
  const Monitor& mon = *run.mon;
  const auto freezes = master_freezes(run);
  std::vector<StallSeen> out;
  for (std::size_t i = 1; i < mon.status_forces.size(); ++i) {
    const Monitor::StatusForce& a = mon.status_forces[i - 1];
    const Monitor::StatusForce& b = mon.status_forces[i];
    if (b.seq <= a.seq || b.skipped < a.skipped + 50) continue;
    StallSeen st{mon.session(a.t), mon.session(b.t) + 0.1, b.skipped - a.skipped, false};
    st.planned = std::any_of(freezes.begin(), freezes.end(), [&](const auto& w) {
      return st.to_s >= w.first - 0.05 && st.from_s <= w.second + 0.1;
    });
    const double stall_s = static_cast<double>(st.periods) / master_rate_hz;
    st.machine = !st.planned && run.witness_fifo &&
                 std::any_of(run.witness_gaps.begin(), run.witness_gaps.end(), [&](const auto& g) {
                   const auto [from, to] = witness_gap_s(run, g);
                   return to >= st.from_s && from <= st.to_s && to - from >= 0.5 * stall_s;
                 });
    out.push_back(st);
  }
  return out;
}

namespace {

json stalls_json(const RunRecord& run, const std::vector<StallSeen>& stalls, json& report) {
  json jstalls = json::array();
  for (const StallSeen& st : stalls) {
    jstalls.push_back({{"from_s", st.from_s},
                       {"to_s", st.to_s},
                       {"periods", st.periods},
                       {"planned", st.planned},
                       {"machine", st.machine}});
  }
  json jgaps = json::array();
  for (const auto& g : run.witness_gaps) {
    const auto [from, to] = witness_gap_s(run, g);
    jgaps.push_back({{"from_s", from}, {"to_s", to}, {"cpu", g.cpu}});
  }
  report["machine_stalls"] = {{"witness_fifo", run.witness_fifo},
                              {"witness_pinned", run.witness_pinned},
                              {"gaps", jgaps},
                              {"gaps_not_kept", run.witness_dropped}};
  return jstalls;
}

/// The largest rendered force change per status period over the status samples outside
/// `windows` (session s).
double largest_step_outside(const Monitor& mon,
                            const std::vector<std::pair<double, double>>& windows) {
  double outside = 0.0;
  for (std::size_t i = 1; i < mon.status_forces.size(); ++i) {
    const Monitor::StatusForce& a = mon.status_forces[i - 1];
    const Monitor::StatusForce& b = mon.status_forces[i];
    const double ta = mon.session(a.t), tb = mon.session(b.t);
    if (b.seq <= a.seq || std::any_of(windows.begin(), windows.end(), [&](const auto& w) {
          return tb >= w.first && ta <= w.second;
        })) {
      continue;
    }
    outside = std::max(outside, distance(a.f, b.f) / static_cast<double>(b.seq - a.seq));
  }
  return outside;
}

/// The master's cables in bounds and no force step (outside its freezes and loop stalls).
void check_master_forces(const RunRecord& run, const json& x, const std::vector<StallSeen>& stalls,
                         Checks& checks) {
  const Budgets& bg = run.sys->budgets;
  const double tmin = x.value("t_min_n", 0.0), tmax = x.value("t_max_n", 0.0),
               tol = bg.tension_tolerance_n;
  const double lo = std::min(x.value("motor_tension_min_n", 0.0), x.value("tension_min_n", 0.0));
  const double hi = std::max(x.value("motor_tension_max_n", 0.0), x.value("tension_max_n", 0.0));
  const auto [lo_s, tmin_s] = fmt_pair(lo, tmin);
  const auto [hi_s, tmax_s] = fmt_pair(hi, tmax);
  checks.add("every cable in [t_min, t_max] throughout (every cycle)",
             lo >= tmin - tol && hi <= tmax + tol && x.value("distributed_cycles", 0) > 0,
             "[" + lo_s + ", " + hi_s + "] N in [" + tmin_s + ", " + tmax_s + "] N, " +
                 std::to_string(x.value("distributed_cycles", 0)) + " distributed cycles");
  const double step = x.value("max_force_step_n", 1e9);
  // Freezes of the master drop its force to the pretension (its stall: see the faults):
  // then the whole run's largest change between two cycles is that drop, and the check
  // takes the status samples outside those freezes instead.
  std::vector<std::pair<double, double>> windows;
  for (const auto& [a, b] : master_freezes(run)) windows.emplace_back(a - 0.05, b + 0.1);
  for (const StallSeen& st : stalls) windows.emplace_back(st.from_s - 0.05, st.to_s);
  if (windows.empty()) {
    const auto [v, b] = fmt_pair(step, bg.max_force_step_n);
    checks.add("no force step (largest change between two cycles)", step <= bg.max_force_step_n,
               v + " N (budget " + b + " N)");
  } else {
    const double outside = largest_step_outside(*run.mon, windows);
    const auto [v, b] = fmt_pair(outside, bg.max_force_step_n);
    checks.add("no force step outside the master's freezes and loop stalls (per status period)",
               outside <= bg.max_force_step_n,
               v + " N (budget " + b + " N); whole run between two cycles " + fmt_num(step) +
                   " N (the stalls' drops to pretension)");
  }
}

/// State before the stop, its stalls against the budgets, no second master.
void check_master_stalls(const RunRecord& run, const json& ms, const std::vector<StallSeen>& stalls,
                         Checks& checks) {
  const Budgets& bg = run.sys->budgets;
  int unplanned = 0, machine = 0;
  for (const StallSeen& st : stalls) {
    unplanned += st.planned || st.machine ? 0 : 1;
    machine += st.machine ? 1 : 0;
  }
  checks.add("master ENABLED until the stop", run.state_before_stop == "ENABLED",
             "last status " + run.state_before_stop + " (" + run.reason_before_stop + ")");
  // A frozen master (a stop fault of it) stalls its loop once per freeze longer than its
  // stall period: those stalls are planned; any other is not.
  const int planned = static_cast<int>(master_freezes(run).size());
  checks.add("master saw no unplanned stall of its own (beyond the budget) and no second master",
             ms.value("stalls", 1000) <= planned + machine + bg.max_unplanned_stalls &&
                 ms.value("foreign_masters", 1) == 0,
             "stalls " + std::to_string(ms.value("stalls", -1)) + " (" + std::to_string(planned) +
                 " planned freezes, " + std::to_string(machine) + " the machine's, " +
                 std::to_string(unplanned) + " of its own, budget " +
                 std::to_string(bg.max_unplanned_stalls) + "), foreign masters " +
                 std::to_string(ms.value("foreign_masters", -1)));
  if (bg.max_machine_stalls >= 0 || machine > 0 || !run.witness_gaps.empty()) {
    checks.add("machine stalls within budget (the stall witness stalled too)",
               bg.max_machine_stalls < 0 || machine <= bg.max_machine_stalls,
               std::to_string(machine) + " of the master's stalls, " +
                   std::to_string(run.witness_gaps.size()) +
                   " witness gap(s) over 20 ms in all (budget " +
                   (bg.max_machine_stalls < 0 ? std::string("none")
                                              : std::to_string(bg.max_machine_stalls)) +
                   ")");
  }
}

}  // namespace

// ---------------------------------------------------------------------------------------
// Faults

namespace {

/// Times of one node fault, session s.
struct FaultTimes {
  double start, resume, back, end;  // end: the window's (back + grace_s, at most the run's)
  bool is_back;
};

FaultTimes fault_times(const RunRecord& run, const FaultRun& r) {
  FaultTimes t{};
  t.start = run.session(r.start);
  t.resume = r.phase >= FaultRun::Phase::kResumed ? run.session(r.resume) : run.elapsed_s;
  t.is_back = r.back != Clock::time_point{};
  t.back = t.is_back ? run.session(r.back) : run.elapsed_s;
  t.end = std::min(run.elapsed_s, t.back + r.spec.grace_s);
  return t;
}

/// Detection: a source: the master's state of it leaves full weight; the master: a peer
/// reports it lost; another node: a peer reports its peer lost. (seconds after it, who).
std::pair<double, std::string> detection(const RunRecord& run, const FaultRun& r,
                                         const FaultTimes& ft, json& jf) {
  const Monitor& mon = *run.mon;
  if (r.source != 0) {
    for (const Monitor::StatusForce& f : mon.status_forces) {
      const double t = mon.session(f.t);
      if (t < ft.start) continue;
      for (std::uint32_t i = 0; i < f.sources; ++i) {
        if (f.id[i] == r.source && (f.weight[i] < 1.0F || f.mode[i] != msg::SourceMode::kActive)) {
          return {t - ft.start, "master"};
        }
      }
    }
    return {-1.0, ""};
  }
  double detect = -1.0;
  std::string by;
  json peers = json::object();
  const std::uint32_t flag = r.node == run.master ? msg::kNodeMasterLost : msg::kNodePeerLost;
  for (const Monitor::ForceSample& f : mon.forces) {
    const double t = mon.session(f.t);
    if (f.who == "master" || f.who == r.node->spec.status || t < ft.start || t > ft.back) continue;
    const auto it = r.lost_flags_before.find(f.who);
    const std::uint32_t before = it != r.lost_flags_before.end() ? it->second : 0u;
    if ((f.flags & flag & ~before) != 0 && !peers.contains(f.who)) {
      peers[f.who] = t - ft.start;
      if (detect < 0.0 || t - ft.start < detect) {
        detect = t - ft.start;
        by = f.who;
      }
    }
  }
  jf["peer_detection_s"] = peers;
  return {detect, by};
}

/// Fade-in after the resume, per source: the weight rises linearly; from the first status
/// seen with it above 0 (the launcher may hear the master again only after the fade began,
/// after a freeze beyond the lease) the whole fade is (t_full - t_first) / (1 - w_first).
/// Returns the shortest (-1: none measured).
double fade_in(const RunRecord& run, const FaultRun& r, const FaultTimes& ft,
               const NodeNames& names, json& fades) {
  double fade_min = -1.0;
  const std::set<std::uint32_t> ids =
      r.source != 0 ? std::set<std::uint32_t>{r.source} : r.full_before;
  for (const std::uint32_t id : ids) {
    double first = -1.0, full = -1.0, w_first = 0.0;
    bool dipped = false;
    for (const Monitor::StatusForce& f : run.mon->status_forces) {
      const double t = run.mon->session(f.t);
      if (t < ft.start || t > ft.back + 0.05) continue;
      for (std::uint32_t i = 0; i < f.sources; ++i) {
        if (f.id[i] != id) continue;
        if (f.weight[i] < 1.0F) dipped = true;
        if (t >= ft.resume && f.weight[i] > 0.0F && f.weight[i] < 1.0F && first < 0.0) {
          first = t;
          w_first = f.weight[i];
        }
        if (t >= ft.resume && dipped && f.weight[i] >= 1.0F && full < 0.0) full = t;
      }
    }
    const std::string name =
        names.of_source.count(id) ? names.of_source.at(id) : std::to_string(id);
    if (first >= 0.0 && full >= first && w_first <= 0.8) {
      const double fade = (full - first) / (1.0 - w_first);
      fades[name] = fade;
      fade_min = fade_min < 0.0 ? fade : std::min(fade_min, fade);
    } else {
      fades[name] = dipped ? -1.0 : 0.0;  // 0: never left full weight
    }
  }
  return fade_min;
}

/// The rendered force over a fault's window: the largest change and the largest rise per
/// status period, the cables' range.
struct WindowForces {
  double worst = 0, worst_at = 0, rise = 0, rise_at = 0, lo = 1e300, hi = -1e300;
};

WindowForces window_forces(const Monitor& mon, double from_s, double to_s) {
  WindowForces w;
  for (std::size_t i = 1; i < mon.status_forces.size(); ++i) {
    const Monitor::StatusForce& a = mon.status_forces[i - 1];
    const Monitor::StatusForce& b = mon.status_forces[i];
    const double tb = mon.session(b.t);
    if (tb < from_s || mon.session(a.t) > to_s || b.seq <= a.seq) continue;
    if (b.tension_max > 0.0) {
      w.lo = std::min(w.lo, b.tension_min);
      w.hi = std::max(w.hi, b.tension_max);
    }
    const double periods = static_cast<double>(b.seq - a.seq);
    const double d = distance(a.f, b.f) / periods;
    if (d > w.worst) {
      w.worst = d;
      w.worst_at = tb;
    }
    const double up = (norm(b.f) - norm(a.f)) / periods;
    if (up > w.rise) {
      w.rise = up;
      w.rise_at = tb;
    }
  }
  return w;
}

/// The force before the fault: the rendered one (mean over 0.3 s) and the source's own
/// (its NodeStatus; -1 without one).
std::pair<double, double> force_before(const RunRecord& run, const FaultRun& r, double ts) {
  const Monitor& mon = *run.mon;
  double before = 0.0, own = -1.0;
  std::size_t nb = 0;
  for (const Monitor::StatusForce& f : mon.status_forces) {
    const double t = mon.session(f.t);
    if (t >= ts - 0.3 && t < ts) {
      before += norm(f.f);
      ++nb;
    }
  }
  before = nb > 0 ? before / static_cast<double>(nb) : 0.0;
  if (r.source != 0 && !r.node->spec.status.empty()) {
    double sum = 0.0;
    std::size_t n = 0;
    for (const Monitor::ForceSample& f : mon.forces) {
      const double t = mon.session(f.t);
      if (f.who == r.node->spec.status && t >= ts - 0.3 && t < ts) {
        sum += f.f;
        ++n;
      }
    }
    if (n > 0) own = sum / static_cast<double>(n);
  }
  return {before, own};
}

bool in_stall(const std::vector<StallSeen>& stalls, double a, double b) {
  return std::any_of(stalls.begin(), stalls.end(),
                     [&](const StallSeen& st) { return b >= st.from_s - 0.05 && a <= st.to_s; });
}

/// The checks of one node fault that happened: detected, picked up, no step (or no
/// resumption at full force), the cables.
void node_fault_checks(const RunRecord& run, const FaultRun& r, const std::string& what,
                       const json& jf, double ref, bool stalled, double t_lo, double t_hi,
                       Checks& checks) {
  const Budgets& bg = run.sys->budgets;
  const double detect = jf["detection_s"].get<double>();
  if (r.spec.down_s >= 0.1 || r.spec.action != "stop") {
    checks.add("fault " + what + ": detected", detect >= 0.0,
               detect >= 0.0
                   ? fmt_num(detect) + " s after it (" + jf["detected_by"].get<std::string>() + ")"
                   : "not detected");
  }
  if (r.spec.action == "stop" || r.spec.restart) {
    const double fade = jf["fade_in_min_s"].get<double>();
    checks.add("fault " + what + ": picked up again", jf["back"].get<bool>(),
               jf["back"].get<bool>()
                   ? "back " + fmt_num(jf["pickup_s"].get<double>()) + " s after the " +
                         (r.spec.action == "stop" ? "SIGCONT" : "restart") +
                         (fade >= 0.0 ? ", fade-in " + fmt_num(fade) + " s" : "")
                   : "not back by the end");
  }
  const double budget = jf["step_budget_n"].get<double>();
  const std::string budget_text = " (budget " + fmt_num(bg.outage_step_fraction) + " x " +
                                  fmt_num(ref) + " N + " + fmt_num(bg.fault_step_floor_n) + " N";
  const double worst = jf["largest_status_step_n"].get<double>();
  if (r.node == run.master || stalled) {
    // The master's own freeze (or a loop stall of it in this window): its loop stalled, so it
    // drops to the pretension (its pose is re-estimated from a cold start, the sources'
    // commands are as old as the freeze) and fades every source in again: the drop is the safe
    // state, like a fault's; what must not happen is a rise at once (a stale source at full
    // force).
    const double rise = jf["largest_status_rise_n"].get<double>();
    const auto [v, b] = fmt_pair(rise, budget);
    checks.add("fault " + what + ": no resumption at full force (through a fade)" +
                   (stalled ? " (a loop stall of the master in its window)" : ""),
               rise <= budget,
               "largest rise " + v + " N per status period at " +
                   fmt_num(jf["largest_status_rise_at_s"].get<double>()) + " s" + budget_text +
                   " = " + b + " N); the stall's drop to pretension " + fmt_num(worst) + " N");
  } else {
    const auto [v, b] = fmt_pair(worst, budget);
    checks.add("fault " + what + ": no force step (through a fade)", worst <= budget,
               "largest change " + v + " N per status period at " +
                   fmt_num(jf["largest_status_step_at_s"].get<double>()) + " s" + budget_text +
                   " = " + b + " N)");
  }
  const double lo = jf["tension_range_n"][0].get<double>(),
               hi = jf["tension_range_n"][1].get<double>();
  if (jf["has_tensions"].get<bool>()) {
    const double tol = bg.tension_tolerance_n;
    checks.add("fault " + what + ": every cable in [t_min, t_max]",
               lo >= t_lo - tol && hi <= t_hi + tol,
               "[" + fmt_num(lo) + ", " + fmt_num(hi) + "] N over its window's status samples");
  }
}

json node_fault(const RunRecord& run, const FaultRun& r, const std::vector<StallSeen>& stalls,
                double t_lo, double t_hi, Checks& checks) {
  const Budgets& bg = run.sys->budgets;
  const std::string what = r.spec.action + " " + r.node->spec.name + " at " + fmt_num(r.spec.at_s) +
                           " s for " + fmt_num(r.spec.down_s) + " s";
  json jf = {{"node", r.node->spec.name}, {"action", r.spec.action},   {"at_s", r.spec.at_s},
             {"down_s", r.spec.down_s},   {"restart", r.spec.restart}, {"kind", r.node->spec.kind},
             {"source_id", r.source},     {"happened", r.happened()}};
  if (!r.happened()) {
    checks.not_run("fault " + what + ": happened",
                   "the run ended at " + fmt_num(run.elapsed_s) + " s, before it");
    return jf;
  }
  const FaultTimes ft = fault_times(run, r);
  jf["start_s"] = ft.start;
  jf["resume_s"] = ft.resume;
  jf["back"] = ft.is_back;
  jf["statuses_not_heard_since"] = r.silent_statuses;
  if (r.spec.action == "stop") jf["frozen_seen"] = r.frozen_seen;
  const auto [detect, by] = detection(run, r, ft, jf);
  jf["detection_s"] = detect;
  jf["detected_by"] = by;
  jf["pickup_s"] = ft.is_back ? ft.back - ft.resume : -1.0;
  json fades = json::object();
  const double fade_min = r.spec.action == "stop" || r.spec.restart
                              ? fade_in(run, r, ft, NodeNames::of(*run.nodes), fades)
                              : -1.0;
  jf["fade_in_s"] = fades;
  jf["fade_in_min_s"] = fade_min;
  const auto [before, own] = force_before(run, r, ft.start);
  const WindowForces w = window_forces(*run.mon, ft.start - 0.1, ft.end);
  const double ref = own >= 0.0 ? own : before;
  jf["rendered_force_before_n"] = before;
  jf["source_force_before_n"] = own;
  jf["largest_status_step_n"] = w.worst;
  jf["largest_status_step_at_s"] = w.worst_at;
  jf["largest_status_rise_n"] = w.rise;
  jf["largest_status_rise_at_s"] = w.rise_at;
  jf["step_budget_n"] = bg.outage_step_fraction * ref + bg.fault_step_floor_n;
  jf["window_s"] = {ft.start - 0.1, ft.end};
  jf["tension_range_n"] = {w.lo < 1e299 ? w.lo : 0.0, w.hi > -1e299 ? w.hi : 0.0};
  jf["has_tensions"] = w.lo < 1e299;
  const bool stalled = r.node != run.master && in_stall(stalls, ft.start - 0.1, ft.end);
  jf["loop_stall_in_window"] = stalled;
  node_fault_checks(run, r, what, jf, ref, stalled, t_lo, t_hi, checks);
  jf.erase("has_tensions");
  return jf;
}

/// A process fault: it ran its window (still running at its SIGTERM, or ended on its own
/// with 0), its exit status and the tail of its output.
json process_fault(const RunRecord& run, const FaultRun& r, Checks& checks) {
  const ProcessRun& p = *r.process;
  const std::string what = "process " + r.spec.name + " at " + fmt_num(r.spec.at_s) + " s for " +
                           fmt_num(r.spec.for_s) + " s";
  json jp = {{"name", r.spec.name},   {"command", p.argv()}, {"at_s", r.spec.at_s},
             {"for_s", r.spec.for_s}, {"log", p.log_file()}, {"happened", r.happened()}};
  if (!r.happened()) {
    checks.not_run("fault " + what + ": ran its window",
                   "the run ended at " + fmt_num(run.elapsed_s) + " s, before it");
    return jp;
  }
  const bool ended_early = p.end() == ProcessRun::End::kExited && !p.stop_requested();
  const bool ok = p.end() == ProcessRun::End::kTerminated || p.end() == ProcessRun::End::kKilled ||
                  (p.end() == ProcessRun::End::kExited && p.exit_code() == 0);
  jp["start_s"] = run.session(r.start);
  jp["end_s"] = r.resume != Clock::time_point{} ? run.session(r.resume) : run.elapsed_s;
  jp["end"] = p.describe();
  jp["exit_code"] = p.exit_code() ? json(*p.exit_code()) : json(nullptr);
  jp["output_tail"] = p.output_tail();
  checks.add(
      "fault " + what + ": ran its window", ok,
      p.describe() +
          (ended_early
               ? " after " + fmt_num(jp["end_s"].get<double>() - jp["start_s"].get<double>()) + " s"
               : "") +
          " (output: " + p.log_file() + ")");
  return jp;
}

}  // namespace

json check_faults(const RunRecord& run, const json& master_summary,
                  const std::vector<StallSeen>& stalls, Checks& checks) {
  const json x = master_summary.is_object() && master_summary.contains("extremes")
                     ? master_summary["extremes"]
                     : json::object();
  const double t_lo = x.value("t_min_n", 0.0), t_hi = x.value("t_max_n", 0.0);
  json out = {{"faults", json::array()}, {"processes", json::array()}};
  for (const FaultRun& r : *run.faults) {
    if (r.process) {
      out["processes"].push_back(process_fault(run, r, checks));
    } else {
      out["faults"].push_back(node_fault(run, r, stalls, t_lo, t_hi, checks));
    }
  }
  return out;
}

// ---------------------------------------------------------------------------------------
// Topics, envelopes, shared memory

namespace {

double fraction(std::uint64_t part, std::uint64_t whole) {
  return whole > 0 ? static_cast<double>(part) / static_cast<double>(whole) : 0.0;
}

/// Per topic: received and lost (sequence gaps), from the last statuses.
json topics_section(const RunRecord& run) {
  const Monitor& mon = *run.mon;
  const NodeNames names = NodeNames::of(*run.nodes);
  json jtopics = json::array();
  for (std::uint32_t i = 0; i < mon.last.source_count; ++i) {
    const msg::SourceState& s = mon.last.sources[i];
    jtopics.push_back({{"topic", topics::topic_name(run.sys->device, topics::kServoCf) + " (" +
                                     names.source(s.source_id) + " -> master)"},
                       {"received", s.received},
                       {"lost", s.lost},
                       {"superseded", s.superseded},
                       {"lost_fraction", fraction(s.lost, s.received + s.lost)}});
  }
  for (const auto& [prefix, ns] : mon.nodes) {
    jtopics.push_back({{"topic", names.prefix(prefix) + " inputs (its last run)"},
                       {"received", ns.received},
                       {"lost", ns.lost},
                       {"lost_fraction", fraction(ns.lost, ns.received + ns.lost)}});
  }
  return jtopics;
}

void check_shm(const RunRecord& run, json& report, Checks& checks) {
  const std::vector<std::string>& left = run.shm_left;
  report["shm_segments_left"] = left;
  const bool killed = std::any_of(run.faults->begin(), run.faults->end(), [](const FaultRun& r) {
    return r.spec.action == "kill" && r.happened();
  });
  report["shm_left_by_kill"] = killed && !left.empty();
  if (!run.sys->check_shm) return;
  std::string names;
  for (const std::string& n : left) names += " " + n;
  // A process killed with SIGKILL cannot remove its segments: they are left, mapped by no
  // process (harmless to the restart; tests/tool/check_system_shm.sh). Without a kill a
  // left segment is a failure.
  checks.add(
      "no Fast DDS shared-memory segment left in /dev/shm", left.empty() || killed,
      std::to_string(left.size()) + " new segment(s) no process maps" + names +
          (killed && !left.empty() ? " (after a planned SIGKILL: harmless, see docs/system.md)"
                                   : ""));
}

}  // namespace

json check_envelopes(const RunRecord& run, Checks& checks) {
  json jenv = json::array();
  for (const Envelope& e : run.sys->envelopes) {
    std::string who = e.node;
    for (const auto& n : *run.nodes) {
      if (n->spec.name == e.node && !n->spec.status.empty()) who = n->spec.status;
    }
    const std::string unit = e.quantity == "grasp" ? " N·m" : " N";
    const std::string name = e.quantity + " of " + e.node + " in [" + fmt_num(e.min_n) + ", " +
                             fmt_num(e.max_n) + "]" + unit + " during " + fmt_num(e.from_s) + "-" +
                             fmt_num(e.to_s) + " s";
    json je = {{"node", e.node}, {"quantity", e.quantity}, {"from_s", e.from_s},
               {"to_s", e.to_s}, {"min", e.min_n},         {"max", e.max_n}};
    if (e.from_s >= run.elapsed_s) {
      je["not_run"] = true;
      jenv.push_back(je);
      checks.not_run(name, "the run ended at " + fmt_num(run.elapsed_s) + " s, before its window");
      continue;
    }
    double lo = 1e300, hi = -1e300;
    std::size_t count = 0;
    for (const Monitor::ForceSample& f : run.mon->forces) {
      const double t = run.mon->session(f.t);
      if (f.who != who || t < e.from_s || t > e.to_s) continue;
      const double v = e.quantity == "grasp" ? f.grasp : f.f;
      lo = std::min(lo, v);
      hi = std::max(hi, v);
      ++count;
    }
    je["samples"] = count;
    je["seen_min"] = count ? lo : 0.0;
    je["seen_max"] = count ? hi : 0.0;
    jenv.push_back(je);
    const auto [lo_s, min_s] = fmt_pair(count ? lo : 0.0, e.min_n);
    const auto [hi_s, max_s] = fmt_pair(count ? hi : 0.0, e.max_n);
    checks.add(name, count > 0 && lo >= e.min_n && hi <= e.max_n,
               count
                   ? "seen [" + lo_s + ", " + hi_s + "]" + unit + " over " + std::to_string(count) +
                         " samples (envelope [" + min_s + ", " + max_s + "]" + unit + ")"
                   : "no samples");
  }
  return jenv;
}

// ---------------------------------------------------------------------------------------
// The text report

namespace {

std::string paths_text(const json& jpaths) {
  std::string txt = "round trip per path (the master's, pose seq echoed back):\n";
  char b[320];
  for (const json& p : jpaths) {
    const std::string measured = p.contains("composed")
                                     ? p["composed"]["measured"].get<std::string>() + " (measured)"
                                     : p["path"].get<std::string>();
    std::snprintf(b, sizeof b, "  %-52s n=%-7llu p50 %7.0f us  p99 %7.0f us  max %7.0f us\n",
                  measured.c_str(),
                  static_cast<unsigned long long>(p["count"].get<std::uint64_t>()),
                  p["p50_us"].get<double>(), p["p99_us"].get<double>(), p["max_us"].get<double>());
    txt += b;
    if (!p.contains("composed")) continue;
    const json& c = p["composed"];
    std::snprintf(b, sizeof b, "  %-52s           p50 %7.0f us  p99 %7.0f us  (+ the hops:",
                  c["path"].get<std::string>().c_str(), c["p50_us"].get<double>(),
                  c["p99_us"].get<double>());
    txt += b;
    for (const json& h : c["hops"]) {
      txt += ' ';
      txt += h["hop"].get<std::string>();
      if (h.contains("p50_us")) {
        std::snprintf(b, sizeof b, " %.0f/%.0f", h["p50_us"].get<double>(),
                      h["p99_us"].get<double>());
        txt += b;
      } else {
        txt += " missing";
      }
    }
    txt += ")\n";
  }
  return txt;
}

std::string faults_text(const json& jfaults, const json& jprocesses) {
  std::string txt;
  char b[320];
  if (!jfaults.empty()) {
    txt +=
        "\nfaults (session s; detection from the fault, pick-up from the restart / SIGCONT "
        "to full weight):\n";
  }
  for (const json& f : jfaults) {
    if (!f.value("happened", false)) continue;
    std::snprintf(b, sizeof b,
                  "  %-5s %-7s at %6.2f s for %5.2f s: detected %6.3f s, picked up %6.3f s, "
                  "fade-in %5.3f s, largest step %5.2f N/period (budget %5.2f), cables "
                  "%.2f..%.2f N\n",
                  f["action"].get<std::string>().c_str(), f["node"].get<std::string>().c_str(),
                  f["start_s"].get<double>(), f["down_s"].get<double>(),
                  f["detection_s"].get<double>(), f["pickup_s"].get<double>(),
                  f["fade_in_min_s"].get<double>(), f["largest_status_step_n"].get<double>(),
                  f["step_budget_n"].get<double>(), f["tension_range_n"][0].get<double>(),
                  f["tension_range_n"][1].get<double>());
    txt += b;
    if (!f["statuses_not_heard_since"].empty()) {
      txt += "        (statuses not heard again since: " + f["statuses_not_heard_since"].dump() +
             ")\n";
    }
  }
  if (!jprocesses.empty()) txt += "\nprocesses of the plan (session s):\n";
  for (const json& p : jprocesses) {
    if (!p.value("happened", false)) continue;
    std::snprintf(b, sizeof b, "  %-16s %6.2f .. %6.2f s: %s, output %s\n",
                  p["name"].get<std::string>().c_str(), p["start_s"].get<double>(),
                  p["end_s"].get<double>(), p["end"].get<std::string>().c_str(),
                  p["log"].get<std::string>().c_str());
    txt += b;
  }
  return txt;
}

std::string report_text(const RunRecord& run, const json& report, const Checks& checks) {
  std::string txt = "cdhd system report (" + run.system_path + "), " + fmt_num(run.elapsed_s) +
                    " s\n\n" + paths_text(report["paths"]);
  char b[256];
  txt += "\nstreams (outside the planned outage):\n";
  for (const json& s : report["streams"]) {
    std::snprintf(b, sizeof b, "  %-36s samples %8llu  deadline missed %6llu (%.4f)  lost %6llu\n",
                  s["stream"].get<std::string>().c_str(),
                  static_cast<unsigned long long>(s["samples"].get<std::uint64_t>()),
                  static_cast<unsigned long long>(s["deadline_missed"].get<std::uint64_t>()),
                  s["deadline_miss_fraction"].get<double>(),
                  static_cast<unsigned long long>(s["lost"].get<std::uint64_t>()));
    txt += b;
  }
  txt += faults_text(report["faults"], report["processes"]);
  const int drop = run.sys->test_drop_percent;
  txt +=
      "\ntopics (received, lost by sequence gaps" +
      (drop > 0 ? ", TEST drop " + std::to_string(drop) + " % of data messages" : std::string()) +
      "):\n";
  for (const json& t : report["topics"]) {
    std::snprintf(b, sizeof b, "  %-44s received %8llu  lost %7llu (%.4f)\n",
                  t["topic"].get<std::string>().c_str(),
                  static_cast<unsigned long long>(t["received"].get<std::uint64_t>()),
                  static_cast<unsigned long long>(t["lost"].get<std::uint64_t>()),
                  t["lost_fraction"].get<double>());
    txt += b;
  }
  const auto not_run =
      std::count_if(checks.list().begin(), checks.list().end(),
                    [](const Check& c) { return c.status == Check::Status::kNotRun; });
  txt += "\nchecks:\n" + checks.text() +
         "\nresult: " + (checks.all_ok() ? "every budget met" : "BUDGET MISSED") +
         (not_run > 0 ? " (" + std::to_string(not_run) + " check(s) not run)" : std::string()) +
         "\n";
  return txt;
}

}  // namespace

Report build_report(const RunRecord& run) {
  Checks checks;
  json report;
  const SystemSpec& sys = *run.sys;
  report["system"] = {{"file", run.system_path},    {"device", sys.device},
                      {"robot", sys.robot},         {"env", sys.env},
                      {"domain", sys.domain},       {"profile", sys.profile},
                      {"elapsed_s", run.elapsed_s}, {"interrupted", run.interrupted}};
  report["lines"] = run.line->lines();
  json master_summary = json::object();
  const json jnodes = check_nodes(run, master_summary, checks);
  report["nodes"] = jnodes;
  report["streams"] = check_streams(run, checks);
  report["paths"] = check_paths(run, jnodes, master_summary, checks);
  const std::vector<StallSeen> stalls = find_stalls(run, master_summary.value("rate_hz", 1000.0));
  report["loop_stalls"] = stalls_json(run, stalls, report);
  if (master_summary.contains("extremes")) {
    check_master_forces(run, master_summary["extremes"], stalls, checks);
    report["tensions"] = master_summary["extremes"];
  } else {
    checks.add("master summary has the tension extremes", false, "no master summary");
  }
  if (run.mon->run_tension_min < 1e299) {
    report["status_tension_range_n"] = {run.mon->run_tension_min, run.mon->run_tension_max};
  }
  check_master_stalls(run, master_summary, stalls, checks);
  json faults = check_faults(run, master_summary, stalls, checks);
  report["faults"] = faults["faults"];
  report["processes"] = faults["processes"];
  report["topics"] = topics_section(run);
  report["test_drop_percent"] = sys.test_drop_percent;
  report["envelopes"] = check_envelopes(run, checks);
  check_shm(run, report, checks);
  if (run.interrupted) checks.add("ran to the end", false, "interrupted");
  report["checks"] = checks.to_json();
  report["ok"] = checks.all_ok();
  Report out;
  out.text = report_text(run, report, checks);
  out.ok = checks.all_ok();
  out.json = std::move(report);
  return out;
}

}  // namespace cdhd::system
