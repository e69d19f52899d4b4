// `cdhd-master`: the master-side haptic process. Loop thread at 1-4 kHz on a device backend
// (the simulated device: `--device sim`), DDS edge on the configured participant profile,
// spdlog outside the loop, clean shutdown on SIGINT / SIGTERM with a final summary.
#include <pthread.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstring>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "cdhd/common/app.hpp"
#include "cdhd/common/cli_checks.hpp"
#include "cdhd/common/dds.hpp"
#include "cdhd/common/dds_cli.hpp"
#include "cdhd/common/freeze_watch.hpp"
#include "cdhd/common/histogram_json.hpp"
#include "cdhd/common/loop_thread.hpp"
#include "cdhd/common/signals.hpp"
#include "cdhd/common/summary_file.hpp"
#include "cdhd/common/version.hpp"
#include "cdhd/device/can_device.hpp"
#include "cdhd/device/sim_device.hpp"
#include "cdhd/master/config.hpp"
#include "cdhd/master/dds_io.hpp"
#include "cdhd/master/haptic_loop.hpp"

namespace {

using namespace cdhd::master;
namespace common = cdhd::common;

/// After this long without a matched peer, the master says so (with a hint).
constexpr std::chrono::seconds kMatchHint{3};

/// Source events are safety events, but a loaded host can produce many a second: each
/// (source, kind) is logged at most once per second, with the count of those not logged since.
class RateLimitedLog {
 public:
  /// True when this event of `source` and `kind` is to be logged; `suppressed` is set to the
  /// number of the same (source, kind) not logged since the last one.
  bool allow(std::uint8_t source, LoopEventKind kind, std::int64_t stamp_ns,
             std::uint64_t& suppressed) {
    Entry& e = entries_[(source % kMaxSources) * kKinds + static_cast<std::size_t>(kind) % kKinds];
    if (e.logged && stamp_ns - e.last_ns < 1000000000) {
      ++e.suppressed;
      return false;
    }
    suppressed = e.suppressed;
    e = Entry{true, stamp_ns, 0};
    return true;
  }

