#include "cdhd/system/monitor.hpp"

#include <algorithm>
#include <cmath>

#include "cdhd/common/dds.hpp"
#include "cdhd/common/dds_cli.hpp"
#include "cdhd/common/topics.hpp"

namespace cdhd::system {

namespace msg = common::msg;
namespace topics = common::topics;

double force_norm(const msg::Wrench7& w) {
  return std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
}

double norm3(const msg::Vec3& v) {
  return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

namespace {

/// The cables' range of an ENABLED status: the active cables and the passive ones with a
/// tension (a passive cable not distributed reads 0); {1e300, -1e300} when none.
std::pair<double, double> tension_range(const msg::DeviceStatus& s) {
  double lo = 1e300, hi = -1e300;
  for (std::size_t j = 0; j < s.tensions.size(); ++j) {
    const double t = s.tensions[j];
    if (j >= msg::kActiveCables && t == 0.0) continue;  // passive: not distributed
    lo = std::min(lo, t);
    hi = std::max(hi, t);
  }
  return {lo, hi};
}

}  // namespace

void Monitor::on_device_status(const msg::DeviceStatus& s, Clock::time_point now) {
  std::lock_guard<std::mutex> lock(m);
  const double rate = s.timing.rate_hz > 0.0 ? s.timing.rate_hz : 1000.0;
  const auto since_start =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(
          static_cast<double>(s.timing.cycles + s.timing.skipped_periods) / rate));
  const Clock::time_point start = now - since_start;
  if (!have_status || start < first_status) first_status = start;
  have_status = true;
  last = s;
  last_at = now;
  ++statuses;
  for (std::uint32_t i = 0; i < s.source_count && i < s.sources.size(); ++i) {
    const msg::SourceState& src = s.sources[i];
    if (src.round_trip_us > 0.0 && src.mode == msg::SourceMode::kActive) {
      tick_rtt_us[src.source_id].push_back(src.round_trip_us);
    }
  }
  const double f = force_norm(s.wrench);
  tick_force_max = std::max(tick_force_max, f);
  forces.push_back({raw(now), "master", f, std::abs(s.wrench[6])});
  StatusForce sf{raw(now), s.header.seq, {s.wrench[0], s.wrench[1], s.wrench[2]}};
  sf.skipped = s.timing.skipped_periods;
  sf.sources = std::min<std::uint32_t>(s.source_count, msg::kMaxForceSources);
  for (std::uint32_t i = 0; i < sf.sources; ++i) {
    sf.id[i] = s.sources[i].source_id;
    sf.weight[i] = static_cast<float>(s.sources[i].weight);
    sf.mode[i] = s.sources[i].mode;
  }
  if (s.state == msg::OperatingStateKind::kEnabled) {
    const auto [lo, hi] = tension_range(s);
    tick_tension_min = std::min(tick_tension_min, lo);
    tick_tension_max = std::max(tick_tension_max, hi);
    run_tension_min = std::min(run_tension_min, lo);
    run_tension_max = std::max(run_tension_max, hi);
    if (lo <= hi) {
      sf.tension_min = lo;
      sf.tension_max = hi;
    }
  }
  status_forces.push_back(sf);
}

void Monitor::on_node_status(const std::string& prefix, const msg::NodeStatus& s,
                             Clock::time_point now) {
  std::lock_guard<std::mutex> lock(m);
  nodes[prefix] = s;
  node_seen[prefix] = now;
  ++node_samples[prefix];
  if (have_status) {
    forces.push_back({raw(now), prefix, norm3(s.force), std::abs(s.grasp_moment),
                      static_cast<std::uint32_t>(s.state), s.flags});
  }
}

struct StatusReaders::Impl {
  std::unique_ptr<common::Participant> participant;
  std::unique_ptr<common::Reader<cdhd::DeviceStatus>> status;
  std::vector<std::unique_ptr<common::Reader<cdhd::NodeStatus>>> nodes;
};

StatusReaders::StatusReaders(const std::string& profile, std::uint32_t domain,
                             const std::string& device,
                             const std::vector<std::string>& node_prefixes, Monitor& monitor)
    : impl_(std::make_unique<Impl>()) {
  common::DdsCli cli;
  cli.profile = profile;
  cli.domain = domain;
  impl_->participant =
      std::make_unique<common::Participant>(common::participant_options(cli, "cdhd-launch"));
  common::ReaderOptions<cdhd::DeviceStatus> so;
  so.on_sample = [&monitor](const msg::DeviceStatus& s, std::size_t) {
    monitor.on_device_status(s, Clock::now());
  };
  impl_->status = std::make_unique<common::Reader<cdhd::DeviceStatus>>(
      *impl_->participant, topics::topic_name(device, topics::kStatus),
      topics::kStatus.reader_profile, so);
  for (const std::string& prefix : node_prefixes) {
    common::ReaderOptions<cdhd::NodeStatus> no;
    no.on_sample = [&monitor, prefix](const msg::NodeStatus& s, std::size_t) {
      monitor.on_node_status(prefix, s, Clock::now());
    };
    impl_->nodes.push_back(std::make_unique<common::Reader<cdhd::NodeStatus>>(
        *impl_->participant, topics::topic_name(prefix, topics::kNodeStatus),
        topics::kNodeStatus.reader_profile, no));
  }
}

StatusReaders::~StatusReaders() {
  if (!impl_) return;
  impl_->nodes.clear();  // the readers before their participant
  impl_->status.reset();
  impl_->participant.reset();
}

}  // namespace cdhd::system
