#include "cdhd/system/faults.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <thread>

#include "cdhd/common/config_error.hpp"

namespace cdhd::system {

namespace msg = common::msg;

namespace {

constexpr std::uint32_t kLostFlags = msg::kNodeMasterLost | msg::kNodePeerLost;

}  // namespace

FaultPlan::FaultPlan(const std::vector<FaultSpec>& faults,
                     const std::vector<std::unique_ptr<SupervisedNode>>& nodes,
                     const std::map<std::string, std::string>& vars, const std::string& log_dir) {
  for (const FaultSpec& f : faults) {
    FaultRun r;
    r.spec = f;
    if (f.is_process()) {
      std::vector<std::string> argv = split(expand(f.command, vars, f.field() + ".command"));
      if (argv.empty()) throw common::ConfigError(f.field() + ".command", "empty after ${...}");
      argv.front() = find_executable(argv.front(), f.field() + ".command");
      r.process = std::make_unique<ProcessRun>(
          f.name, std::move(argv), log_dir + "/" + f.name + ".log", to_ms(f.kill_after_s));
      runs_.push_back(std::move(r));
      continue;
    }
    for (const auto& n : nodes) {
      if (n->spec.name == f.node) r.node = n.get();
    }
    if (r.node == nullptr) {
      spdlog::warn("cdhd-launch: fault of '{}': the node is switched off", f.node);
      continue;
    }
    r.source = r.node->spec.kind == "source" ? r.node->spec.source_id : 0;
    r.affects_all = r.node->spec.kind != "source";
    runs_.push_back(std::move(r));
  }
}

bool FaultPlan::excused(const std::string& node_name) const {
  return std::any_of(runs_.begin(), runs_.end(), [&](const FaultRun& r) {
    if (r.node == nullptr || !r.happened() || r.phase == FaultRun::Phase::kDone) return false;
    return r.affects_all || r.node->spec.name == node_name;
  });
}

void FaultPlan::begin_node_fault(FaultRun& r, Monitor& mon,
                                 std::chrono::milliseconds stop_timeout) {
  {
    std::lock_guard<std::mutex> lock(mon.m);
    for (std::uint32_t i = 0; i < mon.last.source_count; ++i) {
      const msg::SourceState& s = mon.last.sources[i];
      if (s.weight >= 1.0 && s.mode == msg::SourceMode::kActive) r.full_before.insert(s.source_id);
    }
    if (const auto it = mon.nodes.find(r.node->spec.status); it != mon.nodes.end()) {
      r.state_before = static_cast<std::uint32_t>(it->second.state);
    }
    for (const auto& [prefix, ns] : mon.nodes) r.lost_flags_before[prefix] = ns.flags & kLostFlags;
  }
  spdlog::info("cdhd-launch: fault: {} {} for {} s{}", r.spec.action, r.node->spec.name,
               r.spec.down_s, r.spec.action != "stop" && !r.spec.restart ? " (no restart)" : "");
  r.start = Clock::now();
  if (r.spec.action == "stop") {
    r.node->child.signal(SIGSTOP);
    for (int i = 0; i < 20 && !r.frozen_seen; ++i) {  // seen stopped in /proc, within 100 ms
      r.frozen_seen = process_state(r.node->child.pid()) == 'T';
      if (!r.frozen_seen) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  } else if (r.spec.action == "kill") {
    r.node->kill();
  } else {
    r.node->stop(stop_timeout);
  }
  r.phase = FaultRun::Phase::kDown;
}

/// A source is back when the master has it (or, for the master or a node without a source,
/// every source at full weight before) at full weight again; a node without a source must
/// be heard again in its state from before. Peers: no lost master / peer they did not report
/// before, among the statuses heard since the resume (a status no longer received is
/// listed, not waited for).
bool FaultPlan::system_back(FaultRun& r, Monitor& mon) {
  std::lock_guard<std::mutex> lock(mon.m);
  if (mon.last_at <= r.resume) return false;
  for (std::uint32_t i = 0; i < mon.last.source_count; ++i) {
    const msg::SourceState& s = mon.last.sources[i];
    const bool wanted =
        r.source != 0 ? s.source_id == r.source : r.full_before.count(s.source_id) != 0;
    if (wanted && !(s.weight >= 1.0 && s.mode == msg::SourceMode::kActive)) return false;
  }
  const std::string& st = r.node->spec.status;
  if (!st.empty() && r.source == 0) {
    const auto it = mon.nodes.find(st);
    if (it == mon.nodes.end() || mon.node_seen[st] <= r.resume ||
        static_cast<std::uint32_t>(it->second.state) != r.state_before) {
      return false;
    }
  }
  for (const auto& [prefix, ns] : mon.nodes) {
    const std::uint32_t before =
        r.lost_flags_before.count(prefix) ? r.lost_flags_before[prefix] : 0u;
    if (mon.node_seen[prefix] > r.resume && (ns.flags & kLostFlags & ~before) != 0) return false;
  }
  for (const auto& [prefix, ns] : mon.nodes) {
    if (mon.node_seen[prefix] <= r.resume) r.silent_statuses.push_back(prefix);
  }
  return true;
}

void FaultPlan::step_process(FaultRun& r, Clock::time_point now, double session_s) {
  using Phase = FaultRun::Phase;
  if (r.phase == Phase::kPending) {
    if (session_s < r.spec.at_s) return;
    r.start = now;
    r.phase = r.process->start() ? Phase::kDown : Phase::kDone;
    if (r.phase == Phase::kDone) r.resume = now;
    return;
  }
  if (r.phase != Phase::kDown) return;
  if (now >= r.start + to_ms(r.spec.for_s)) r.process->request_stop();
  r.process->poll();
  if (!r.process->running()) {
    r.resume = Clock::now();
    r.phase = Phase::kDone;
    spdlog::info("cdhd-launch: fault: process {} {}", r.spec.name, r.process->describe());
  }
}

void FaultPlan::step(Clock::time_point now, Clock::time_point t0, Monitor& mon,
                     std::chrono::milliseconds stop_timeout, std::vector<std::string>& failures) {
  using Phase = FaultRun::Phase;
  const double session_s = std::chrono::duration<double>(now - t0).count();
  for (FaultRun& r : runs_) {
    if (r.process) {
      step_process(r, now, session_s);
    } else if (r.phase == Phase::kPending && session_s >= r.spec.at_s) {
      begin_node_fault(r, mon, stop_timeout);
    } else if (r.phase == Phase::kDown && now >= r.start + to_ms(r.spec.down_s)) {
      if (r.spec.action == "stop") {
        r.node->child.signal(SIGCONT);
      } else if (r.spec.restart) {
        try {
          r.node->start();
        } catch (const std::exception& e) {
          failures.push_back("restart of " + r.node->spec.name + ": " + e.what());
        }
      }
      r.resume = Clock::now();
      r.phase = (r.spec.action == "stop" || r.spec.restart) ? Phase::kResumed : Phase::kDone;
    } else if (r.phase == Phase::kResumed && system_back(r, mon)) {
      r.back = now;
      r.phase = Phase::kBack;
      spdlog::info("cdhd-launch: {} {}: the system is back {:.2f} s after the resume",
                   r.spec.action, r.node->spec.name,
                   std::chrono::duration<double>(now - r.resume).count());
    } else if (r.phase == Phase::kBack && now >= r.back + to_ms(r.spec.grace_s)) {
      r.phase = Phase::kDone;
    }
  }
}

void FaultPlan::finish() {
  for (FaultRun& r : runs_) {
    if (r.process) {
      if (r.phase == FaultRun::Phase::kDown) {
        r.process->stop_and_wait();
        r.resume = Clock::now();
        r.phase = FaultRun::Phase::kDone;
      }
    } else if (r.phase == FaultRun::Phase::kDown && r.spec.action == "stop") {
      r.node->child.signal(SIGCONT);
    }
  }
}

}  // namespace cdhd::system
