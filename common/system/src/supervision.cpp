#include "cdhd/system/supervision.hpp"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "cdhd/common/config_error.hpp"

namespace cdhd::system {

namespace fs = std::filesystem;
using common::ConfigError;

std::vector<std::string> split(const std::string& text) {
  std::istringstream in(text);
  std::vector<std::string> out;
  for (std::string w; in >> w;) out.push_back(w);
  return out;
}

std::string expand(const std::string& text, const std::map<std::string, std::string>& vars,
                   const std::string& field) {
  std::string out;
  std::size_t i = 0;
  while (i < text.size()) {
    if (text.compare(i, 2, "${") == 0) {
      const std::size_t end = text.find('}', i);
      if (end == std::string::npos) throw ConfigError(field, "unclosed ${");
      const std::string key = text.substr(i + 2, end - i - 2);
      const auto it = vars.find(key);
      if (it == vars.end()) throw ConfigError(field, "unknown placeholder ${" + key + "}");
      out += it->second;
      i = end + 1;
    } else {
      out += text[i++];
    }
  }
  return out;
}

bool on_path(const std::string& exe) {
  const char* path = std::getenv("PATH");
  std::string dirs = path != nullptr ? path : "";
  std::replace(dirs.begin(), dirs.end(), ':', ' ');
  for (const std::string& dir : split(dirs)) {
    if (::access((dir + "/" + exe).c_str(), X_OK) == 0) return true;
  }
  return false;
}

std::string find_executable(const std::string& exe, const std::string& field) {
  if (exe.find('/') != std::string::npos) {
    if (::access(exe.c_str(), X_OK) == 0) return exe;
    throw ConfigError(field, "'" + exe + "' is not an executable");
  }
  const std::string here = common::executable_dir();
  for (const std::string& dir : {here, here + "/../remote", here + "/../master",
                                 here + "/../device", here + "/../tools", here + "/../bin"}) {
    const std::string p = dir + "/" + exe;
    if (::access(p.c_str(), X_OK) == 0) return fs::weakly_canonical(p).string();
  }
  if (on_path(exe)) return exe;
  throw ConfigError(field, "'" + exe + "' not found beside cdhd-launch (" + here +
                               ", ../remote, ../master) nor on PATH");
}

// ---------------------------------------------------------------------------------------
// SupervisedNode

void SupervisedNode::start() {
  ++runs;
  const std::string tag = runs == 1 ? spec.name : spec.name + ".run" + std::to_string(runs);
  std::vector<std::string> args = argv;
  if (spec.summary) {
    const std::string summary = log_dir + "/" + tag + ".json";
    std::error_code ec;
    fs::remove(summary, ec);
    summaries.push_back(summary);
    args.push_back("--summary-file");
    args.push_back(summary);
  }
  common::SpawnOptions o;
  o.log_file = log_dir + "/" + tag + ".log";
  o.fifo_priority = fifo ? spec.fifo_priority : 0;
  try {
    child = common::ChildProcess::spawn(args, o);
  } catch (const std::exception& e) {
    if (o.fifo_priority == 0) throw;
    spdlog::warn("cdhd-launch: {} not started SCHED_FIFO {} ({}): normal scheduling", spec.name,
                 o.fifo_priority, e.what());
    fifo = false;
    o.fifo_priority = 0;
    child = common::ChildProcess::spawn(args, o);
  }
  exit_code.reset();
  std::string line;
  for (const std::string& a : args) line += (line.empty() ? "" : " ") + a;
  spdlog::info("cdhd-launch: started {} (pid {}): {}", spec.name, child.pid(), line);
}

void SupervisedNode::stop(std::chrono::milliseconds timeout) {
  if (!child.running()) return;
  child.signal(SIGTERM);
  child.signal(SIGCONT);  // a frozen node gets its SIGTERM only once it runs again
  std::optional<int> rc = child.wait_for(timeout);
  if (!rc) {
    spdlog::error("cdhd-launch: {} did not stop within {} ms of SIGTERM: killed", spec.name,
                  timeout.count());
    rc = child.kill_and_wait();
  }
  exit_code = rc;
  exit_codes.push_back(*rc);
}

void SupervisedNode::kill() {
  if (!child.running()) return;
  killed_codes.push_back(child.kill_and_wait());
  if (spec.summary && !summaries.empty()) killed_summaries.insert(summaries.size() - 1);
}

bool SupervisedNode::check_exited() {
  if (!child.running()) return false;
  if (const std::optional<int> rc = child.wait_for(std::chrono::milliseconds(0)); rc) {
    exit_code = rc;
    exit_codes.push_back(*rc);
    unexpected_exits.push_back("run " + std::to_string(runs) + " exited with " +
                               std::to_string(*rc));
    return true;
  }
  return false;
}

// ---------------------------------------------------------------------------------------
// ProcessRun

ProcessRun::ProcessRun(std::string name, std::vector<std::string> argv, std::string log_file,
                       std::chrono::milliseconds kill_after)
    : name_(std::move(name)),
      argv_(std::move(argv)),
      log_file_(std::move(log_file)),
      kill_after_(kill_after) {}

bool ProcessRun::start() {
  common::SpawnOptions o;
  o.log_file = log_file_;
  try {
    child_ = common::ChildProcess::spawn(argv_, o);
  } catch (const std::exception& e) {
    error_ = e.what();
    spdlog::error("cdhd-launch: process {} not started: {}", name_, error_);
    return false;
  }
  end_ = End::kRunning;
  spdlog::info("cdhd-launch: fault: process {} started (pid {})", name_, child_.pid());
  return true;
}

void ProcessRun::request_stop() {
  if (stop_requested_ || !child_.running()) return;
  stop_requested_ = true;
  stop_at_ = std::chrono::steady_clock::now();
  child_.signal(SIGTERM);
}

void ProcessRun::poll() {
  if (!child_.running()) return;
  if (const std::optional<int> rc = child_.wait_for(std::chrono::milliseconds(0)); rc) {
    exit_code_ = rc;
    end_ = stop_requested_ ? End::kTerminated : End::kExited;
  } else if (stop_requested_ && std::chrono::steady_clock::now() >= stop_at_ + kill_after_) {
    spdlog::warn("cdhd-launch: process {} still running {} ms after SIGTERM: killed", name_,
                 kill_after_.count());
    exit_code_ = child_.kill_and_wait();
    end_ = End::kKilled;
  }
}

void ProcessRun::stop_and_wait() {
  request_stop();
  while (child_.running()) {
    poll();
    if (child_.running()) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

std::string ProcessRun::output_tail(std::size_t max_bytes) const {
  std::ifstream in(log_file_, std::ios::binary);
  if (!in) return {};
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  const std::streamoff from = size > static_cast<std::streamoff>(max_bytes)
                                  ? size - static_cast<std::streamoff>(max_bytes)
                                  : 0;
  in.seekg(from);
  std::string out(static_cast<std::size_t>(size - from), '\0');
  in.read(out.data(), static_cast<std::streamsize>(out.size()));
  return out;
}

std::string ProcessRun::describe() const {
  const std::string code = exit_code_ ? std::to_string(*exit_code_) : "-";
  switch (end_) {
    case End::kNotStarted:
      return "not started" + (error_.empty() ? std::string() : ": " + error_);
    case End::kRunning:
      return "running";
    case End::kExited:
      return "exited on its own with " + code;
    case End::kTerminated:
      return "stopped by SIGTERM (exit " + code + ")";
    case End::kKilled:
      return "killed " + std::to_string(kill_after_.count()) + " ms after SIGTERM (exit " + code +
             ")";
  }
  return code;
}

// ---------------------------------------------------------------------------------------
// After the run

std::set<std::string> shm_segments() {
  std::set<std::string> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator("/dev/shm", ec)) {
    const std::string n = e.path().filename().string();
    if (n.rfind("fastrtps_", 0) == 0 || n.rfind("sem.fastrtps_", 0) == 0) out.insert(n);
  }
  return out;
}

namespace {

/// The /dev/shm files some live process has mapped (from /proc/*/maps).
std::set<std::string> mapped_shm() {
  std::set<std::string> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator("/proc", ec)) {
    std::ifstream maps(e.path() / "maps");
    for (std::string line; std::getline(maps, line);) {
      const std::size_t at = line.find("/dev/shm/");
      if (at != std::string::npos) out.insert(line.substr(at + 9));
    }
  }
  return out;
}

}  // namespace

/// (Other programs on the machine may hold segments of their own meanwhile; those are mapped.)
std::vector<std::string> stale_segments(const std::set<std::string>& before) {
  const std::set<std::string> mapped = mapped_shm();
  std::vector<std::string> out;
  for (const std::string& s : shm_segments()) {
    if (before.count(s) != 0) continue;
    if (s.rfind("sem.", 0) == 0 || (s.size() > 3 && s.compare(s.size() - 3, 3, "_el") == 0)) {
      continue;  // a segment's lock files: they go with it
    }
    if (mapped.count(s) == 0) out.push_back(s);
  }
  return out;
}

char process_state(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string stat;
  std::getline(in, stat);
  const std::size_t close = stat.rfind(')');  // the name may hold spaces and parentheses
  return close != std::string::npos && close + 2 < stat.size() ? stat[close + 2] : '\0';
}

std::uint64_t rss_kb(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("VmRSS:", 0) == 0) return std::strtoull(line.c_str() + 6, nullptr, 10);
  }
  return 0;
}

}  // namespace cdhd::system
