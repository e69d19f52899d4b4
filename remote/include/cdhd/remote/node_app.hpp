#pragma once
// The skeleton the remote nodes' mains share (cdhd-mapper, cdhd-robot-sim, cdhd-virtual-env):
// the termination signals blocked before any thread exists, --duration and --summary-file,
// the loop thread started and its refused real-time settings named, the run until SIGINT /
// SIGTERM or the duration, the summary file (common/summary_file.hpp) and the error exit.
// Each main keeps its own options, its own state-change lines and its own summary keys.
// run_rejoining: the node re-joins the DDS domain as a new participant after a freeze near or
// beyond its participant lease (common/freeze_watch.hpp; docs/dds.md, "A freeze beyond the
// lease"), cdhd-echo included.
// Header-only over CLI11 (the includer links CLI11 and nlohmann_json).
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cdhd/common/cli_checks.hpp>
#include <cdhd/common/dds_cli.hpp>
#include <cdhd/common/freeze_watch.hpp>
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

/// A duration of a histogram (ns) in µs.
inline double ns_to_us(std::int64_t ns) {
  return 1e-3 * static_cast<double>(ns);
}

/// A latency histogram (ns) as the nodes' summaries carry it: {p50, p99, max} in µs, count.
template <typename Histogram>
nlohmann::json percentiles_us(const Histogram& h) {
  return {{"p50", ns_to_us(h.percentile(0.5))},
          {"p99", ns_to_us(h.percentile(0.99))},
          {"max", ns_to_us(h.max())},
          {"count", h.count()}};
}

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

class NodeApp {
 public:
  /// What a summary file that cannot be written does: an error line and exit 0 (kLog), or
  /// an exception, hence "<name>: error: ..." and exit 1 (kFail).
  enum class OnWriteError { kLog, kFail };

  /// Blocks SIGINT / SIGTERM for every thread created afterwards: construct it first in
  /// main, before any thread (DDS participant, loop thread) exists.
  explicit NodeApp(std::string name)
      : name_(std::move(name)), signals_(common::block_termination_signals()) {}

  [[nodiscard]] const std::string& name() const noexcept { return name_; }
  [[nodiscard]] double duration_s() const noexcept { return duration_s_; }
  [[nodiscard]] const std::string& summary_file() const noexcept { return summary_file_; }

  /// --version and the shared DDS options (--profiles-file, --profile, --domain, ...).
  void add_standard_options(CLI::App& app, common::DdsCli& dds) const {
    common::add_version_flag(app, name_);
    common::add_dds_options(app, dds);
  }

  /// --config FILE: "<what> YAML (shipped defaults: deploy/remote/<shipped>; ...)".
  static void add_config_option(CLI::App& app, std::string& path, std::string_view what,
                                std::string_view shipped) {
    app.add_option("--config", path,
                   std::string(what) + " YAML (shipped defaults: deploy/remote/" +
                       std::string(shipped) + "; without it the built-in defaults)")
        ->check(CLI::ExistingFile);
  }

  /// --light-qos: the cdhd.stream.light profiles on every 1 kHz stream.
  static void add_light_qos_flag(CLI::App& app, bool& light_qos) {
    app.add_flag("--light-qos", light_qos,
                 "1 kHz streams without DDS deadline/liveliness (cdhd.stream.light profiles; "
                 "every peer must use them)");
  }

  /// --dds-priority N: SCHED_FIFO of the node's DDS threads (overrides realtime.dds_priority).
  static void add_dds_priority_option(CLI::App& app, std::optional<int>& dds_priority) {
    app.add_option("--dds-priority", dds_priority,
                   "SCHED_FIFO priority of every DDS thread (Fast DDS's, the publisher threads), "
                   "below the loop's when that is SCHED_FIFO; 0: normal scheduling (config: "
                   "realtime.dds_priority)")
        ->check(CLI::Range(0, 98));
  }

