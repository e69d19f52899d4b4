// The monitor's model of the running system and its JSON stream format (docs/monitor.md).
#include "cdhd/remote/monitor_state.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cdhd/common/errors.hpp>
#include <cdhd/common/msg_json.hpp>
#include <cdhd/common/units.hpp>
#include <cdhd/device/model.hpp>
#include <cmath>

namespace cdhd::remote {

namespace msg = common::msg;
using nlohmann::json;

namespace {

using common::units::m_to_mm;
using common::units::mm_to_m;

double ns_to_s(std::int64_t ns) {
  return 1e-9 * static_cast<double>(ns);
}

template <std::size_t N>
bool all_finite(const std::array<double, N>& a) {
  return std::all_of(a.begin(), a.end(), [](double v) { return std::isfinite(v); });
}

// A message as every tool prints it (msg_json.hpp), to which the monitor adds its own keys.
template <typename T>
json message_json(const T& m) {
  return json(common::msg_json::to_json(m));
}

json vec_json(const Eigen::Vector3d& v) {
  return json::array({v.x(), v.y(), v.z()});
}

// NaN (an empty window) as null, as JSON has no NaN.
json num(double v) {
  return std::isfinite(v) ? json(v) : json(nullptr);
}

// "Q1".."Q8", "C1".."C6" for a 0-based index.
std::string point_name(char kind, int index) {
  std::string s(1, kind);
  s += std::to_string(index + 1);
  return s;
}

json extremes_json(const Extremes& e) {
  return json{{"min", num(e.min)}, {"max", num(e.max)}, {"last", num(e.last)}, {"n", e.count}};
}

// The entries of `log` added since the last frame (of `total` ever added, `sent` already
// sent: the log keeps the newest only), each as `to_json` writes it; all are sent after.
template <typename Entry, typename ToJson>
json added_since_last_frame(const std::deque<Entry>& log, std::uint64_t total, std::uint64_t& sent,
                            const ToJson& to_json) {
  json added = json::array();
  const std::uint64_t n_new = std::min<std::uint64_t>(total - sent, log.size());
  for (std::size_t i = log.size() - n_new; i < log.size(); ++i) added.push_back(to_json(log[i]));
  sent = total;
  return added;
}

}  // namespace

void MonitorConfig::validate() const {
  using common::ConfigError;
  if (device.empty()) throw ConfigError("monitor.device", "empty topic prefix");
  common::require_range("monitor.display_rate_hz", display_rate_hz, 1.0, 120.0);
  common::require_positive("monitor.pose_stale_s", pose_stale_s);
  common::require_positive("monitor.status_stale_s", status_stale_s);
  common::require_positive("monitor.node_stale_s", node_stale_s);
  if (history_length == 0) throw ConfigError("monitor.history_length", "must be > 0");
  for (const auto& e : environments) {
    if (e.empty()) throw ConfigError("monitor.environments", "empty name");
  }
  for (const auto& n : nodes) {
    if (n.empty()) throw ConfigError("monitor.nodes", "empty name");
    // <node>/status would be the device's DeviceStatus topic, of another type.
    if (n == device) {
      throw ConfigError("monitor.nodes",
                        "'" + n + "' is the device name (its status is a DeviceStatus)");
    }
  }
  if (environments.size() > 16) throw ConfigError("monitor.environments", "more than 16");
  if (nodes.size() > 16) throw ConfigError("monitor.nodes", "more than 16");
}

std::uint32_t MonitorConfig::effective_device_id() const noexcept {
  return device_id != 0 ? device_id : msg::device_id_for(device);
}

MonitorState::MonitorState(MonitorConfig config, const device::Geometry* geometry,
                           std::int64_t start_ns)
    : config_(std::move(config)),
      device_id_(config_.effective_device_id()),
      geometry_(geometry),
      start_ns_(start_ns) {
  config_.validate();
  contacts_.resize(config_.environments.size());
  nodes_.resize(config_.nodes.size());
}

double MonitorState::seconds(std::int64_t t_ns) const noexcept {
  return ns_to_s(t_ns - start_ns_);
}

void MonitorState::add_pose(const msg::PoseGrasp& pose, std::int64_t rx_ns) {
  if (pose.device_id != device_id_) {
    ++foreign_["measured_cp"];
    return;
  }
  if (!all_finite(pose.position) || !all_finite(pose.orientation) || !std::isfinite(pose.grasp)) {
    reject("measured_cp");
    return;
  }
  pose_ = pose;
  pose_rx_ns_ = rx_ns;
  ++poses_;
  const double v[] = {pose.position[0], pose.position[1], pose.position[2], pose.grasp};
  pose_window_.add(v);
}

MonitorState::SourceTrack* MonitorState::source_track(std::uint32_t id) {
  for (auto& s : sources_) {
    if (s.id == id) return &s;
  }
  if (sources_.size() >= kMaxSources) {
    ++sources_overflow_;
    return nullptr;
  }
  sources_.push_back(SourceTrack{});
  sources_.back().id = id;
  return &sources_.back();
}

MonitorState::ForceTrack* MonitorState::force_track(std::uint32_t id) {
  for (auto& f : forces_) {
    if (f.id == id) return &f;
  }
  if (forces_.size() >= kMaxSources) {
    ++sources_overflow_;
    return nullptr;
  }
  forces_.push_back(ForceTrack{});
  forces_.back().id = id;
  return &forces_.back();
}

void MonitorState::add_status(const msg::DeviceStatus& status, std::int64_t rx_ns) {
  if (status.device_id != device_id_) {
    ++foreign_["status"];
    return;
  }
  // The passive tensions t9..t18 are NaN while the master holds pretension without a solved
  // pose (not computed); the motor cables' are always set.
  const auto active_end = status.tensions.begin() + msg::kActiveCables;
  if (!std::all_of(status.tensions.begin(), active_end,
                   [](double t) { return std::isfinite(t); }) ||
      !all_finite(status.wrench) || status.source_count > msg::kMaxForceSources) {
    reject("status");
    return;
  }
  status_ = status;
  status_rx_ns_ = rx_ns;
  ++status_samples_;
  tension_window_.add(status.tensions);  // (a NaN is counted as such per cable)
  double lo = status.tensions[0], hi = lo;
  for (const double t : status.tensions) {
    if (!std::isfinite(t)) continue;
    lo = std::min(lo, t);
    hi = std::max(hi, t);
  }
  tension_min_window_.add(lo);
  tension_max_window_.add(hi);
  for (std::uint32_t i = 0; i < status.source_count; ++i) {
    const msg::SourceState& s = status.sources[i];
    SourceTrack* t = source_track(s.source_id);
    if (t == nullptr) continue;
    t->weight.add(s.weight);
    // 0: no round trip measured yet (no answer used).
    if (s.round_trip_us > 0.0) {
      t->round_trip.add(s.round_trip_us);
      t->rtt_1s.add(rx_ns, s.round_trip_us);
    }
  }
}

void MonitorState::set_operating_state(const msg::OperatingState& state, std::int64_t rx_ns) {
  if (state.device_id != device_id_) {
    ++foreign_["operating_state"];
    return;
  }
  const bool changed =
      !state_ || state_->state != state.state || state_->reason_code != state.reason_code ||
      state_->transitions != state.transitions || state_->homed != state.homed ||
      state_->device_faults != state.device_faults || state_->reason_view() != state.reason_view();
  state_ = state;
  state_rx_ns_ = rx_ns;
  if (!changed) return;
  history_.push_back(HistoryEntry{rx_ns, state});
  ++history_total_;
  while (history_.size() > config_.history_length) history_.pop_front();
}

void MonitorState::add_force(const msg::ForceCommand& force, std::int64_t rx_ns) {
  if (!all_finite(force.force) || !all_finite(force.torque) || !std::isfinite(force.grasp_moment)) {
    reject("servo_cf");
    return;
  }
  ForceTrack* t = force_track(force.source_id);
  if (t == nullptr) return;
  t->last = force;
  t->rx_ns = rx_ns;
  ++t->samples;
  t->norm.add(std::hypot(force.force[0], force.force[1], force.force[2]));
}

void MonitorState::add_contacts(std::size_t env, const msg::ContactSet& contacts,
                                std::int64_t rx_ns) {
  if (env >= contacts_.size()) return;
  bool ok = contacts.count <= msg::kMaxContacts;
  for (std::uint32_t i = 0; ok && i < contacts.count; ++i) {
    const msg::Contact& c = contacts.contacts[i];
    ok = all_finite(c.point) && all_finite(c.normal) && all_finite(c.force) &&
         std::isfinite(c.depth);
  }
  if (!ok) {
    reject("contacts");
    return;
  }
  ContactTrack& t = contacts_[env];
  t.last = contacts;
  t.rx_ns = rx_ns;
  ++t.samples;
  ++t.window;
}

void MonitorState::add_node_status(std::size_t node, const msg::NodeStatus& status,
                                   std::int64_t rx_ns) {
  if (node >= nodes_.size()) return;
  NodeTrack& t = nodes_[node];
  t.last = status;
  t.rx_ns = rx_ns;
  ++t.samples;
}

void MonitorState::add_command(const CommandRecord& record) {
  commands_.push_back(record);
  ++commands_total_;
  while (commands_.size() > config_.history_length) commands_.pop_front();
}

void MonitorState::set_dropped(const std::string& topic, std::uint64_t count) {
  if (count > 0) dropped_[topic] = count;
}

json MonitorState::history_json(const HistoryEntry& e) const {
  json j = message_json(e.state);
  j["t"] = seconds(e.t_ns);
  return j;
}

json MonitorState::command_json(const CommandRecord& c) const {
  return json{{"t", seconds(c.t_ns)}, {"wall_ns", c.wall_ns},   {"command", c.command},
              {"remote", c.remote},   {"accepted", c.accepted}, {"detail", c.detail}};
}

json MonitorState::points_json() const {
  if (geometry_ == nullptr) return json{{"ok", false}, {"error", "no geometry loaded"}};
  if (!pose_) return json{{"ok", false}, {"error", "no pose yet"}};
  const msg::PoseGrasp& p = *pose_;
  const Eigen::Quaterniond q(p.orientation[0], p.orientation[1], p.orientation[2],
                             p.orientation[3]);
  if (q.norm() < 1e-9) return json{{"ok", false}, {"error", "zero quaternion"}};
  const Eigen::AngleAxisd aa(q.normalized());
  device::Vec7 pose;
  pose << m_to_mm(p.position[0]), m_to_mm(p.position[1]), m_to_mm(p.position[2]),
      aa.axis() * aa.angle(), p.grasp;
  device::IpkResult k;
  const device::Status s = device::ipk(*geometry_, pose, k);
  if (s != device::Status::kOk) {
    return json{{"ok", false}, {"error", std::string("IPK: ") + device::to_string(s)}};
  }
  json c = json::array();
  for (int i = 0; i < 6; ++i) c.push_back(vec_json(mm_to_m(k.world.col(i))));
  json axes = json::array();  // platform frame axes X, Y, Z (unit, world frame)
  for (int i = 0; i < 3; ++i) axes.push_back(vec_json(k.R.col(i)));
  json lengths = json::array();
  for (int i = 0; i < 8; ++i) lengths.push_back(mm_to_m(k.q[i]));
  return json{{"ok", true}, {"C", c}, {"axes", axes}, {"q", lengths}};
}

json MonitorState::frame(std::int64_t now_ns) {
  json f;
  f["type"] = "frame";
  f["version"] = kMonitorStreamVersion;
  f["seq"] = ++frames_;
  f["t"] = seconds(now_ns);
  f["pose"] = pose_frame(now_ns);
  f["points"] = points_json();
  f["status"] = status_frame(now_ns);
  f["operating_state"] = operating_state_frame(now_ns);
  f["history_new"] =
      added_since_last_frame(history_, history_total_, history_total_sent_,
                             [this](const HistoryEntry& e) { return history_json(e); });
  f["forces"] = forces_frame(now_ns);
  f["contacts"] = contacts_frame(now_ns);
  f["nodes"] = nodes_frame(now_ns);
  f["commands_new"] =
      added_since_last_frame(commands_, commands_total_, commands_total_sent_,
                             [this](const CommandRecord& c) { return command_json(c); });
  f["monitor"] = {{"clients", clients_},
                  {"rejected", rejected_},
                  {"foreign", foreign_},
                  {"dropped", dropped_},
                  {"sources_overflow", sources_overflow_}};
  return f;
}

json MonitorState::pose_frame(std::int64_t now_ns) {
  const std::vector<Extremes> w = pose_window_.take();
  json j = pose_ ? message_json(*pose_) : json::object();
  j["seen"] = pose_.has_value();
  j["samples"] = w[0].count;
  j["total"] = poses_;
  if (!pose_) {
    j["fresh"] = false;
    return j;
  }
  const double age = ns_to_s(now_ns - pose_rx_ns_);
  j["age_s"] = age;
  j["fresh"] = age <= config_.pose_stale_s;
  j["clutch"] = (pose_->buttons & msg::kButtonClutch) != 0;
  j["presence"] = (pose_->buttons & msg::kButtonPresence) != 0;
  if (!w[0].empty()) {
    j["min"] = {{"position_m", {w[0].min, w[1].min, w[2].min}}, {"grasp_rad", w[3].min}};
    j["max"] = {{"position_m", {w[0].max, w[1].max, w[2].max}}, {"grasp_rad", w[3].max}};
  }
  return j;
}

json MonitorState::status_frame(std::int64_t now_ns) {
  const std::vector<Extremes> t = tension_window_.take();
  json j = status_ ? message_json(*status_) : json::object();
  j["seen"] = status_.has_value();
  j["samples"] = tension_min_window_.count;
  j["total"] = status_samples_;
  if (status_) {
    const msg::DeviceStatus& s = *status_;
    const double age = ns_to_s(now_ns - status_rx_ns_);
    j["age_s"] = age;
    j["fresh"] = age <= config_.status_stale_s;
    json tmin = json::array(), tmax = json::array();
    for (const Extremes& e : t) {
      tmin.push_back(num(e.empty() ? e.last : e.min));
      tmax.push_back(num(e.empty() ? e.last : e.max));
    }
    if (!t[0].empty()) {
      j["tensions_min_n"] = std::move(tmin);
      j["tensions_max_n"] = std::move(tmax);
    }
    j["tension_min_n"] = extremes_json(tension_min_window_);
    j["tension_max_n"] = extremes_json(tension_max_window_);
    json& sources = j["sources"];  // the status's valid entries, in order
    for (std::uint32_t i = 0; i < s.source_count; ++i) {
      const msg::SourceState& src = s.sources[i];
      json& js = sources[i];
      if (SourceTrack* tr = source_track(src.source_id)) {
        js["weight_window"] = extremes_json(tr->weight);
        js["round_trip_window_us"] = extremes_json(tr->round_trip);
        const double qs[] = {0.5, 0.99};
        const std::vector<double> p = tr->rtt_1s.percentiles(now_ns, qs);
        js["round_trip_1s_us"] = {{"p50", num(p[0])}, {"p99", num(p[1])}, {"n", tr->rtt_1s.size()}};
      }
    }
  } else {
    j["fresh"] = false;
  }
  for (SourceTrack& tr : sources_) tr.weight = tr.round_trip = Extremes{};
  tension_min_window_ = tension_max_window_ = Extremes{};
  return j;
}

json MonitorState::operating_state_frame(std::int64_t now_ns) const {
  json j = state_ ? message_json(*state_) : json::object();
  j["seen"] = state_.has_value();
  if (state_) j["age_s"] = ns_to_s(now_ns - state_rx_ns_);
  return j;
}

json MonitorState::forces_frame(std::int64_t now_ns) {
  json arr = json::array();
  for (ForceTrack& t : forces_) {
    const double age = ns_to_s(now_ns - t.rx_ns);
    json j = message_json(t.last);
    j["samples"] = t.norm.count;
    j["total"] = t.samples;
    j["age_s"] = age;
    j["fresh"] = age <= config_.pose_stale_s;
    j["force_norm_n"] = extremes_json(t.norm);
    t.norm = Extremes{};
    arr.push_back(std::move(j));
  }
  return arr;
}

json MonitorState::contacts_frame(std::int64_t now_ns) {
  json arr = json::array();
  for (std::size_t e = 0; e < contacts_.size(); ++e) {
    ContactTrack& t = contacts_[e];
    json j = t.last ? message_json(*t.last) : json::object();
    j["env"] = config_.environments[e];
    j["seen"] = t.last.has_value();
    j["samples"] = t.window;
    j["total"] = t.samples;
    t.window = 0;
    if (t.last) {
      const double age = ns_to_s(now_ns - t.rx_ns);
      j["age_s"] = age;
      j["fresh"] = age <= config_.pose_stale_s;
    } else {
      j["fresh"] = false;
      j["contacts"] = json::array();
    }
    arr.push_back(std::move(j));
  }
  return arr;
}

json MonitorState::nodes_frame(std::int64_t now_ns) const {
  json arr = json::array();
  for (std::size_t n = 0; n < nodes_.size(); ++n) {
    const NodeTrack& t = nodes_[n];
    json j = t.last ? message_json(*t.last) : json::object();
    j["name"] = config_.nodes[n];
    j["seen"] = t.last.has_value();
    j["total"] = t.samples;
    if (t.last) {
      const double age = ns_to_s(now_ns - t.rx_ns);
      j["age_s"] = age;
      j["fresh"] = age <= config_.node_stale_s;
    } else {
      j["fresh"] = false;
    }
    arr.push_back(std::move(j));
  }
  return arr;
}

json MonitorState::hello(std::int64_t now_ns) const {
  json h;
  h["type"] = "hello";
  h["version"] = kMonitorStreamVersion;
  h["t"] = seconds(now_ns);
  h["device"] = config_.device;
  h["device_id"] = device_id_;
  h["display_rate_hz"] = config_.display_rate_hz;
  h["environments"] = config_.environments;
  h["nodes"] = config_.nodes;
  if (geometry_ != nullptr) {
    const device::Geometry& g = *geometry_;
    const device::GeometrySpec& s = g.spec();
    json anchors = json::array();
    for (int j = 0; j < 8; ++j) anchors.push_back(vec_json(mm_to_m(g.anchor(j))));
    // Each cable as its two ends: "Q1".."Q8" (frame points) or "C1".."C6" (platform points).
    json cables = json::array();
    const auto& table = device::cable_table();
    for (std::size_t i = 0; i < table.size(); ++i) {
      const device::CableEnds& e = table[i];
      const std::string a = e.a < 0 ? point_name('Q', e.anchor) : point_name('C', e.a);
      const std::string b = point_name('C', e.b);
      cables.push_back({{"index", i + 1}, {"active", i < 8}, {"from", a}, {"to", b}});
    }
    h["geometry"] = {
        {"name", s.name},
        {"anchors", anchors},
        {"cables", cables},
        {"t_min", g.t_min()},
        {"t_max", g.t_max()},
        {"finger_radius", mm_to_m(g.m())},
        {"handle_half_length", mm_to_m(g.h())},
        {"centre", vec_json(mm_to_m(s.centre))},
        {"frame",
         {{"min", vec_json(mm_to_m(s.frame.min))}, {"max", vec_json(mm_to_m(s.frame.max))}}},
        {"rho_range", {s.rho_min, s.rho_max}}};
  } else {
    h["geometry"] = nullptr;
  }
  json hist = json::array();
  for (const HistoryEntry& e : history_) hist.push_back(history_json(e));
  h["history"] = std::move(hist);
  json cmds = json::array();
  for (const CommandRecord& c : commands_) cmds.push_back(command_json(c));
  h["commands"] = std::move(cmds);
  h["commands_need_token"] = true;
  return h;
}

json workspace_mesh_json(const device::VolumeResult& r) {
  json j;
  j["kind"] = "useful";
  j["criterion"] = "physical";
  j["centre"] = vec_json(mm_to_m(r.centre));
  j["seconds"] = r.seconds;
  if (!r.centre_inside) {
    j["status"] = "empty";
    j["message"] = "the design's centre is outside its useful workspace";
    return j;
  }
  json v = json::array();
  for (const device::WorkspaceRay& ray : r.rays) {
    const Eigen::Vector3d p = mm_to_m(ray.point(r.centre));
    v.push_back(vec_json(p));
  }
  j["status"] = "ready";
  j["vertices"] = std::move(v);
  j["triangles"] = r.triangles;
  j["volume_m3"] = common::units::mm3_to_m3(r.volume);
  j["rays_with_gap"] = r.rays_with_gap;
  j["rays_at_limit"] = r.rays_at_limit;
  return j;
}

bool parse_command(const std::string& name, msg::OperatingCommandKind& out) noexcept {
  using K = msg::OperatingCommandKind;
  for (K k : {K::kEnable, K::kDisable, K::kPause, K::kResume, K::kHome, K::kClearFault}) {
    if (name == msg::to_string(k)) {
      out = k;
      return true;
    }
  }
  return false;
}

}  // namespace cdhd::remote
