#pragma once
// The system's processes: a node started (with its --summary-file, optionally SCHED_FIFO and
// pinned), watched (an exit nobody asked for is recorded), stopped (SIGTERM, then SIGKILL
// after a timeout), killed as a planned fault and started again; a process of a fault plan
// (ProcessRun) run during a window and stopped the same way, its exit status and the tail
// of its output kept. Plus the helpers their command lines need (placeholders, finding an
// executable) and the after-run hygiene (Fast DDS shared-memory segments left behind).
// Configure-time and supervisor-thread code: it allocates, may throw, and may block for up
// to a stop timeout.

#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "cdhd/common/process.hpp"
#include "cdhd/system/spec.hpp"

namespace cdhd::system {

/// Whitespace-separated words.
std::vector<std::string> split(const std::string& text);

/// Replaces every ${key} by vars[key]; an unknown key or an unclosed ${ is a ConfigError on
/// `field`.
std::string expand(const std::string& text, const std::map<std::string, std::string>& vars,
                   const std::string& field);

/// True when `exe` is an executable in a directory of PATH.
bool on_path(const std::string& exe);

/// An executable name beside cdhd-launch (the install's bin/), in the build tree's module
/// folders (build/master, build/remote, ...), or on PATH; a path must be executable.
/// ConfigError on `field` otherwise.
std::string find_executable(const std::string& exe, const std::string& field);

/// One node of the system file, its runs and their exit codes.
class SupervisedNode {
 public:
  NodeSpec spec;
  std::vector<std::string> argv;  // without --summary-file
  std::string log_dir;            // <name>.log, <name>.json (run k: <name>.run<k>.*)
  bool fifo = true;               // false: --no-fifo, or SCHED_FIFO refused

  common::ChildProcess child;
  int runs = 0;
  std::optional<int> exit_code;               // of the current / last run
  std::vector<std::string> summaries;         // one file per run
  std::vector<int> exit_codes;                // one per finished run
  std::vector<std::string> unexpected_exits;  // runs that ended on their own
  std::vector<int> killed_codes;              // runs ended by a planned SIGKILL
  std::set<std::size_t> killed_summaries;     // their summary files (never written)

  /// A new run (SCHED_FIFO refused: normal scheduling, with a warning); throws when it
  /// cannot be started.
  void start();
  /// SIGTERM (and SIGCONT, so a frozen node gets it), then SIGKILL after `timeout`; records
  /// the exit code.
  void stop(std::chrono::milliseconds timeout);
  /// A planned SIGKILL (a fault): reaped, its status kept apart from the clean stops.
  void kill();
  /// Non-blocking: true when the child ended without being told to.
  bool check_exited();
};

/// A process of a fault plan (action: process): started at its window's start, told to stop
/// (SIGTERM) at its end and killed (SIGKILL) `kill_after` later if it is still running;
/// poll() reaps it without blocking, so the supervisor's loop goes on meanwhile.
class ProcessRun {
 public:
  enum class End { kRunning, kExited, kTerminated, kKilled, kNotStarted };

  ProcessRun(std::string name, std::vector<std::string> argv, std::string log_file,
             std::chrono::milliseconds kill_after);

  /// Starts it; false (and error() says why) when it cannot be started.
  bool start();
  /// Sends SIGTERM (once); poll() then kills it after kill_after.
  void request_stop();
  /// Reaps it if it ended; SIGKILL once kill_after has passed since request_stop().
  void poll();
  /// request_stop() and poll() until it has ended (at most kill_after and a reap).
  void stop_and_wait();

  [[nodiscard]] bool running() const { return child_.running(); }
  [[nodiscard]] pid_t pid() const { return child_.pid(); }
  [[nodiscard]] bool stop_requested() const { return stop_requested_; }
  [[nodiscard]] End end() const { return end_; }
  /// Its exit status (128 + signal when a signal ended it) once it ended.
  [[nodiscard]] std::optional<int> exit_code() const { return exit_code_; }
  [[nodiscard]] const std::string& error() const { return error_; }
  [[nodiscard]] const std::string& name() const { return name_; }
  [[nodiscard]] const std::vector<std::string>& argv() const { return argv_; }
  [[nodiscard]] const std::string& log_file() const { return log_file_; }
  /// The last `max_bytes` of what it wrote (stdout and stderr, from its log file).
  [[nodiscard]] std::string output_tail(std::size_t max_bytes = 4096) const;
  /// "exited with 0", "stopped by SIGTERM (exit 143)", "killed 2 s after SIGTERM", ...
  [[nodiscard]] std::string describe() const;

 private:
  std::string name_;
  std::vector<std::string> argv_;
  std::string log_file_;
  std::chrono::milliseconds kill_after_;
  common::ChildProcess child_;
  bool stop_requested_ = false;
  std::chrono::steady_clock::time_point stop_at_{};
  End end_ = End::kNotStarted;
  std::optional<int> exit_code_;
  std::string error_;
};

/// The Fast DDS shared-memory files in /dev/shm now.
std::set<std::string> shm_segments();
/// Of the segments new since `before`, those no live process maps: left behind.
std::vector<std::string> stale_segments(const std::set<std::string>& before);
/// The state letter of /proc/<pid>/stat: 'R' running, 'S' sleeping, 'T' stopped (frozen by
/// SIGSTOP), 'Z' a zombie, ...; '\0' when there is no such process.
char process_state(pid_t pid);
/// Resident set size of a process (VmRSS of /proc/<pid>/status) in kB; 0 when unknown.
std::uint64_t rss_kb(pid_t pid);

}  // namespace cdhd::system
