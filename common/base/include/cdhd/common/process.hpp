#pragma once
// Child processes for the tools that start nodes (benchmarks, launchers, multi-process tests):
// the child starts with an empty signal mask (a parent that blocked SIGINT/SIGTERM must not
// make its children unstoppable), optionally SCHED_FIFO, with stdout captured through a pipe
// or sent (with stderr) to a log file. Configure-time code: it allocates and may throw.

#include <sys/types.h>

#include <chrono>
#include <optional>
#include <string>
#include <vector>

namespace cdhd::common {

struct SpawnOptions {
  bool capture_stdout = false;         // read it with ChildProcess::read_output()
  std::string log_file;                // stdout and stderr to this file ("" : inherited)
  std::vector<std::string> extra_env;  // "NAME=value" added to the parent's environment
  int fifo_priority = 0;               // > 0: the child runs SCHED_FIFO at this priority
};

class ChildProcess {
 public:
  /// Starts args[0] (searched in PATH when it has no '/'); throws Error naming it.
  static ChildProcess spawn(const std::vector<std::string>& args, const SpawnOptions& options = {});

  ChildProcess() = default;
  ChildProcess(ChildProcess&& other) noexcept;
  ChildProcess& operator=(ChildProcess&& other) noexcept;
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;
  /// A child still running is killed (SIGKILL) and reaped.
  ~ChildProcess();

  [[nodiscard]] pid_t pid() const noexcept { return pid_; }
  [[nodiscard]] bool running() const noexcept { return pid_ > 0; }
  /// Sends `sig` (no effect once reaped).
  void signal(int sig) const noexcept;
  /// Waits for the exit: the exit code, 128 + signal number when killed by a signal.
  int wait();
  /// As wait(), giving up after `timeout` (the child keeps running).
  std::optional<int> wait_for(std::chrono::milliseconds timeout);
  /// SIGKILL and reap; returns the exit status as wait().
  int kill_and_wait();
  /// Everything the child wrote to stdout until it closed it (capture_stdout only).
  std::string read_output();

 private:
  pid_t pid_ = -1;
  int out_fd_ = -1;
};

/// Directory of the running executable (for tools that start their sibling executables).
std::string executable_dir();

}  // namespace cdhd::common
