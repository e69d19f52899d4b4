#pragma once
// What the launcher hears of the system: the master's <dev>/status and the nodes'
// <node>/status, kept for the per-second line, the faults' phases and the report. The DDS
// threads write (on_device_status, on_node_status), the supervisor thread reads, both under
// `m`. StatusReaders subscribes a Monitor to the topics.

#include <array>
#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "cdhd/common/messages.hpp"

namespace cdhd::common {
class Participant;
}

namespace cdhd::system {

using Clock = std::chrono::steady_clock;

double force_norm(const common::msg::Wrench7& w);
double norm3(const common::msg::Vec3& v);

struct Monitor {
  std::mutex m;
  bool have_status = false;
  Clock::time_point first_status{};
  common::msg::DeviceStatus last{};
  Clock::time_point last_at{};                               // when `last` arrived
  std::map<std::string, Clock::time_point> node_seen;        // last NodeStatus arrival by prefix
  std::map<std::uint32_t, std::vector<double>> tick_rtt_us;  // by source id, since the line
  double tick_tension_min = 1e300, tick_tension_max = -1e300, tick_force_max = 0;
  std::uint64_t statuses = 0;
  // Whole run, from the status samples (the master's summary has every cycle).
  double run_tension_min = 1e300, run_tension_max = -1e300;
  std::map<std::string, common::msg::NodeStatus> nodes;  // last NodeStatus by prefix
  std::map<std::string, std::uint64_t> node_samples;
  // Force samples for the envelopes: (script time s, node / "master", |F| N).
  struct ForceSample {
    double t;
    std::string who;
    double f;                 // |F| N
    double grasp;             // |τρ| N·m
    std::uint32_t state = 0;  // a node's NodeState (the master: its OperatingStateKind)
    std::uint32_t flags = 0;  // a node's NODE_FLAG_* bits
  };
  std::vector<ForceSample> forces;
  /// The rendered force of every status sample: (raw time s, status seq, F).
  struct StatusForce {
    double t;
    std::uint64_t seq;
    std::array<double, 3> f;
    std::uint32_t sources = 0;  // the per-source state of this status
    std::array<std::uint32_t, common::msg::kMaxForceSources> id{};
    std::array<float, common::msg::kMaxForceSources> weight{};
    std::array<common::msg::SourceMode, common::msg::kMaxForceSources> mode{};
    double tension_min = 0, tension_max = 0;  // this status' cables (ENABLED only; else 0)
    std::uint64_t skipped = 0;                // the master's skipped periods so far
  };
  std::vector<StatusForce> status_forces;

  /// Sample times are seconds since `epoch`; the session's start (the master's first cycle)
  /// is estimated from every status as its arrival minus the master's cycles so far: the
  /// earliest estimate (the least delayed status) wins.
  Clock::time_point epoch = Clock::now();
  [[nodiscard]] double raw(Clock::time_point now) const {
    return std::chrono::duration<double>(now - epoch).count();
  }
  /// Session time of a raw sample time.
  [[nodiscard]] double session(double raw_s) const {
    return raw_s - std::chrono::duration<double>(first_status - epoch).count();
  }

  /// A DeviceStatus arrived at `now` (takes the lock).
  void on_device_status(const common::msg::DeviceStatus& s, Clock::time_point now);
  /// A NodeStatus of `prefix` arrived at `now` (takes the lock).
  void on_node_status(const std::string& prefix, const common::msg::NodeStatus& s,
                      Clock::time_point now);
};

/// One participant of the launcher, reading <device>/status and each prefix's
/// <prefix>/status into `monitor` (which must outlive it). Throws when DDS cannot start.
class StatusReaders {
 public:
  StatusReaders(const std::string& profile, std::uint32_t domain, const std::string& device,
                const std::vector<std::string>& node_prefixes, Monitor& monitor);
  ~StatusReaders();
  StatusReaders(const StatusReaders&) = delete;
  StatusReaders& operator=(const StatusReaders&) = delete;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cdhd::system