 private:
  static constexpr std::size_t kKinds = 16;
  struct Entry {
    bool logged = false;
    std::int64_t last_ns = 0;
    std::uint64_t suppressed = 0;
  };
  std::array<Entry, kMaxSources * kKinds> entries_{};
};
RateLimitedLog g_source_log;

std::string also(std::uint64_t suppressed) {
  return suppressed == 0 ? ""
                         : fmt::format(" ({} more in the last second, not logged)", suppressed);
}

void log_event(const LoopEvent& e, const HapticLoop& loop) {
  const auto source_name = [&](int i) -> std::string {
    return i < loop.sources().count() ? loop.sources().config(i).name : "?";
  };
  std::uint64_t n = 0;
  switch (e.kind) {
    case LoopEventKind::kStateChanged:
      if (e.state == msg::OperatingStateKind::kFault) {
        spdlog::error("state -> FAULT: {} (device faults 0x{:x}: {})", msg::to_string(e.reason),
                      e.device_faults, cdhd::device::fault_name(e.device_faults));
      } else {
        spdlog::info("state -> {} ({})", msg::to_string(e.state), msg::to_string(e.reason));
      }
      break;
    case LoopEventKind::kCommandRefused:
      spdlog::warn("command '{}' refused in state {}",
                   msg::to_string(static_cast<msg::OperatingCommandKind>(e.code)),
                   msg::to_string(e.state));
      break;
    case LoopEventKind::kCommandUnsupported:
      spdlog::warn("command '{}' (code {}) not supported by this loop: refused",
                   msg::to_string(static_cast<msg::OperatingCommandKind>(e.code)), e.code);
      break;
    case LoopEventKind::kSampleRejected:
      if (g_source_log.allow(e.source, e.kind, e.stamp_ns, n)) {
        spdlog::warn("force source '{}': sample rejected ({}); the rest of the burst is counted{}",
                     source_name(e.source), to_string(static_cast<RejectCause>(e.code)), also(n));
      }
      break;
    case LoopEventKind::kSourceLost:
      if (g_source_log.allow(e.source, e.kind, e.stamp_ns, n)) {
        spdlog::warn(
            "force source '{}' silent beyond its hold time or lost liveliness: fading out{}",
            source_name(e.source), also(n));
      }
      break;
    case LoopEventKind::kSourceReturned:
      if (g_source_log.allow(e.source, e.kind, e.stamp_ns, n)) {
        spdlog::info("force source '{}' active: fading in{}", source_name(e.source), also(n));
      }
      break;
    case LoopEventKind::kWriterRestarted:
      if (g_source_log.allow(e.source, e.kind, e.stamp_ns, n)) {
        spdlog::warn("force source '{}': sequence went backwards (a restarted writer){}",
                     source_name(e.source), also(n));
      }
      break;
    case LoopEventKind::kLoopStalled:
      spdlog::warn("loop stalled (process frozen or starved): force sources fade in again");
      break;
    case LoopEventKind::kReadingGap:
      spdlog::warn("device readings lost for {}{} cycles: held t_min, force sources fade in again",
                   e.code == 255 ? ">= " : "", e.code);
      break;
    case LoopEventKind::kDistributionFailed:
      spdlog::warn("tension distribution failed ({}): holding pretension",
                   cdhd::device::to_string(static_cast<cdhd::device::Status>(e.code)));
      break;
    case LoopEventKind::kDrivesOff:
      spdlog::error("fault hold time elapsed: motor power off");
      break;
  }
}

void drain_events(HapticLoop& loop) {
  LoopEvent e;
  while (loop.events().pop(e)) log_event(e, loop);
}

using common::percentiles_us;
double us(std::int64_t ns) {
  return common::ns_to_us(ns);
}

/// Tension ranges and force extremes over every cycle (HapticLoop::extremes()).
nlohmann::json extremes_json(const HapticLoop& loop) {
  const HapticLoop::Extremes& x = loop.extremes();
  return {{"motor_tension_min_n", x.motor_min_n},
          {"motor_tension_max_n", x.motor_max_n},
          {"tension_min_n", x.all_min_n},
          {"tension_max_n", x.all_max_n},
          {"distributed_cycles", x.distributed_cycles},
          {"t_min_n", x.t_min_n},
          {"t_max_n", x.t_max_n},
          {"max_force_n", x.max_force_n},
          {"max_force_step_n", x.max_force_step_n}};
}

nlohmann::json range_json(const HapticLoop::Range& r, std::uint64_t n) {
  return {{"min", r.min}, {"mean", r.mean(n)}, {"max", r.max}};
}

/// The rendered wrench over the rendered cycles and the share of them the supervisor scaled.
nlohmann::json rendered_json(const HapticLoop& loop) {
  const HapticLoop::Extremes& x = loop.extremes();
  const std::uint64_t n = x.rendered_cycles;
  const std::uint64_t scaled = loop.counters().scaled_cycles;
  return {{"enabled_cycles", x.enabled_cycles},
          {"rendered_cycles", n},
          {"force_n", range_json(x.force_n, n)},
          {"moment_nm", range_json(x.moment_nm, n)},
          {"grasp_moment_nm", range_json(x.grasp_nm, n)},
          {"scaled_cycles", scaled},
          {"scaled_share",
           n > 0 ? static_cast<double>(std::min(scaled, n)) / static_cast<double>(n) : 0.0}};
}

nlohmann::json budgets_json(const RunBudgets& b) {
  return {{"max_overruns", b.max_overruns},
          {"max_overrun_fraction", b.max_overrun_fraction},
          {"max_jitter_p99_us", b.max_jitter_p99_us},
          {"max_deadline_misses_per_s", b.max_deadline_misses_per_s},
          {"max_lost_fraction", b.max_lost_fraction},
          {"max_superseded_fraction", b.max_superseded_fraction}};
}

/// Where and how the master talks DDS, for the hints of the warnings.
struct DdsContext {
  std::string device_name;
  int domain = 0;
  std::string profile;
  std::string stream_qos;
  common::FifoReport dds_scheduling;  // realtime.dds_priority: what the DDS side got
};

std::string nothing_matched_hint(const DdsContext& c) {
  return fmt::format(
      "check that the peers use device name '{}' (--device-name, this master's and "
      "theirs), domain {} (--domain) and a participant profile that can reach this one's "
      "('{}', stream QoS {}: a light peer needs --stream-qos light here); `cdhd topic info "
      "{}/measured_cp --domain {}` shows what is matched and why not",
      c.device_name, c.domain, c.profile, c.stream_qos, c.device_name, c.domain);
}

/// How the run ended, for the summary ("duration elapsed", "SIGINT", "SIGTERM").
struct RunEnd {
  std::string ended_by;
  bool ever_matched = false;  // a reader of measured_cp or a writer of servo_cf at any time
};

/// The summary's loop, state and rendering keys (the sources, topics and verdict come after);
/// `pose_topic`: measured_cp's counters (nullptr without DDS).
nlohmann::json loop_json(const HapticLoop& loop, const common::LoopThread& thread,
                         const TopicCounters* pose_topic, const DdsContext& ctx, double rate_hz,
                         double elapsed_s, const RunEnd& end) {
  const common::LoopThreadStats& t = thread.stats();
  const msg::LoopCounters& c = loop.counters();
  const HapticLoop::Extremes& x = loop.extremes();
  return {{"version", common::version()},
          {"rate_hz", rate_hz},
          {"elapsed_s", elapsed_s},
          {"ended_by", end.ended_by},
          {"cycles", t.cycles},
          {"overruns", t.overruns},
          {"skipped_periods", t.skipped_periods},
          {"jitter_us", percentiles_us(t.jitter)},
          {"latency_us", percentiles_us(t.latency)},
          {"compute_us", percentiles_us(t.compute)},
          {"state", msg::to_string(loop.state())},
          {"reason", msg::to_string(loop.reason())},
          {"poses", c.poses},
          {"poses_superseded_before_sending", pose_topic ? pose_topic->superseded : 0},
          {"pose_handoff_depth", pose_topic ? DdsIo::kPoseHandoffDepth : 0},
          {"dpk_failures", c.dpk_failures},
          {"scaled_cycles", c.scaled_cycles},
          {"commands_refused", c.commands_refused},
          {"stalls", c.stalls},
          {"max_dip_force_n", loop.sources().max_dip_force_n()},
          {"extremes", extremes_json(loop)},
          {"tension_range_n",
           {{"min", x.motor_min_n},
            {"max", x.motor_max_n},
            {"t_min", x.t_min_n},
            {"t_max", x.t_max_n}}},
          {"rendered", rendered_json(loop)},
          {"dds_scheduling",
           {{"priority", ctx.dds_scheduling.priority},
            {"fifo", ctx.dds_scheduling.granted},
            {"error", ctx.dds_scheduling.error != 0
                          ? std::string(std::strerror(ctx.dds_scheduling.error))
                          : std::string()}}},
          {"sources", nlohmann::json::array()},
          {"topics", nlohmann::json::array()}};
}

/// The summary's lines on the loop's timing, the run's end, the rendered wrench and the
/// tensions; `scaled_share` from the summary's "rendered".
void log_loop_summary(const HapticLoop& loop, const common::LoopThread& thread, double rate_hz,
                      double elapsed_s, const RunEnd& end, double scaled_share) {
  const common::LoopThreadStats& t = thread.stats();
  const msg::LoopCounters& c = loop.counters();
  const HapticLoop::Extremes& x = loop.extremes();
  spdlog::info("summary: {} cycles in {:.3f} s at {} Hz, {} overruns ({} periods skipped)",
               t.cycles, elapsed_s, rate_hz, t.overruns, t.skipped_periods);
  spdlog::info(
      "summary: period jitter p50 {:.1f} us, p99 {:.1f} us, p99.9 {:.1f} us, max {:.1f} us; "
      "wake-up latency p99 {:.1f} us; cycle time p50 {:.1f} us, max {:.1f} us",
      us(t.jitter.percentile(0.5)), us(t.jitter.percentile(0.99)), us(t.jitter.percentile(0.999)),
      us(t.jitter.max()), us(t.latency.percentile(0.99)), us(t.compute.percentile(0.5)),
      us(t.compute.max()));
  // The loop's own reason for the end of a run is "duration elapsed" whatever ended it.
  const std::string last_transition = loop.reason() == msg::StateReason::kDurationElapsed
                                          ? "the run ended (" + end.ended_by + ")"
                                          : std::string(msg::to_string(loop.reason()));
  spdlog::info(
      "summary: run ended: {}; final state {} (last transition: {}); poses {}, DPK failures "
      "{}, distribution failures {}, commands refused {}",
      end.ended_by, msg::to_string(loop.state()), last_transition, c.poses, c.dpk_failures,
      c.distribution_failures, c.commands_refused);
  spdlog::info(
      "summary: rendered over {} cycles ({} enabled): |F| min {:.3f} mean {:.3f} max {:.3f} N, "
      "|M| min {:.4f} mean {:.4f} max {:.4f} N*m, grasp moment min {:.4f} mean {:.4f} max "
      "{:.4f} N*m; scaled {} cycles ({:.1f} %)",
      x.rendered_cycles, x.enabled_cycles, x.force_n.min, x.force_n.mean(x.rendered_cycles),
      x.force_n.max, x.moment_nm.min, x.moment_nm.mean(x.rendered_cycles), x.moment_nm.max,
      x.grasp_nm.min, x.grasp_nm.mean(x.rendered_cycles), x.grasp_nm.max, c.scaled_cycles,
      100.0 * scaled_share);
  spdlog::info(
      "summary: commanded motor tensions in [{:.2f}, {:.2f}] N (bounds [{:.2f}, {:.2f}] N), all "
      "18 in [{:.2f}, {:.2f}] N over {} distributed cycles; largest force step between cycles "
      "{:.3f} N",
      x.motor_min_n, x.motor_max_n, x.t_min_n, x.t_max_n, x.all_min_n, x.all_max_n,
      x.distributed_cycles, x.max_force_step_n);
}

/// Each force source: its line, its entry of the summary's "sources", its figures.
void summarise_sources(const HapticLoop& loop, const DdsIo* dds, nlohmann::json& js,
                       RunFigures& figures) {
  const SourceArbiter& sources = loop.sources();
  for (int i = 0; i < sources.count(); ++i) {
    const msg::SourceState& s = sources.state(i);
    const RttHistogram& rtt = sources.rtt(i);
    const SourceConfig& cfg = sources.config(i);
    spdlog::info(
        "summary: source '{}' (id {}): accepted {}, rejected {}, superseded in the loop {}, "
        "lost on the wire {}, deadline misses {}, writer restarts {}, samples of a second writer "
        "refused {}, weight {:.2f}; round trip n={} p50 {:.1f} us, p90 {:.1f} us, p99 {:.1f} us, "
        "max {:.1f} us",
        cfg.name, cfg.id, s.accepted, s.rejected, s.superseded, s.lost, s.deadline_missed,
        s.writer_restarts, s.competing, s.weight, rtt.count(), us(rtt.percentile(0.5)),
        us(rtt.percentile(0.9)), us(rtt.percentile(0.99)), us(rtt.max()));
    js["sources"].push_back({{"name", cfg.name},
                             {"id", cfg.id},
                             {"accepted", s.accepted},
                             {"rejected", s.rejected},
                             {"superseded", s.superseded},
                             {"lost_on_wire", s.lost},
                             {"deadline_misses", s.deadline_missed},
                             {"writer_restarts", s.writer_restarts},
                             {"competing", s.competing},
                             {"owner", dds ? dds->source_owner(i) : std::string()},
                             {"unauthorised", dds ? dds->unauthorised_samples(i) : 0},
                             {"dip_cycles", sources.dip_cycles(i)},
                             {"weight", s.weight},
                             {"rtt_count", rtt.count()},
                             {"rtt_us", percentiles_us(rtt)}});
    // Every sample that arrived was accepted, rejected or superseded by a newer one.
    figures.sources.push_back({cfg.name, s.accepted + s.rejected + s.superseded, s.lost});
  }
}

/// "1, 7, 9" (none: "").
std::string join_ids(const std::vector<std::uint32_t>& ids) {
  std::string out;
  for (const std::uint32_t id : ids) out += (out.empty() ? "" : ", ") + std::to_string(id);
  return out;
}

/// The DDS side's peers: the device id, other masters, unknown sources, refused writers.
void summarise_peers(const DdsIo& dds, nlohmann::json& js) {
  const std::vector<std::uint32_t> unknown = dds.unknown_source_ids();
  const std::string ids = join_ids(unknown);
  spdlog::info(
      "summary: device id {}; other masters on this device seen: {}; samples of unconfigured "
      "source ids: {} (ids: {})",
      dds.device_id(), dds.foreign_masters_seen(), dds.unknown_sources(),
      ids.empty() ? "none" : ids);
  js["device_id"] = dds.device_id();
  js["foreign_masters"] = dds.foreign_masters_seen();
  js["unknown_sources"] = {{"samples", dds.unknown_sources()}, {"ids", unknown}};
  js["refused_unknown_instances"] = dds.unknown_sources();
  nlohmann::json competing = nlohmann::json::array();
  for (const DdsIo::CompetingWriter& w : dds.competing_writers()) {
    competing.push_back({{"source_id", w.source_id}, {"writer", w.writer}});
    spdlog::info("summary: source id {}: second writer {} refused", w.source_id, w.writer);
  }
  js["competing_writers"] = competing;
  nlohmann::json unauthorised = nlohmann::json::array();
  for (const DdsIo::UnauthorisedWriter& w : dds.unauthorised_writers()) {
    unauthorised.push_back(
        {{"source_id", w.source_id}, {"writer", w.writer}, {"subject", w.subject}});
    spdlog::info("summary: source id {}: writer {} ('{}') refused: not its identity", w.source_id,
                 w.writer, w.subject);
  }
  js["unauthorised_writers"] = unauthorised;
}

/// Each topic's line and entry of the summary's "topics" (`traffic`, measured_cp first); the
/// streams' figures.
void summarise_topics(const std::vector<TopicCounters>& traffic, const SourceArbiter& sources,
                      nlohmann::json& js, RunFigures& figures) {
  for (const TopicCounters& tc : traffic) {
    if (tc.writer) {
      spdlog::info(
          "summary: topic {} (out): posted {}, sent {}, superseded before sending {}, write "
          "failures {}, deadline missed {}, matched readers {}",
          tc.topic, tc.posted, tc.sent, tc.superseded, tc.write_failures, tc.deadline_missed,
          tc.matched);
      js["topics"].push_back({{"topic", tc.topic},
                              {"direction", "out"},
                              {"posted", tc.posted},
                              {"sent", tc.sent},
                              {"superseded_before_sending", tc.superseded},
                              {"write_failures", tc.write_failures},
                              {"deadline_missed", tc.deadline_missed},
                              {"matched", tc.matched}});
    } else {
      spdlog::info(
          "summary: topic {} (in): received {}, lost on the wire {}, queue full {}, deadline "
          "missed {}, matched writers {}",
          tc.topic, tc.received, tc.lost_on_wire, tc.queue_full, tc.deadline_missed, tc.matched);
      js["topics"].push_back({{"topic", tc.topic},
                              {"direction", "in"},
                              {"received", tc.received},
                              {"lost_on_wire", tc.lost_on_wire},
                              {"queue_full", tc.queue_full},
                              {"deadline_missed", tc.deadline_missed},
                              {"matched", tc.matched}});
    }
  }
  if (!traffic.empty()) {
    const TopicCounters& pose_topic = traffic.front();
    figures.poses_posted = pose_topic.posted;
    figures.poses_superseded = pose_topic.superseded;
    figures.streams.push_back({pose_topic.topic, pose_topic.deadline_missed});
  }
  for (int i = 0; i < sources.count(); ++i) {
    figures.streams.push_back({"servo_cf[" + std::to_string(sources.config(i).id) + "] ('" +
                                   sources.config(i).name + "')",
                               sources.state(i).deadline_missed});
  }
}

/// The verdict against the configured budgets: the summary's "budgets" and "verdict", a line
/// per missed budget. True when every budget was met.
bool summarise_verdict(const RunBudgets& budgets, const RunFigures& figures, nlohmann::json& js) {
  const std::vector<BudgetCheck> checks = check_budgets(budgets, figures);
  nlohmann::json jchecks = nlohmann::json::array();
  nlohmann::json missed = nlohmann::json::array();
  for (const BudgetCheck& b : checks) {
    jchecks.push_back({{"budget", b.budget},
                       {"what", b.what},
                       {"value", b.value},
                       {"limit", b.limit},
                       {"ok", b.ok},
                       {"why", b.why}});
    if (!b.ok) missed.push_back(b.why);
  }
  const bool ok = missed.empty();
  js["budgets"] = budgets_json(budgets);
  js["verdict"] = {{"ok", ok}, {"missed", missed}, {"checks", jchecks}};
  if (ok) {
    spdlog::info("summary: verdict: every budget met ({} checks)", checks.size());
  } else {
    for (const auto& m : missed) spdlog::error("summary: budget missed: {}", m.get<std::string>());
    spdlog::error("summary: verdict: {} of {} budget checks missed (exit {})", missed.size(),
                  checks.size(), kExitBudgetMissed);
  }
  return ok;
}

/// What a user would have wanted to be told (also in the summary as "warnings").
nlohmann::json run_warnings(const HapticLoop& loop, const DdsIo* dds, const DdsContext& ctx,
                            const RunEnd& end) {
  nlohmann::json warnings = nlohmann::json::array();
  if (loop.extremes().enabled_cycles == 0) {
    warnings.push_back(
        "the run ended without ever being enabled: no force was rendered (--enable, "
        "enable_on_start, or `cdhd state enable --device-name NAME`)");
  }
  if (dds == nullptr) return warnings;
  if (const std::string ids = join_ids(dds->unknown_source_ids()); !ids.empty()) {
    warnings.push_back("force samples from source id(s) " + ids +
                       " not in the config's sources were ignored (give the source a "
                       "configured --source-id, or add it under sources:)");
  }
  for (const DdsIo::CompetingWriter& w : dds->competing_writers()) {
    warnings.push_back("a second writer (" + w.writer + ") wrote force source id " +
                       std::to_string(w.source_id) +
                       " beside its owner: refused, the source held then faded out meanwhile "
                       "(two processes configured with one --source-id?)");
  }
  for (const DdsIo::UnauthorisedWriter& w : dds->unauthorised_writers()) {
    warnings.push_back("writer " + w.writer + " of identity '" + w.subject +
                       "' wrote force source id " + std::to_string(w.source_id) +
                       ", which its identity may not write (sources[].identity): refused");
  }
  if (!end.ever_matched) {
    warnings.push_back("nothing matched during the run: no reader of " + ctx.device_name +
                       "/measured_cp, no writer of " + ctx.device_name + "/servo_cf; " +
                       nothing_matched_hint(ctx));
  }
  return warnings;
}

/// Prints the final summary (and writes it as JSON when `json_path` is set). Returns true
/// when every budget was met.
bool summarise(const HapticLoop& loop, const common::LoopThread& thread, const DdsIo* dds,
               const DdsContext& ctx, const RunBudgets& budgets, double rate_hz, double elapsed_s,
               const RunEnd& end, const std::string& json_path) {
  const std::vector<TopicCounters> traffic = dds ? dds->traffic() : std::vector<TopicCounters>{};
  nlohmann::json js = loop_json(loop, thread, traffic.empty() ? nullptr : &traffic.front(), ctx,
                                rate_hz, elapsed_s, end);
  log_loop_summary(loop, thread, rate_hz, elapsed_s, end,
                   js["rendered"]["scaled_share"].get<double>());
  const common::LoopThreadStats& t = thread.stats();
  RunFigures figures;
  figures.elapsed_s = elapsed_s;
  figures.cycles = t.cycles;
  figures.overruns = t.overruns;
  figures.jitter_p99_us = us(t.jitter.percentile(0.99));
  summarise_sources(loop, dds, js, figures);
  if (dds != nullptr) {
    summarise_peers(*dds, js);
    summarise_topics(traffic, loop.sources(), js, figures);
  }
  const bool ok = summarise_verdict(budgets, figures, js);
  const nlohmann::json warnings = run_warnings(loop, dds, ctx, end);
  for (const auto& w : warnings) spdlog::warn("summary: {}", w.get<std::string>());
  js["warnings"] = warnings;
  if (!json_path.empty()) {
    if (!common::write_summary_file(json_path, js)) {
      spdlog::error("cannot write the summary to {}", json_path);
    }
  }
  return ok;
}

/// SIGUSR1: the CAN device's bus log on or off (the file stays open; docs/can.md).
void toggle_bus_log(cdhd::device::Device& device) {
  auto* can = dynamic_cast<cdhd::device::CanDevice*>(&device);
  if (can == nullptr) {
    spdlog::warn("SIGUSR1: the {} device has no bus log (only the can backend)",
                 device.backend_name());
    return;
  }
  if (can->bus_log_path().empty()) {
    spdlog::warn("SIGUSR1: no CAN bus log file configured (device.can.bus_log)");
    return;
  }
  const bool on = !can->bus_log_enabled();
  can->set_bus_log_enabled(on);
  spdlog::info("SIGUSR1: CAN bus log {} ({}, {} frames written so far)", on ? "on" : "off",
               can->bus_log_path(), can->bus_log_written());
}

/// The command line: each value given overrides the config's.
struct MasterCli {
  std::string config_path = shipped_master_config();
  std::string device_backend;
  std::optional<double> rate;
  common::DdsCli dds;
  std::string device_name;
  std::string stream_qos;
  std::string geometry;
  std::optional<int> priority;
  std::optional<int> cpu;
  std::optional<int> dds_priority;
  bool enable = false;
  bool no_dds = false;
  int wait_sources = 0;
  std::optional<std::uint32_t> device_id;
  double wait_timeout_s = 10.0;
  const CLI::Option* profiles_file = nullptr;  // --profiles-file (given or not)
};

/// The device URI's check: its backend must be a registered one.
CLI::Validator device_uri() {
  return CLI::Validator(
      [](const std::string& uri) -> std::string {
        const std::string backend = uri.substr(0, uri.find(':'));
        for (const std::string& b : cdhd::device::registered_backends())
          if (b == backend) return "";
        return "unknown device backend '" + backend + "' (sim, can:...)";
      },
      "URI");
}

void add_master_options(common::App& start, MasterCli& o) {
  CLI::App& app = start.cli();
  app.add_option("--config", o.config_path, "master YAML config")
      ->check(CLI::ExistingFile)
      ->capture_default_str();
  app.add_option("--device", o.device_backend,
                 "device URI: sim (the simulated device), can:udp://HOST:PORT (CiA 402 drives "
                 "over CAN-over-UDP, e.g. cdhd-drive-sim), can:socketcan:can0")
      ->check(device_uri());
  app.add_option("--rate", o.rate, "loop rate [Hz] (config: loop.rate_hz)")
      ->check(common::finite_in(100.0, 4000.0));
  start.add_duration();
  // --profiles-file, --profile, --domain (config: dds.*; CDHD_PROFILE, CDHD_DOMAIN)
  common::add_dds_options(start, o.dds);
  o.profiles_file = app.get_option("--profiles-file");
  app.add_option("--device-name", o.device_name, "topic prefix (config: dds.device_name)");
  app.add_option("--device-id", o.device_id,
                 "device id on every published sample (config: dds.device_id; default: "
                 "derived from the device name)")
      ->check(CLI::Range(1u, 4294967295u));
  app.add_option("--geometry", o.geometry,
                 "device geometry YAML or shipped config name (config: device.geometry)");
  app.add_flag("--enable", o.enable, "enable force rendering on start (config: enable_on_start)");
  CLI::Option* priority_option =
      app.add_option("--priority", o.priority,
                     "SCHED_FIFO priority of the loop thread, 0: none (config: realtime.priority)")
          ->check(CLI::Range(0, 99));
  start.add_deprecated("--rt-priority", "--priority", o.priority)->excludes(priority_option);
  app.add_option("--cpu", o.cpu,
                 "pin the loop thread to this CPU, -1: no pinning (config: "
                 "realtime.cpu)")
      ->check(CLI::Range(-1, 1023));
  common::add_dds_priority(start, o.dds_priority);
  app.add_option("--wait-sources", o.wait_sources,
                 "before enabling, wait until this many force sources delivered a valid sample")
      ->check(CLI::Range(0, kMaxSources));
  app.add_option("--wait-timeout", o.wait_timeout_s, "give up waiting for sources after [s]")
      ->check(common::finite_in(0.001, 3600.0))
      ->capture_default_str();
  app.add_flag("--no-dds", o.no_dds, "run the loop without DDS (loop timing only)");
  common::add_stream_qos(start, o.stream_qos);  // config: dds.stream_qos
  start.add_summary_file("also write the final summary as JSON here");
  app.footer(
      "\ncdhd-master's exit codes (the table below): 1 also when the run ended in FAULT, or "
      "--enable / enable_on_start was given and the device never enabled; 3 --wait-sources: the "
      "sources did not match or deliver within --wait-timeout; 4 a budget (config budgets:) was "
      "missed, each named in the summary; 5 another master wrote this device's topics during "
      "the run (docs/master.md).\n"
      "\nConfig keys (--config, deploy/master/master.yaml; docs/config.md):\n\n" +
      master_config_keys() + "\nThe sim backend's section:\n\n" + cdhd::device::sim_config_keys() +
      "\nThe can backend's section (docs/can.md):\n\n" + cdhd::device::can_config_keys());
}

/// The config file with the command line's overrides, checked again as a whole.
MasterConfig master_config(const MasterCli& o) {
  MasterConfig cfg = load_master_config(o.config_path);
  if (!o.device_backend.empty()) cfg.device_backend = o.device_backend;
  if (o.rate) cfg.loop.rate_hz = *o.rate;
  if (!o.device_name.empty()) cfg.dds.device_name = o.device_name;
  if (o.device_id) cfg.dds.device_id = *o.device_id;
  if (!o.stream_qos.empty()) cfg.dds.stream_qos = o.stream_qos;
  if (!o.geometry.empty()) cfg.geometry = o.geometry;
  if (o.priority) cfg.realtime.priority = *o.priority;
  if (o.cpu) cfg.realtime.cpu = *o.cpu;
  if (o.dds_priority) cfg.realtime.dds_priority = *o.dds_priority;
  cfg.enable_on_start = cfg.enable_on_start || o.enable;
  validate(cfg);  // the relations again, after the command-line overrides
  return cfg;
}

/// The loop's CPU to itself: DDS and the rest of the process stay on the other CPUs.
void isolate_loop_cpu(const common::RealtimeOptions& realtime) {
  if (realtime.cpu < 0 || !realtime.isolate_cpu) return;
  if (common::keep_off_cpu(realtime.cpu)) {
    spdlog::info("cdhd-master: loop thread on CPU {}, every other thread off it", realtime.cpu);
  } else {
    spdlog::warn("cdhd-master: cannot keep other threads off CPU {} (too few CPUs or refused)",
                 realtime.cpu);
  }
}

/// The loop's I/O: the DDS edge (participant and DdsIo) or, with --no-dds, a local one.
struct MasterIo {
  std::unique_ptr<common::Participant> participant;
  std::unique_ptr<DdsIo> dds;
  std::unique_ptr<LocalIo> local;
  LoopIo* io = nullptr;
  DdsContext ctx;

