#pragma once
// The plain messages (cdhd/common/messages.hpp) as JSON, each key carrying its unit (SI:
// m, rad, N, N*m, s, ns): what `cdhd topic echo` prints, one line per sample, and the
// monitor's stream reuses. Header-only: the includer links nlohmann_json.

#include <array>
#include <cdhd/common/messages.hpp>
#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>

namespace cdhd::common::msg_json {

using Json = nlohmann::ordered_json;
namespace msg = cdhd::common::msg;

template <std::size_t N>
Json arr(const std::array<double, N>& a) {
  Json j = Json::array();
  for (double v : a) j.push_back(v);
  return j;
}

inline void header(Json& j, const msg::SampleHeader& h) {
  j["seq"] = h.seq;
  j["stamp_ns"] = h.stamp_ns;
}

inline Json wrench7(const msg::Wrench7& w) {
  return Json{{"force_n", Json::array({w[0], w[1], w[2]})},
              {"moment_nm", Json::array({w[3], w[4], w[5]})},
              {"grasp_moment_nm", w[6]}};
}

inline Json to_json(const msg::PoseGrasp& p) {
  Json j;
  header(j, p.header);
  j["device_id"] = p.device_id;
  j["position_m"] = arr(p.position);
  j["orientation_wxyz"] = arr(p.orientation);
  j["linear_velocity_m_s"] = arr(p.linear_velocity);
  j["angular_velocity_rad_s"] = arr(p.angular_velocity);
  j["grasp_rad"] = p.grasp;
  j["grasp_rate_rad_s"] = p.grasp_rate;
  j["buttons"] = p.buttons;
  return j;
}

inline Json to_json(const msg::ForceCommand& c) {
  Json j;
  header(j, c.header);
  j["source_id"] = c.source_id;
  j["pose_seq"] = c.pose_seq;
  j["pose_stamp_ns"] = c.pose_stamp_ns;
  j["origin_stamp_ns"] = c.origin_stamp_ns;
  j["force_n"] = arr(c.force);
  j["torque_nm"] = arr(c.torque);
  j["grasp_moment_nm"] = c.grasp_moment;
  return j;
}

inline Json to_json(const msg::ContactSet& s) {
  Json j;
  header(j, s.header);
  j["source_id"] = s.source_id;
  j["count"] = s.count;
  Json contacts = Json::array();
  for (std::size_t i = 0; i < s.count && i < s.contacts.size(); ++i) {
    const msg::Contact& c = s.contacts[i];
    contacts.push_back(Json{{"object_id", c.object_id},
                            {"point_m", arr(c.point)},
                            {"normal", arr(c.normal)},
                            {"depth_m", c.depth},
                            {"force_n", arr(c.force)}});
  }
  j["contacts"] = contacts;
  return j;
}

inline Json to_json(const msg::RobotPose& p) {
  Json j;
  header(j, p.header);
  j["robot_id"] = p.robot_id;
  j["position_m"] = arr(p.position);
  j["orientation_wxyz"] = arr(p.orientation);
  j["jaw_rad"] = p.jaw;
  j["command_seq"] = p.command_seq;
  j["command_stamp_ns"] = p.command_stamp_ns;
  return j;
}

inline Json to_json(const msg::RobotWrench& w) {
  Json j;
  header(j, w.header);
  j["robot_id"] = w.robot_id;
  j["force_n"] = arr(w.force);
  j["torque_nm"] = arr(w.torque);
  j["jaw_effort_nm"] = w.jaw_effort;
  j["command_seq"] = w.command_seq;
  j["command_stamp_ns"] = w.command_stamp_ns;
  return j;
}

inline Json to_json(const msg::LoopTiming& t) {
  return Json{{"rate_hz", t.rate_hz},
              {"cycles", t.cycles},
              {"overruns", t.overruns},
              {"skipped_periods", t.skipped_periods},
              {"period_jitter_p50_us", t.period_jitter_p50_us},
              {"period_jitter_p99_us", t.period_jitter_p99_us},
              {"period_jitter_max_us", t.period_jitter_max_us},
              {"cycle_time_max_us", t.cycle_time_max_us}};
}

inline Json to_json(const msg::LoopCounters& c) {
  return Json{{"cycles", c.cycles},
              {"poses", c.poses},
              {"rejected_samples", c.rejected_samples},
              {"deadline_misses", c.deadline_misses},
              {"liveliness_lost", c.liveliness_lost},
              {"scaled_cycles", c.scaled_cycles},
              {"dpk_cold", c.dpk_cold},
              {"dpk_failures", c.dpk_failures},
              {"distribution_failures", c.distribution_failures},
              {"encoder_faults", c.encoder_faults},
              {"device_faults", c.device_faults},
              {"device_write_errors", c.device_write_errors},
              {"transitions", c.transitions},
              {"commands", c.commands},
              {"commands_refused", c.commands_refused},
              {"stalls", c.stalls},
              {"events_dropped", c.events_dropped},
              {"refused_unknown_instances", c.refused_unknown_instances}};
}

inline Json to_json(const msg::DeviceStatus& s) {
  Json j;
  header(j, s.header);
  j["device_id"] = s.device_id;
  j["state"] = msg::to_string(s.state);
  j["reason"] = msg::to_string(s.reason);
  j["device_faults"] = s.device_faults;
  j["cable_lengths_m"] = arr(s.cable_lengths);
  j["tensions_n"] = arr(s.tensions);
  j["force_scale"] = s.force_scale;
  j["wrench"] = wrench7(s.wrench);
  j["requested"] = wrench7(s.requested);
  j["dpk_iterations"] = s.dpk_iterations;
  j["dpk_residual_m"] = s.dpk_residual;
  Json sources = Json::array();
  for (std::size_t i = 0; i < s.source_count && i < s.sources.size(); ++i) {
    const msg::SourceState& q = s.sources[i];
    sources.push_back(Json{{"source_id", q.source_id},
                           {"mode", msg::to_string(q.mode)},
                           {"weight", q.weight},
                           {"received", q.received},
                           {"accepted", q.accepted},
                           {"rejected", q.rejected},
                           {"superseded", q.superseded},
                           {"lost", q.lost},
                           {"deadline_missed", q.deadline_missed},
                           {"writer_restarts", q.writer_restarts},
                           {"competing", q.competing},
                           {"round_trip_us", q.round_trip_us}});
  }
  j["sources"] = sources;
  j["timing"] = to_json(s.timing);
  j["counters"] = to_json(s.counters);
  return j;
}

inline Json to_json(const msg::OperatingState& s) {
  Json j;
  header(j, s.header);
  j["device_id"] = s.device_id;
  j["state"] = msg::to_string(s.state);
  j["homed"] = s.homed;
  j["reason_code"] = msg::to_string(s.reason_code);
  j["reason"] = std::string(s.reason_view());
  j["device_faults"] = s.device_faults;
  j["transitions"] = s.transitions;
  return j;
}

inline Json to_json(const msg::OperatingStateCommand& c) {
  Json j;
  header(j, c.header);
  j["device_id"] = c.device_id;
  j["issuer_id"] = c.issuer_id;
  j["command"] = msg::to_string(c.command);
  return j;
}

/// Names of the NodeStatus::flags bits set in `flags` ("following", "clutched", ...), in bit
/// order; a bit without a name as "bit<N>".
inline Json node_flag_names(std::uint32_t flags) {
  static constexpr std::pair<std::uint32_t, const char*> kNames[] = {
      {msg::kNodeFollowing, "following"}, {msg::kNodeClutched, "clutched"},
      {msg::kNodeAligning, "aligning"},   {msg::kNodeInContact, "in_contact"},
      {msg::kNodeGrasping, "grasping"},   {msg::kNodeMasterLost, "master_lost"},
      {msg::kNodePeerLost, "peer_lost"},
  };
  Json names = Json::array();
  for (std::uint32_t bit = 0; bit < 32; ++bit) {
    const std::uint32_t mask = std::uint32_t{1} << bit;
    if ((flags & mask) == 0) continue;
    const char* name = nullptr;
    for (const auto& [b, n] : kNames) {
      if (b == mask) name = n;
    }
    names.push_back(name != nullptr ? std::string(name) : "bit" + std::to_string(bit));
  }
  return names;
}

/// NodeStatus: `flags` the raw bits, `flag_names` the same bits by name. The monitor's
/// stream serves this object for each node (docs/monitor.md).
inline Json to_json(const msg::NodeStatus& s) {
  Json j;
  header(j, s.header);
  j["node_id"] = s.node_id;
  j["kind"] = msg::to_string(s.kind);
  j["state"] = msg::to_string(s.state);
  j["flags"] = s.flags;
  j["flag_names"] = node_flag_names(s.flags);
  j["cycles"] = s.cycles;
  j["overruns"] = s.overruns;
  j["received"] = s.received;
  j["lost"] = s.lost;
  j["rejected"] = s.rejected;
  j["deadline_missed"] = s.deadline_missed;
  j["round_trip_p50_us"] = s.round_trip_p50_us;
  j["round_trip_p99_us"] = s.round_trip_p99_us;
  j["force_n"] = arr(s.force);
  j["grasp_moment_nm"] = s.grasp_moment;
  j["reason"] = std::string(s.reason_view());
  return j;
}

}  // namespace cdhd::common::msg_json
