#pragma once
// The remote nodes' start-up (cdhd-echo, cdhd-mapper, cdhd-robot-sim, cdhd-virtual-env,
// cdhd-monitor) on top of the one start-up layer common::App (common/app.hpp: the option
// vocabulary, the exit codes, "did you mean", deprecated spellings, the summary writer): the
// DDS options with CDHD_DOMAIN / CDHD_PROFILE, the termination signals blocked before any
// thread exists, the loop thread's refused real-time settings named, the run until SIGINT /
// SIGTERM or --duration. Each main keeps its own options, its own state-change lines and its
// own summary keys. run_rejoining: the node re-joins the DDS domain as a new participant after
// a freeze near or beyond its participant lease (common/freeze_watch.hpp; docs/dds.md, "A
// freeze beyond the lease").
// Header-only over CLI11 (the includer links CLI11 and nlohmann_json).
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cdhd/common/app.hpp>
#include <cdhd/common/cli_checks.hpp>
#include <cdhd/common/config_file.hpp>
#include <cdhd/common/dds_cli.hpp>
#include <cdhd/common/freeze_watch.hpp>
#include <cdhd/common/histogram_json.hpp>
#include <cdhd/common/loop_thread.hpp>
#include <cdhd/common/realtime.hpp>
#include <cdhd/common/signals.hpp>
#include <cdhd/common/summary_file.hpp>
#include <cdhd/common/version.hpp>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <exception>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>

namespace cdhd::remote {

using common::ns_to_us;        // cdhd/common/histogram_json.hpp
using common::percentiles_us;  // the one summary form of a duration histogram

/// One participant's life for a node that is its own CyclicTask run by a LoopThread (the
/// mapper, the robot simulator): re-created as a whole after a freeze beyond the lease
/// (NodeApp::run_rejoining). `extra` goes to the node's constructor after the config.
template <typename Node>
struct LoopSession {
  common::Participant participant;
  Node node;
  common::LoopThread thread;
  template <typename Config, typename... Extra>
  LoopSession(const common::ParticipantOptions& o, const Config& c, Extra&&... extra)
      : participant(o),
        node(participant, c, std::forward<Extra>(extra)...),
        thread(node, c.rate_hz, c.realtime) {}
  void start() { thread.start(); }
  void stop() {
    thread.request_stop();
    thread.join();
  }
};

/// The command-line overrides of a loop node's config (cdhd-mapper, cdhd-robot-sim):
/// --stream-qos, --priority, --cpu, --dds-priority (NodeApp::add_loop_overrides).
struct LoopOverrides {
  std::string stream_qos;
  std::optional<int> priority, cpu, dds_priority;

  /// The given ones onto `cfg` (light_qos, realtime.*), then `cfg` checked as a whole
  /// (Config::validate, the real-time options); a ConfigError names the field.
  template <class Config>
  void apply(Config& cfg) const {
    if (!stream_qos.empty()) cfg.light_qos = common::is_light_stream_qos(stream_qos);
    if (priority) cfg.realtime.priority = *priority;
    if (cpu) cfg.realtime.cpu = *cpu;
    if (dds_priority) cfg.realtime.dds_priority = *dds_priority;
    cfg.validate();
    common::validate_realtime_options(cfg.realtime);
  }
};

/// The remote nodes' start-up (common::App) with their run loop: the DDS options with the
/// environment's defaults, the signals blocked before any thread exists, the run until a
/// signal or --duration, the re-joins after a freeze.
class NodeApp : public common::App {
 public:
  /// Blocks SIGINT / SIGTERM for every thread created afterwards: construct it first in
  /// main, before any thread (DDS participant, loop thread) exists.
  NodeApp(std::string name, std::string description)
      : common::App(std::move(name), std::move(description)),
        signals_(common::block_termination_signals()) {}

  /// The shared DDS options (--profiles-file, --profile, --domain, ...; CDHD_DOMAIN,
  /// CDHD_PROFILE).
  void add_standard_options(common::DdsCli& dds) { common::add_dds_options(*this, dds); }

  /// --config FILE: "<what> YAML (shipped defaults: deploy/remote/<shipped>; ...)".
  void add_config_option(std::string& path, std::string_view what, std::string_view shipped) {
    cli()
        .add_option("--config", path,
                    std::string(what) + " YAML (shipped defaults: deploy/remote/" +
                        std::string(shipped) + "; without it the built-in defaults)")
        ->check(CLI::ExistingFile);
  }