  /// Destroyed in this order: the DDS side before its participant.
  void reset() {
    dds.reset();
    participant.reset();
  }
};

/// DDS first, before the loop thread: Fast DDS's threads and the publisher threads inherit
/// this thread's scheduling, SCHED_FIFO realtime.dds_priority for the creation (below the
/// loop's priority: the loop preempts them, and no normal-priority Fast DDS thread holds a
/// mutex a real-time one waits for).
MasterIo open_io(const MasterConfig& cfg, MasterCli& o) {
  MasterIo m;
  m.ctx.device_name = cfg.dds.device_name;
  m.ctx.stream_qos = cfg.dds.stream_qos;
  if (o.no_dds) {
    m.local = std::make_unique<LocalIo>();
    m.io = m.local.get();
    m.ctx.profile = o.dds.profile;
    return m;
  }
  // The config's dds.profiles_file / dds.participant_profile, unless given on the command line.
  if (o.profiles_file->count() == 0 && !cfg.dds.profiles_file.empty()) {
    o.dds.profiles_file = cfg.dds.profiles_file;
  }
  if (!o.dds.profile_chosen && !cfg.dds.participant_profile.empty()) {
    o.dds.profile = cfg.dds.participant_profile;
  }
  common::ScopedFifo dds_fifo(cfg.realtime.dds_priority);
  m.participant =
      std::make_unique<common::Participant>(common::participant_options(o.dds, "cdhd-master"));
  m.dds = std::make_unique<DdsIo>(*m.participant, cfg.dds.device_name, cfg.loop,
                                  effective_device_id(cfg.dds), cfg.dds.stream_qos == "light");
  m.ctx.dds_scheduling = dds_fifo.release();
  if (m.ctx.dds_scheduling.priority > 0 && !m.ctx.dds_scheduling.granted) {
    spdlog::warn("cdhd-master: {} (grant CAP_SYS_NICE or an rtprio limit)",
                 common::describe_dds_scheduling(m.ctx.dds_scheduling));
  } else {
    spdlog::info("cdhd-master: {}", common::describe_dds_scheduling(m.ctx.dds_scheduling));
  }
  m.io = m.dds.get();
  m.ctx.domain = static_cast<int>(m.participant->domain_id());
  m.ctx.profile = o.dds.profile;
  spdlog::info("cdhd-master: DDS domain {}, profile {}, topics {}/*, device id {}",
               m.participant->domain_id(), o.dds.profile, cfg.dds.device_name, m.dds->device_id());
  return m;
}

/// The main thread's watch over the DDS side while the loop runs, once per wake-up: samples
/// of unknown source ids (once a second), nothing matched after kMatchHint (once), another
/// master on the device (on each change).
class PeerWatch {
 public:
  PeerWatch(const DdsIo& dds, const MasterConfig& cfg, const DdsContext& ctx)
      : dds_(dds), cfg_(cfg), ctx_(ctx) {}