  /// "<name>: DDS threads SCHED_FIFO N" (info), or the refusal (a warning: not fatal); a
  /// warning too when granted above a loop thread at normal scheduling (`loop_priority` 0).
  void log_dds_scheduling(const common::FifoReport& r, int loop_priority) const {
    if (r.priority > 0 && !r.granted) {
      spdlog::warn("{}: {} (grant CAP_SYS_NICE or an rtprio limit)", name_,
                   common::describe_dds_scheduling(r));
    } else if (r.granted && loop_priority <= 0) {
      spdlog::warn(
          "{}: {} above the loop thread's normal scheduling: on a loaded machine the loop "
          "may starve behind them (give the loop a priority above, docs/system.md)",
          name_, common::describe_dds_scheduling(r));
    } else {
      spdlog::info("{}: {}", name_, common::describe_dds_scheduling(r));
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

  /// The node's config from `path` (Config::load), or the built-in defaults without one.
  template <class Config>
  static Config load_config(const std::string& path) {
    return path.empty() ? Config{} : Config::load(path);
  }

  /// --duration (s; 0: until a signal) and --summary-file.
  void add_run_options(CLI::App& app,
                       const CLI::Validator& duration_check = common::finite_in(0.0, 1e9)) {
    app.add_option("--duration", duration_s_, "stop after this many seconds (0: until a signal)")
        ->check(duration_check);
    app.add_option("--summary-file", summary_file_, "write the final summary as JSON here");
  }

  /// Warns "<name>: <what><refusals>" when the loop thread did not get the real-time
  /// settings it asked for.
  void warn_refusals(const common::RealtimeOptions& asked, const common::RealtimeReport& got,
                     std::string_view what) const {
    if (const std::string refused = common::describe_refusals(asked, got); !refused.empty()) {
      spdlog::warn("{}: {}{}", name_, what, refused);
    }
  }

  /// Runs until SIGINT / SIGTERM or --duration, in 100 ms steps, calling `step()` after each
  /// (the node's state-change lines). The clock starts here unless start_clock() started it.
  template <typename Step>
  void wait(Step&& step) {
    if (!started_) start_clock();
    while (signal_ == 0) {
      watch_.mark();  // run_rejoining's freeze watch measures the wait only
      signal_ = common::wait_termination_signal(signals_, std::chrono::milliseconds(100));
      step();
      if (duration_s_ > 0.0 &&
          std::chrono::steady_clock::now() - start_ >= std::chrono::duration<double>(duration_s_)) {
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
            name_, std::chrono::duration<double>(gap).count(), gap >= lease ? "beyond" : "close to",
            std::chrono::duration<double>(lease).count(),
            1e-6 * static_cast<double>(common::monotonic_ns() - t0), rejoins_);
      }
      step();
    });
    session->stop();
    stop_clock();
    spdlog::info("{}: {}", name_, ending_text());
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

  /// Writes `summary` to --summary-file when one was given (the version added). A file that
  /// cannot be written: kLog logs "<name>: cannot write the summary to <path>" and returns
  /// false; kFail throws.
  template <class JsonT>
  bool write_summary(const JsonT& summary, OnWriteError on_error = OnWriteError::kLog) const {
    if (summary_file_.empty() || common::write_summary_file(summary_file_, summary)) return true;
    if (on_error == OnWriteError::kFail) {
      throw std::runtime_error("cannot write the summary file '" + summary_file_ + "'");
    }
    spdlog::error("{}: cannot write the summary to {}", name_, summary_file_);
    return false;
  }

  /// main's body after the parse: its exit code; an exception is "<name>: error: <what>" on
  /// stderr and exit code 1.
  template <typename Body>
  int run(Body&& body) const {
    try {
      return std::forward<Body>(body)();
    } catch (const std::exception& e) {
      std::cerr << name_ << ": error: " << e.what() << "\n";
      return 1;
    }
  }

 private:
  std::string name_;
  sigset_t signals_;
  double duration_s_ = 0.0;
  std::string summary_file_;
  std::chrono::steady_clock::time_point start_{};
  bool started_ = false;
  int signal_ = 0;
  double elapsed_s_ = 0.0;
  common::FreezeWatch watch_;
  std::uint64_t rejoins_ = 0;
};

}  // namespace cdhd::remote