  /// --priority N (the loop thread's SCHED_FIFO, 0: normal scheduling) and --cpu C (-1: no
  /// pinning), with the deprecated --rt-priority. T: int or std::optional<int>.
  template <typename T>
  void add_loop_options(T& priority, T& cpu) {
    CLI::Option* p = cli()
                         .add_option("--priority", priority,
                                     "SCHED_FIFO priority of the loop thread, 0: normal "
                                     "scheduling (config: realtime.priority)")
                         ->check(CLI::Range(0, 99));
    add_deprecated("--rt-priority", "--priority", priority)->excludes(p);
    cli()
        .add_option("--cpu", cpu,
                    "pin the loop thread to this CPU, -1: no pinning (config: "
                    "realtime.cpu)")
        ->check(CLI::Range(-1, 1023));
  }

  /// --stream-qos, --priority / --cpu (add_loop_options) and --dds-priority into `o`.
  void add_loop_overrides(LoopOverrides& o) {
    common::add_stream_qos(*this, o.stream_qos);
    add_loop_options(o.priority, o.cpu);
    common::add_dds_priority(*this, o.dds_priority);
  }

  /// "<name>: DDS threads SCHED_FIFO N" (info), or the refusal (a warning: not fatal); a
  /// warning too when granted above a loop thread at normal scheduling (`loop_priority` 0).
  void log_dds_scheduling(const common::FifoReport& r, int loop_priority) const {
    if (r.priority > 0 && !r.granted) {
      spdlog::warn("{}: {} (grant CAP_SYS_NICE or an rtprio limit)", name(),
                   common::describe_dds_scheduling(r));
    } else if (r.granted && loop_priority <= 0) {
      spdlog::warn(
          "{}: {} above the loop thread's normal scheduling: on a loaded machine the loop "
          "may starve behind them (give the loop a priority above, docs/system.md)",
          name(), common::describe_dds_scheduling(r));
    } else {
      spdlog::info("{}: {}", name(), common::describe_dds_scheduling(r));
    }
  }

  /// A session (participant, node, loop thread object) made while the calling thread is
  /// SCHED_FIFO `dds_priority` (common::ScopedFifo), so that every Fast DDS and publisher
  /// thread it creates inherits it; what was granted goes to `report`.
  template <typename Session, typename... Args>
  static std::unique_ptr<Session> make_with_dds_priority(int dds_priority,
                                                         common::FifoReport& report,
                                                         Args&&... args) {
    common::ScopedFifo fifo(dds_priority);
    auto session = std::make_unique<Session>(std::forward<Args>(args)...);
    report = fifo.release();
    return session;
  }

  /// The summaries' `dds_scheduling`: {priority, fifo, error}.
  static nlohmann::json dds_scheduling_json(const common::FifoReport& r) {
    return {{"priority", r.priority},
            {"fifo", r.granted},
            {"error", r.error != 0 ? std::string(std::strerror(r.error)) : std::string()}};
  }

  /// `summary` with the run's last keys (rejoins, dds_scheduling) to --summary-file.
  void write_node_summary(nlohmann::json summary, const common::FifoReport& dds_scheduling) const {
    summary["rejoins"] = rejoins();
    summary["dds_scheduling"] = dds_scheduling_json(dds_scheduling);
    write_summary(summary);
  }

  /// The node's config from `path` (Config::load), or the built-in defaults without one.
  template <class Config>
  static Config load_config(const std::string& path) {
    return path.empty() ? Config{} : Config::load(path);
  }

  /// Warns "<name>: <what><refusals>" when the loop thread did not get the real-time
  /// settings it asked for.
  void warn_refusals(const common::RealtimeOptions& asked, const common::RealtimeReport& got,
                     std::string_view what) const {
    if (const std::string refused = common::describe_refusals(asked, got); !refused.empty()) {
      spdlog::warn("{}: {}{}", name(), what, refused);
    }
  }

  /// Runs until SIGINT / SIGTERM or --duration, in 100 ms steps, calling `step()` after each
  /// (the node's state-change lines). The clock starts here unless start_clock() started it.
  template <typename Step>
  void wait(Step&& step) {
    if (!started_) start_clock();
    const double limit_s = duration_s();
    while (signal_ == 0) {
      watch_.mark();  // run_rejoining's freeze watch measures the wait only
      signal_ = common::wait_termination_signal(signals_, std::chrono::milliseconds(100));
      step();
      if (limit_s > 0.0 &&
          std::chrono::steady_clock::now() - start_ >= std::chrono::duration<double>(limit_s)) {
        break;
      }
    }
    stop_clock();
  }