  void check(std::chrono::steady_clock::time_point started, RunEnd& end) {
    const auto now = std::chrono::steady_clock::now();
    const std::uint64_t unknown = dds_.unknown_sources();
    if (unknown > unknown_logged_ && now - unknown_logged_at_ >= std::chrono::seconds(1)) {
      spdlog::warn(
          "servo_cf: {} sample(s) of source id {} (not configured) ignored; {} so far from "
          "unknown ids",
          unknown - unknown_logged_, dds_.last_unknown_source(), unknown);
      unknown_logged_ = unknown;
      unknown_logged_at_ = now;
    }
    const std::int32_t pose_readers = dds_.pose_readers();
    const std::int32_t force_writers = dds_.force_writers();
    end.ever_matched = end.ever_matched || pose_readers > 0 || force_writers > 0;
    if (!match_hint_given_ && now - started >= kMatchHint) {
      match_hint_given_ = true;
      const std::string& dev = cfg_.dds.device_name;
      if (!end.ever_matched) {
        spdlog::warn(
            "nothing matched within {} s: no reader of {}/measured_cp and no writer of "
            "{}/servo_cf; {}",
            kMatchHint.count(), dev, dev, nothing_matched_hint(ctx_));
      } else if (force_writers == 0 && !cfg_.loop.sources.empty()) {
        spdlog::warn(
            "no force source matched within {} s: {} reader(s) of {}/measured_cp but no "
            "writer of {}/servo_cf; {}",
            kMatchHint.count(), pose_readers, dev, dev, nothing_matched_hint(ctx_));
      }
    }
    const int foreign = dds_.foreign_masters();
    if (foreign != foreign_logged_) {
      if (foreign > 0) {
        spdlog::error(
            "another master on this device: {} other participant(s) write {}/status; "
            "forces must not be rendered",
            foreign, cfg_.dds.device_name);
      } else {
        spdlog::info("no other master on this device any more");
      }
      foreign_logged_ = foreign;
    }
  }

