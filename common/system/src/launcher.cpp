#include "cdhd/system/launcher.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <thread>

#include "cdhd/common/app.hpp"
#include "cdhd/common/config_error.hpp"
#include "cdhd/common/deploy_paths.hpp"
#include "cdhd/common/signals.hpp"
#include "cdhd/common/stall_witness.hpp"
#include "cdhd/common/summary_file.hpp"
#include "cdhd/system/faults.hpp"
#include "cdhd/system/monitor.hpp"
#include "cdhd/system/report.hpp"
#include "cdhd/system/spec.hpp"
#include "cdhd/system/status_line.hpp"
#include "cdhd/system/supervision.hpp"

namespace cdhd::system {

namespace fs = std::filesystem;
namespace msg = common::msg;
using common::ConfigError;

namespace {

/// The placeholders of the nodes' args and the processes' commands.
std::map<std::string, std::string> placeholders(const SystemSpec& sys,
                                                const std::string& system_path,
                                                const std::string& report_dir) {
  std::string deploy;
  try {
    deploy = common::deploy_dir();
  } catch (const std::exception&) {
  }
  return {{"device", sys.device},
          {"device_name", sys.device},
          {"robot", sys.robot},
          {"env", sys.env},
          {"mapper", sys.mapper},
          {"profile", sys.profile},
          {"domain", std::to_string(sys.domain)},
          {"system_dir", fs::absolute(system_path).parent_path().string()},
          {"deploy_dir", deploy},
          {"build", fs::weakly_canonical(fs::path(common::executable_dir()) / "..").string()},
          {"report_dir", report_dir}};
}

/// The enabled nodes with their command lines; the master must be one of them.
std::vector<std::unique_ptr<SupervisedNode>> make_nodes(
    const SystemSpec& sys, const LaunchOptions& o, const std::map<std::string, std::string>& vars,
    const std::string& report_dir) {
  std::vector<std::unique_ptr<SupervisedNode>> nodes;
  const bool taskset = on_path("taskset");
  for (std::size_t i = 0; i < sys.nodes.size(); ++i) {
    NodeSpec spec = sys.nodes[i];
    const std::string at = "nodes[" + std::to_string(i) + "]";
    if (std::find(o.disable.begin(), o.disable.end(), spec.name) != o.disable.end()) {
      spec.enabled = false;
    }
    if (!spec.enabled) continue;
    auto n = std::make_unique<SupervisedNode>();
    spec.status = expand(spec.status, vars, at + ".status");
    n->spec = spec;
    n->log_dir = report_dir;
    n->fifo = !o.no_fifo;
    if (!spec.cpus.empty() && taskset) n->argv = {"taskset", "-c", spec.cpus};
    n->argv.push_back(find_executable(spec.executable, at + ".executable"));
    for (const std::string& a : split(expand(spec.args, vars, at + ".args"))) n->argv.push_back(a);
    if (sys.test_drop_percent > 0) {
      n->argv.push_back("--test-drop-percent");
      n->argv.push_back(std::to_string(sys.test_drop_percent));
    }
    nodes.push_back(std::move(n));
  }
  if (std::none_of(nodes.begin(), nodes.end(),
                   [](const auto& n) { return n->spec.kind == "master"; })) {
    throw ConfigError("nodes", "the master is switched off");
  }
  return nodes;
}

/// One run: its configuration, its processes, what it heard and its fault plan.
class Session {
 public:
  Session(const LaunchOptions& o, const sigset_t& signals) : o_(o), signals_(signals) {}

  /// Reads and checks everything a run needs before anything starts (ConfigError).
  void configure();
  /// Runs the system; returns the exit code.
  int run();

 private:
  bool start_processes();
  void loop();
  bool wait_first_status(Clock::time_point now);
  void stop_processes();
  int write_report();

