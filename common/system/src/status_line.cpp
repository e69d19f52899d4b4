#include "cdhd/system/status_line.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "cdhd/common/sample_stats.hpp"

namespace cdhd::system {

namespace msg = common::msg;
using json = nlohmann::json;

NodeNames NodeNames::of(const std::vector<std::unique_ptr<SupervisedNode>>& nodes) {
  NodeNames n;
  for (const auto& node : nodes) {
    if (!node->spec.status.empty()) n.of_prefix[node->spec.status] = node->spec.name;
    if (node->spec.kind == "source") n.of_source[node->spec.source_id] = node->spec.name;
  }
  return n;
}

std::string NodeNames::source(std::uint32_t id) const {
  const auto it = of_source.find(id);
  return it != of_source.end() ? it->second : "id" + std::to_string(id);
}

std::string NodeNames::prefix(const std::string& p) const {
  const auto it = of_prefix.find(p);
  return it != of_prefix.end() ? it->second : p;
}

StatusLine::StatusLine(NodeNames names, std::function<bool(const std::string&)> excused)
    : names_(std::move(names)), excused_(std::move(excused)) {}

std::string StatusLine::sources_part(Monitor& mon, json& jl, std::uint64_t& lost_total) {
  const msg::DeviceStatus& st = mon.last;
  std::string out;
  for (std::uint32_t i = 0; i < st.source_count && mon.have_status; ++i) {
    const msg::SourceState& s = st.sources[i];
    const std::string name = names_.source(s.source_id);
    const msg::SourceState prev =
        prev_sources_.count(s.source_id) ? prev_sources_[s.source_id] : msg::SourceState{};
    const std::uint64_t acc = s.accepted - std::min(prev.accepted, s.accepted);
    const std::uint64_t miss =
        s.deadline_missed - std::min(prev.deadline_missed, s.deadline_missed);
    const std::uint64_t lost = s.lost - std::min(prev.lost, s.lost);
    lost_total += lost;
    std::vector<double>& r = mon.tick_rtt_us[s.source_id];
    std::sort(r.begin(), r.end());
    const double p50 = common::sorted_percentile(r, 0.5), p99 = common::sorted_percentile(r, 0.99);
    char buf[160];
    std::snprintf(buf, sizeof buf, " | %s %4llu/s w%.1f rtt %.0f/%.0f us miss %llu", name.c_str(),
                  static_cast<unsigned long long>(acc), s.weight, p50, p99,
                  static_cast<unsigned long long>(miss));
    out += buf;
    jl["sources"][name] = {{"rate", acc},       {"weight", s.weight},      {"rtt_p50_us", p50},
                           {"rtt_p99_us", p99}, {"deadline_missed", miss}, {"lost", lost}};
    r.clear();
    if (names_.of_source.count(s.source_id) != 0) {
      const std::string key = "master <- " + name + " servo_cf";
      StreamBudget& b = streams_[key];
      b.stream = key;
      if (excused_(name)) {
        b.excused_missed += miss;
      } else {
        b.samples += acc;
        b.missed += miss;
        b.lost += lost;
        b.counted = true;
      }
    }
    prev_sources_[s.source_id] = s;
  }
  return out;
}

std::string StatusLine::nodes_part(Monitor& mon, json& jl, std::uint64_t& lost_total) {
  std::string out;
  for (const auto& [prefix, ns] : mon.nodes) {
    const std::string name = names_.prefix(prefix);
    msg::NodeStatus prev = prev_nodes_.count(prefix) ? prev_nodes_[prefix] : msg::NodeStatus{};
    if (ns.received < prev.received || ns.cycles < prev.cycles)
      prev = msg::NodeStatus{};  // restarted
    const std::uint64_t rx = ns.received - prev.received;
    const std::uint64_t miss =
        ns.deadline_missed - std::min(prev.deadline_missed, ns.deadline_missed);
    const std::uint64_t lost = ns.lost - std::min(prev.lost, ns.lost);
    lost_total += lost;
    char buf[160];
    std::snprintf(buf, sizeof buf, " | %s %s rx %llu/s miss %llu", name.c_str(),
                  std::string(msg::to_string(ns.state)).c_str(),
                  static_cast<unsigned long long>(rx), static_cast<unsigned long long>(miss));
    out += buf;
    jl["nodes"][name] = {{"state", std::string(msg::to_string(ns.state))},
                         {"received", rx},
                         {"deadline_missed", miss},
                         {"lost", lost},
                         {"force_n", norm3(ns.force)}};
    StreamBudget& b = streams_[name + " inputs"];
    b.stream = name + " inputs";
    b.check_lost = false;
    if (excused_(name)) {
      b.excused_missed += miss;
    } else if (prev_nodes_.count(prefix)) {
      b.samples += rx;
      b.missed += miss;
      b.lost += lost;
      b.counted = true;
    }
    prev_nodes_[prefix] = ns;
  }
  return out;
}

std::string StatusLine::tick(double session_s, Monitor& mon,
                             const std::vector<std::unique_ptr<SupervisedNode>>& nodes) {
  const msg::DeviceStatus& st = mon.last;
  json jl = {{"t_s", std::round(session_s)}};
  char head[96];
  std::snprintf(head, sizeof head, "[%3.0f s] %-8s poses %4llu/s", session_s,
                mon.have_status ? std::string(msg::to_string(st.state)).c_str() : "-",
                static_cast<unsigned long long>(st.counters.poses -
                                                std::min(prev_poses_, st.counters.poses)));
  prev_poses_ = st.counters.poses;
  jl["poses"] = st.counters.poses;
  jl["state"] = mon.have_status ? std::string(msg::to_string(st.state)) : std::string("-");
  std::uint64_t lost_total = 0;
  std::string line = head;
  line += sources_part(mon, jl, lost_total);
  line += nodes_part(mon, jl, lost_total);
  const double t_lo = mon.tick_tension_min < 1e299 ? mon.tick_tension_min : 0.0;
  const double t_hi = mon.tick_tension_max > -1e299 ? mon.tick_tension_max : 0.0;
  char tail[160];
  std::snprintf(tail, sizeof tail, " | lost %llu | F %.2f N | T %.2f..%.2f N",
                static_cast<unsigned long long>(lost_total), force_norm(st.wrench), t_lo, t_hi);
  line += tail;
  jl["lost"] = lost_total;
  jl["force_n"] = force_norm(st.wrench);
  jl["force_max_n"] = mon.tick_force_max;
  jl["tension_min_n"] = t_lo;
  jl["tension_max_n"] = t_hi;
  for (const auto& n : nodes) {
    if (n->child.running()) jl["rss_kb"][n->spec.name] = rss_kb(n->child.pid());
  }
  mon.tick_tension_min = 1e300;
  mon.tick_tension_max = -1e300;
  mon.tick_force_max = 0.0;
  lines_.push_back(std::move(jl));
  return line;
}

}  // namespace cdhd::system