 private:
  const DdsIo& dds_;
  const MasterConfig& cfg_;
  const DdsContext& ctx_;
  bool match_hint_given_ = false;
  std::uint64_t unknown_logged_ = 0;
  std::chrono::steady_clock::time_point unknown_logged_at_ =
      std::chrono::steady_clock::now() - std::chrono::seconds(1);
  int foreign_logged_ = 0;
};

/// Runs the loop thread until --duration, SIGINT / SIGTERM or the loop's own end, draining
/// its events and watching the DDS side; SIGUSR1 toggles the CAN bus log. Stops the thread.
RunEnd supervise(HapticLoop& loop, common::LoopThread& thread, cdhd::device::Device& device,
                 const MasterIo& m, const MasterConfig& cfg, double duration_s,
                 const sigset_t& signals, std::chrono::steady_clock::time_point started) {
  int sig = 0;
  RunEnd end;
  bool duration_reached = false;
  const auto run_for = std::chrono::duration<double>(duration_s);
  std::optional<PeerWatch> peers;
  if (m.dds) peers.emplace(*m.dds, cfg, m.ctx);
  // This process's own freeze (SIGSTOP, a debugger, a starved VM) near or beyond the lease:
  // the peers dropped this master. The remote nodes re-join as new participants after such
  // a freeze (remote/node_app.hpp); the master does not (its loop owns the device and the
  // DDS side it posts to: docs/dds.md, "A freeze beyond the lease"), so it says so.
  common::FreezeWatch freeze_watch(
      m.participant ? common::FreezeWatch::threshold_for_lease(m.participant->lease())
                    : std::chrono::nanoseconds::max());
  while (!thread.finished()) {
    freeze_watch.mark();  // the wait only: the work below may block in DDS calls
    sig = common::wait_termination_signal(signals, std::chrono::milliseconds(50));
    if (duration_s > 0.0 && std::chrono::steady_clock::now() - started >= run_for) {
      duration_reached = true;
      break;
    }
    if (const std::chrono::nanoseconds gap = freeze_watch.check(); gap.count() > 0) {
      spdlog::warn(
          "cdhd-master: frozen for {:.1f} s, near or beyond the participant lease {:.1f} s: "
          "the peers dropped this master and Fast DDS 2.9.1 may not re-match it (docs/dds.md, "
          "\"A freeze beyond the lease\"); restart cdhd-master if a source does not come back",
          std::chrono::duration<double>(gap).count(),
          std::chrono::duration<double>(m.participant->lease()).count());
    }
    drain_events(loop);
    if (peers) peers->check(started, end);
    if (sig == SIGUSR1) {
      toggle_bus_log(device);
      continue;
    }
    if (sig != 0) {
      spdlog::info("cdhd-master: {} received, shutting down", sig == SIGINT ? "SIGINT" : "SIGTERM");
      break;
    }
  }
  thread.request_stop();
  thread.join();
  end.ended_by = sig == SIGINT      ? "SIGINT"
                 : sig == SIGTERM   ? "SIGTERM"
                 : duration_reached ? "duration elapsed"
                                    : "loop stopped";
  return end;
}

/// The run's exit code (run_exit_code), with the line saying why it is not 0 or 4.
int logged_exit_code(const RunOutcome& outcome, const MasterConfig& cfg) {
  const int rc = run_exit_code(outcome);
  if (outcome.refused_by_peer) {
    spdlog::error("cdhd-master: exit {}: another master wrote {}/status during the run", rc,
                  cfg.dds.device_name);
  } else if (outcome.ended_in_fault) {
    spdlog::error("cdhd-master: exit {}: the run ended in FAULT", rc);
  } else if (outcome.enable_asked && !outcome.ever_enabled) {
    spdlog::error(
        "cdhd-master: exit {}: asked to enable (--enable, enable_on_start), never "
        "enabled",
        rc);
  }
  return rc;
}

/// The whole run after the parse: config, device, DDS, the wait for sources, the loop, the
/// summary; the exit code.
int run_master(MasterCli& o, const common::App& start, const sigset_t& signals) {
  const MasterConfig cfg = master_config(o);
  const cdhd::device::Geometry g = load_master_geometry(cfg);
  std::unique_ptr<cdhd::device::Device> device = make_device(cfg, g);
  spdlog::info("cdhd-master: device '{}' ({} backend), geometry '{}', {} Hz, {} force source(s)",
               cfg.dds.device_name, device->backend_name(), g.spec().name, cfg.loop.rate_hz,
               cfg.loop.sources.size());
  isolate_loop_cpu(cfg.realtime);
  MasterIo m = open_io(cfg, o);
  const auto wait_timeout = std::chrono::milliseconds(std::llround(o.wait_timeout_s * 1000.0));
  const auto wait_start = std::chrono::steady_clock::now();
  if (m.dds && o.wait_sources > 0) {
    // Discovery first, before the loop runs; valid samples once it publishes poses.
    if (!m.dds->wait_for_matched_sources(o.wait_sources, wait_timeout)) {
      spdlog::error(
          "cdhd-master: {} force source(s) not matched within {} s ({} writer(s) of "
          "{}/servo_cf, {} reader(s) of {}/measured_cp matched); {}",
          o.wait_sources, o.wait_timeout_s, m.dds->force_writers(), cfg.dds.device_name,
          m.dds->pose_readers(), cfg.dds.device_name, nothing_matched_hint(m.ctx));
      return common::code(common::Exit::kPeerTimeout);
    }
  }

  auto loop = std::make_unique<HapticLoop>(cfg.loop, *device, *m.io);
  const auto push_enable = [&] {
    msg::OperatingStateCommand c;
    c.command = msg::OperatingCommandKind::kEnable;
    (void)loop->commands().push(c);
  };
  const bool wait_delivery = m.dds && o.wait_sources > 0;
  if (cfg.enable_on_start && !wait_delivery) push_enable();
  // --duration is wall time (the main thread stops the loop), not a count of cycles: a
  // loaded machine skips periods, and the run must still end on time.
  common::LoopThread thread(*loop, cfg.loop.rate_hz, cfg.realtime);
  const auto started = std::chrono::steady_clock::now();
  thread.start();
  if (const std::string refused = common::describe_refusals(cfg.realtime, thread.realtime());
      !refused.empty()) {
    spdlog::warn("loop thread: {} (grant CAP_SYS_NICE, an rtprio and a memlock limit)", refused);
  }
  if (wait_delivery) {
    const auto left = std::max(std::chrono::milliseconds(1),
                               std::chrono::duration_cast<std::chrono::milliseconds>(
                                   wait_start + wait_timeout - std::chrono::steady_clock::now()));
    if (!m.dds->wait_for_sources(o.wait_sources, left)) {
      spdlog::error(
          "cdhd-master: {} force source(s) did not deliver a valid sample within {} s "
          "(delivering: {}; samples of unconfigured source ids: {}: the sources' --source-id "
          "must be one of the config's sources)",
          o.wait_sources, o.wait_timeout_s, m.dds->delivering_sources(), m.dds->unknown_sources());
      thread.request_stop();
      thread.join();
      return common::code(common::Exit::kPeerTimeout);
    }
    spdlog::info("cdhd-master: {} force source(s) delivering", o.wait_sources);
    if (cfg.enable_on_start) push_enable();
  }

  const RunEnd end =
      supervise(*loop, thread, *device, m, cfg, start.duration_s(), signals, started);
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  drain_events(*loop);
  RunOutcome outcome;
  outcome.budgets_met = summarise(*loop, thread, m.dds.get(), m.ctx, cfg.budgets, cfg.loop.rate_hz,
                                  elapsed, end, start.summary_file());
  outcome.refused_by_peer = m.dds && m.dds->foreign_masters_seen() > 0;
  outcome.ended_in_fault = loop->state() == msg::OperatingStateKind::kFault;
  outcome.enable_asked = cfg.enable_on_start;
  outcome.ever_enabled = loop->extremes().enabled_cycles > 0;
  const int rc = logged_exit_code(outcome, cfg);
  loop.reset();
  m.reset();
  return rc;
}

}  // namespace

int main(int argc, char** argv) {
  sigset_t signals = common::block_termination_signals();
  // SIGUSR1 toggles the CAN bus log (docs/can.md); taken by main like the termination signals.
  sigaddset(&signals, SIGUSR1);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  common::App start("cdhd-master", "cdhd-master: the haptic process of the 7-DOF cable device");
  MasterCli o;
  add_master_options(start, o);
  if (const int rc = start.parse(argc, argv); rc >= 0) return rc;
  return start.run([&] { return run_master(o, start, signals); });
}