  const LaunchOptions& o_;
  const sigset_t& signals_;
  SystemSpec sys_;
  std::string report_dir_;
  std::vector<std::unique_ptr<SupervisedNode>> nodes_;
  SupervisedNode* master_ = nullptr;
  std::unique_ptr<FaultPlan> plan_;
  std::unique_ptr<StatusLine> line_;
  Monitor mon_;
  std::unique_ptr<StatusReaders> readers_;
  std::unique_ptr<common::StallWitness> witness_;
  std::set<std::string> shm_before_;
  std::vector<std::string> failures_;
  bool started_ = false, interrupted_ = false;
  Clock::time_point spawned_{}, t0_{}, next_line_{}, end_{};
  double elapsed_s_ = 0;
  std::string state_before_stop_ = "-", reason_before_stop_ = "-";
};

void Session::configure() {
  if (o_.system_path.empty()) throw ConfigError("--system", "no system YAML found");
  sys_ = load_system(o_.system_path, o_.plan_path);
  if (o_.duration_s) sys_.duration_s = *o_.duration_s;
  if (o_.domain) sys_.domain = *o_.domain;
  if (o_.profile) sys_.profile = *o_.profile;
  if (o_.test_drop_percent) sys_.test_drop_percent = *o_.test_drop_percent;
  if (o_.no_faults) sys_.faults.clear();
  check_faults_end(sys_);
  fs::create_directories(o_.report_dir);
  report_dir_ = fs::canonical(o_.report_dir).string();
  const auto vars = placeholders(sys_, o_.system_path, report_dir_);
  nodes_ = make_nodes(sys_, o_, vars, report_dir_);
  for (auto& n : nodes_) {
    if (n->spec.kind == "master") master_ = n.get();
  }
  plan_ = std::make_unique<FaultPlan>(sys_.faults, nodes_, vars, report_dir_);
  line_ = std::make_unique<StatusLine>(NodeNames::of(nodes_),
                                       [this](const std::string& n) { return plan_->excused(n); });
  if (sys_.test_drop_percent > 0) {
    spdlog::warn(
        "cdhd-launch: TEST ONLY: every node drops {} % of its DDS data messages "
        "(dds.test_drop_percent)",
        sys_.test_drop_percent);
  }
}

/// Start order: the file's, the master last (the remote nodes discover it while it starts).
bool Session::start_processes() {
  try {
    for (auto& n : nodes_) {
      if (n.get() != master_) n->start();
    }
    master_->start();
  } catch (const std::exception& e) {
    std::cerr << "cdhd-launch: " << e.what() << "\n";
    for (auto& n : nodes_) n->stop(to_ms(sys_.stop_timeout_s));
    return false;
  }
  spawned_ = t0_ = Clock::now();
  return true;
}

/// The session's clock starts with the master's first status (its first cycles: the
/// scripted operator starts there too); until then only the start-up timeout runs. False
/// when it timed out.
bool Session::wait_first_status(Clock::time_point now) {
  {
    std::lock_guard<std::mutex> lock(mon_.m);
    started_ = mon_.have_status;
    if (started_) t0_ = mon_.first_status;
  }
  if (started_) {
    next_line_ = t0_ + std::chrono::seconds(1);
    end_ = t0_ + to_ms(sys_.duration_s);
    spdlog::info(
        "cdhd-launch: {}/status received {:.2f} s after the master's start: the session runs "
        "{} s from here",
        sys_.device, std::chrono::duration<double>(t0_ - spawned_).count(), sys_.duration_s);
  } else if (now - spawned_ > to_ms(sys_.startup_timeout_s)) {
    failures_.push_back("no " + sys_.device + "/status within " + fmt_s(sys_.startup_timeout_s) +
                        " s of the master's start");
    spdlog::error("cdhd-launch: {}", failures_.back());
    return false;
  }
  return true;
}

void Session::loop() {
  while (true) {
    const int sig = common::wait_termination_signal(signals_, std::chrono::milliseconds(20));
    if (sig != 0) {
      spdlog::warn("cdhd-launch: {} received: stopping every process",
                   sig == SIGINT ? "SIGINT" : "SIGTERM");
      interrupted_ = true;
      break;
    }
    const Clock::time_point now = Clock::now();
    if (!started_ && !wait_first_status(now)) break;
    if (started_) {
      std::lock_guard<std::mutex> lock(mon_.m);
      if (mon_.first_status < t0_) {  // a less delayed status: the session started earlier
        end_ -= t0_ - mon_.first_status;
        next_line_ -= t0_ - mon_.first_status;
        t0_ = mon_.first_status;
      }
    }
    if (started_ && now >= end_) break;
    for (auto& n : nodes_) {
      if (n->check_exited()) {
        failures_.push_back(n->spec.name + " exited on its own with " +
                            std::to_string(*n->exit_code) + " (log: " + n->log_dir + "/" +
                            n->spec.name + ".log)");
        spdlog::error("cdhd-launch: {}", failures_.back());
      }
    }
    if (!master_->child.running()) break;
    if (!started_) continue;
    plan_->step(now, t0_, mon_, to_ms(sys_.stop_timeout_s), failures_);
    if (now < next_line_) continue;
    next_line_ += std::chrono::seconds(1);
    std::lock_guard<std::mutex> lock(mon_.m);
    const std::string text =
        line_->tick(std::chrono::duration<double>(now - t0_).count(), mon_, nodes_);
    if (!o_.quiet) std::printf("%s\n", text.c_str());
    std::fflush(stdout);
  }
}

/// The master first (its summary then covers the run with every source up), then the
/// others in reverse start order; the plan's processes; the readers.
void Session::stop_processes() {
  elapsed_s_ = std::chrono::duration<double>(Clock::now() - t0_).count();
  {
    std::lock_guard<std::mutex> lock(mon_.m);
    if (mon_.have_status) {
      state_before_stop_ = std::string(msg::to_string(mon_.last.state));
      reason_before_stop_ = std::string(msg::to_string(mon_.last.reason));
    }
  }
  plan_->finish();
  master_->stop(to_ms(sys_.stop_timeout_s));
  for (auto it = nodes_.rbegin(); it != nodes_.rend(); ++it)
    (*it)->stop(to_ms(sys_.stop_timeout_s));
  readers_.reset();
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  witness_->stop();
}

int Session::write_report() {
  RunRecord rec;
  rec.sys = &sys_;
  rec.system_path = o_.system_path;
  rec.nodes = &nodes_;
  rec.master = master_;
  rec.mon = &mon_;
  rec.faults = &plan_->runs();
  rec.line = line_.get();
  rec.failures = failures_;
  rec.t0 = t0_;
  rec.elapsed_s = elapsed_s_;
  rec.interrupted = interrupted_;
  rec.state_before_stop = state_before_stop_;
  rec.reason_before_stop = reason_before_stop_;
  rec.witness_gaps = witness_->gaps();
  rec.witness_fifo = witness_->fifo();
  rec.witness_pinned = witness_->pinned();
  rec.witness_dropped = witness_->dropped();
  rec.shm_left = stale_segments(shm_before_);
  const Report report = build_report(rec);
  if (!common::write_summary_file(report_dir_ + "/report.json", report.json)) {
    std::fprintf(stderr, "cdhd-launch: cannot write %s/report.json\n", report_dir_.c_str());
  }
  std::ofstream(report_dir_ + "/report.txt") << report.text;
  std::printf("\n%s", report.text.c_str());
  std::printf("report: %s/report.json, %s/report.txt\n", report_dir_.c_str(), report_dir_.c_str());
  if (interrupted_) return 130;
  if (report.ok) return common::code(common::Exit::kOk);
  return common::code(failures_.empty() ? common::Exit::kBudget : common::Exit::kRuntime);
}

int Session::run() {
  shm_before_ = shm_segments();
  try {
    std::vector<std::string> prefixes;
    for (const auto& n : nodes_) {
      if (!n->spec.status.empty()) prefixes.push_back(n->spec.status);
    }
    readers_ =
        std::make_unique<StatusReaders>(sys_.profile, sys_.domain, sys_.device, prefixes, mon_);
  } catch (const std::exception& e) {
    std::cerr << "cdhd-launch: DDS set-up failed: " << e.what() << "\n";
    return 1;
  }
  // A witness of machine stalls (a thread per CPU, SCHED_FIFO 1): a loop stall of the
  // master it saw too is the machine's, not the stack's.
  witness_ = std::make_unique<common::StallWitness>();
  if (!witness_->fifo() || !witness_->pinned()) {
    spdlog::warn(
        "cdhd-launch: the stall witness runs {}: the master's stalls are not told apart from "
        "the machine's",
        witness_->fifo() ? "unpinned" : "without SCHED_FIFO");
  }
  if (!start_processes()) return 1;
  loop();
  stop_processes();
  return write_report();
}

}  // namespace

int run_launcher(const LaunchOptions& options, const sigset_t& signals) {
  Session session(options, signals);
  try {
    session.configure();
  } catch (const ConfigError& e) {
    std::cerr << "cdhd-launch: config error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "cdhd-launch: error: " << e.what() << "\n";
    return 2;
  }
  return session.run();
}

}  // namespace cdhd::system
