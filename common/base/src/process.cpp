#include "cdhd/common/process.hpp"

#include <fcntl.h>
#include <sched.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstring>
#include <stdexcept>
#include <string>
#include <thread>

#include "cdhd/common/errors.hpp"

extern char** environ;

namespace cdhd::common {

namespace {
int decode(int status) {
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}
}  // namespace

ChildProcess ChildProcess::spawn(const std::vector<std::string>& args, const SpawnOptions& o) {
  // The callers build `args` (the launcher from a checked spec): an empty list is their bug.
  if (args.empty()) throw std::logic_error("ChildProcess::spawn: no program");
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  std::vector<std::string> env_store;
  for (char** e = environ; *e != nullptr; ++e) env_store.emplace_back(*e);
  for (const auto& e : o.extra_env) env_store.push_back(e);
  std::vector<char*> envp;
  for (auto& e : env_store) envp.push_back(e.data());
  envp.push_back(nullptr);

  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  int pipefd[2] = {-1, -1};
  if (o.capture_stdout) {
    if (pipe(pipefd) != 0)
      throw Error(args[0], std::string("cannot start: pipe: ") + std::strerror(errno));
    posix_spawn_file_actions_adddup2(&actions, pipefd[1], STDOUT_FILENO);
    posix_spawn_file_actions_addclose(&actions, pipefd[0]);
  } else if (!o.log_file.empty()) {
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, o.log_file.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  }
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  sigset_t none;
  sigemptyset(&none);
  posix_spawnattr_setsigmask(&attr, &none);
  short flags = POSIX_SPAWN_SETSIGMASK;
  if (o.fifo_priority > 0) {
    sched_param sp{};
    sp.sched_priority = o.fifo_priority;
    posix_spawnattr_setschedpolicy(&attr, SCHED_FIFO);
    posix_spawnattr_setschedparam(&attr, &sp);
    flags |= POSIX_SPAWN_SETSCHEDULER;
  }
  posix_spawnattr_setflags(&attr, flags);
  ChildProcess c;
  const int rc = posix_spawnp(&c.pid_, argv[0], &actions, &attr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&actions);
  posix_spawnattr_destroy(&attr);
  if (o.capture_stdout) {
    close(pipefd[1]);
    c.out_fd_ = pipefd[0];
  }
  if (rc != 0) {
    c.pid_ = -1;
    throw Error(args[0], std::string("cannot start: ") + std::strerror(rc));
  }
  return c;
}

ChildProcess::ChildProcess(ChildProcess&& other) noexcept
    : pid_(other.pid_), out_fd_(other.out_fd_) {
  other.pid_ = -1;
  other.out_fd_ = -1;
}

ChildProcess& ChildProcess::operator=(ChildProcess&& other) noexcept {
  if (this != &other) {
    if (running()) (void)kill_and_wait();
    if (out_fd_ >= 0) close(out_fd_);
    pid_ = other.pid_;
    out_fd_ = other.out_fd_;
    other.pid_ = -1;
    other.out_fd_ = -1;
  }
  return *this;
}

ChildProcess::~ChildProcess() {
  if (running()) (void)kill_and_wait();
  if (out_fd_ >= 0) close(out_fd_);
}

void ChildProcess::signal(int sig) const noexcept {
  if (pid_ > 0) ::kill(pid_, sig);
}

int ChildProcess::wait() {
  if (pid_ <= 0) return -1;
  int status = 0;
  while (waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
  }
  pid_ = -1;
  return decode(status);
}

std::optional<int> ChildProcess::wait_for(std::chrono::milliseconds timeout) {
  if (pid_ <= 0) return -1;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (true) {
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) == pid_) {
      pid_ = -1;
      return decode(status);
    }
    if (std::chrono::steady_clock::now() >= deadline) return std::nullopt;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

int ChildProcess::kill_and_wait() {
  signal(SIGKILL);
  return wait();
}

std::string ChildProcess::read_output() {
  std::string out;
  if (out_fd_ < 0) return out;
  char buf[4096];
  ssize_t n;
  while ((n = read(out_fd_, buf, sizeof buf)) > 0) out.append(buf, static_cast<std::size_t>(n));
  close(out_fd_);
  out_fd_ = -1;
  return out;
}

std::string executable_dir() {
  char buf[4096];
  const ssize_t n = readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n <= 0) return ".";
  const std::string path(buf, static_cast<std::size_t>(n));
  return path.substr(0, path.find_last_of('/'));
}

}  // namespace cdhd::common