  /// The node's run with re-joins: like wait(step), but the main thread also watches its own
  /// process for freezes (common::FreezeWatch, armed from the participant's lease). A freeze
  /// near or beyond the lease (peers have dropped this participant, and Fast DDS 2.9.1 may
  /// never re-match it: docs/dds.md) re-creates the whole DDS side: `session->stop()`, the
  /// session destroyed (its readers, writers and participant), `session = make()`, then
  /// `session->start()`; one warning line, counted in rejoins(). The new participant is a new
  /// GUID, matched by the peers at once as after a restart, and the new node starts as a
  /// restarted one does (holding until poses arrive, then fading in).
  /// Session: a member `participant` (common::Participant), start() and stop(); `session` is
  /// made and started by the caller (its start-up lines and refusals are the first one's);
  /// stopped (not destroyed) at the end, for the summary. The clock starts here unless
  /// start_clock() started it; the ending line ("<name>: signal received") is logged.
  template <class Session, typename Make, typename Step>
  void run_rejoining(std::unique_ptr<Session>& session, Make&& make, Step&& step) {
    const std::chrono::nanoseconds lease = session->participant.lease();
    watch_.arm(common::FreezeWatch::threshold_for_lease(lease));
    wait([&] {
      if (const std::chrono::nanoseconds gap = watch_.check(); gap.count() > 0) {
        const std::int64_t t0 = common::monotonic_ns();
        session->stop();
        session.reset();
        session = make();
        session->start();
        ++rejoins_;
        spdlog::warn(
            "{}: frozen for {:.1f} s, {} the participant lease {:.1f} s: re-joined the domain as "
            "a new participant ({:.0f} ms; re-join {})",
            name(), std::chrono::duration<double>(gap).count(),
            gap >= lease ? "beyond" : "close to", std::chrono::duration<double>(lease).count(),
            1e-6 * static_cast<double>(common::monotonic_ns() - t0), rejoins_);
      }
      step();
    });
    session->stop();
    stop_clock();
    spdlog::info("{}: {}", name(), ending_text());
  }

  /// A loop node's run (cdhd-mapper, cdhd-robot-sim; Session: a LoopSession): each session
  /// made by `make_session()` while this thread is SCHED_FIFO realtime.dds_priority (the
  /// DDS side's threads inherit it, a re-join's too; what was granted goes to
  /// `dds_scheduling`, logged once), `started(session)` (the node's start-up line), the loop
  /// thread started after (its refused settings named), then run_rejoining with
  /// `step(session)`. Returns the last session, stopped, for the summary.
  template <class Session, class Config, typename Make, typename Started, typename Step>
  std::unique_ptr<Session> run_loop_node(const Config& cfg, common::FifoReport& dds_scheduling,
                                         Make&& make_session, Started&& started, Step&& step) {
    const auto make = [&] {
      common::ScopedFifo fifo(cfg.realtime.dds_priority);
      std::unique_ptr<Session> session = make_session();
      dds_scheduling = fifo.release();
      return session;
    };
    std::unique_ptr<Session> session = make();
    log_dds_scheduling(dds_scheduling, cfg.realtime.priority);
    started(*session);
    start_clock();
    session->start();
    warn_refusals(cfg.realtime, session->thread.realtime(), "loop thread: ");
    run_rejoining(session, make, [&] { step(*session); });
    return session;
  }

  /// Times run_rejoining() re-created the node's participant after a freeze.
  [[nodiscard]] std::uint64_t rejoins() const noexcept { return rejoins_; }

  void start_clock() noexcept {
    start_ = std::chrono::steady_clock::now();
    started_ = true;
  }

  /// Ends the run's time (wait() does; call it again after stopping the node to count that).
  void stop_clock() noexcept {
    elapsed_s_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }

  /// Seconds from the clock's start to the last stop_clock().
  [[nodiscard]] double elapsed_s() const noexcept { return elapsed_s_; }
  /// The signal that ended the run, 0 when the duration did.
  [[nodiscard]] int signal() const noexcept { return signal_; }
  /// "signal received" or "duration reached".
  [[nodiscard]] const char* ending_text() const noexcept {
    return signal_ != 0 ? "signal received" : "duration reached";
  }
  /// "signal" or "duration" (the summaries' `ending`).
  [[nodiscard]] const char* ending() const noexcept { return signal_ != 0 ? "signal" : "duration"; }

 private:
  sigset_t signals_;
  std::chrono::steady_clock::time_point start_{};
  bool started_ = false;
  int signal_ = 0;
  double elapsed_s_ = 0.0;
  common::FreezeWatch watch_;
  std::uint64_t rejoins_ = 0;
};

}  // namespace cdhd::remote
