// The monitor's stream format (docs/monitor.md, "Stream format"): hello and frame messages
// built from fed samples. Checked against the inputs and against the device geometry (the
// points of the live pose must satisfy the design's passive lengths and handle length), not
// against numbers copied from the output.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cdhd/common/errors.hpp>
#include <cdhd/common/msg_json.hpp>
#include <cdhd/device/geometry.hpp>
#include <cdhd/device/model.hpp>
#include <cdhd/remote/monitor_state.hpp>
#include <cmath>
#include <limits>
#include <map>
#include <string>

namespace cdhd::test {
namespace {

namespace msg = common::msg;
using nlohmann::json;
using remote::MonitorConfig;
using remote::MonitorState;

constexpr std::int64_t kStart = 1'000'000'000;
constexpr std::int64_t kMs = 1'000'000;

const device::Geometry& geometry() {
  static const device::Geometry g = device::load_geometry(device::shipped_config("default.yaml"));
  return g;
}

MonitorConfig config() {
  MonitorConfig c;
  c.device = "dev";
  c.environments = {"env"};
  c.nodes = {"mapper", "psm1"};
  return c;
}

msg::PoseGrasp pose_at(const Eigen::Vector3d& x_m, const Eigen::Vector3d& theta, double rho,
                       std::uint64_t seq) {
  msg::PoseGrasp p;
  p.device_id = msg::device_id_for("dev");
  p.header.seq = seq;
  p.position = {x_m.x(), x_m.y(), x_m.z()};
  const double a = theta.norm();
  const Eigen::Quaterniond q =
      a > 0 ? Eigen::Quaterniond(Eigen::AngleAxisd(a, theta / a)) : Eigen::Quaterniond::Identity();
  p.orientation = {q.w(), q.x(), q.y(), q.z()};
  p.grasp = rho;
  p.buttons = msg::kButtonPresence;
  return p;
}

// "C1", "Q8", ... (built piecewise: GCC 12 warns (-Wrestrict) on "C" + std::to_string).
std::string name(char kind, int i) {
  std::string s(1, kind);
  s += std::to_string(i);
  return s;
}

Eigen::Vector3d vec(const json& j) {
  return {j.at(0).get<double>(), j.at(1).get<double>(), j.at(2).get<double>()};
}

// The text the server sends must parse back (the page's JSON.parse).
json round_trip(const json& j) {
  return json::parse(j.dump(-1, ' ', false, json::error_handler_t::replace));
}

TEST(MonitorState, HelloCarriesTheDesignInMetres) {
  MonitorState s(config(), &geometry(), kStart);
  const json h = round_trip(s.hello(kStart));
  EXPECT_EQ(h["type"], "hello");
  EXPECT_EQ(h["version"], remote::kMonitorStreamVersion);
  EXPECT_EQ(h["device"], "dev");
  EXPECT_EQ(h["device_id"], msg::device_id_for("dev"));
  const json& g = h["geometry"];
  ASSERT_EQ(g["anchors"].size(), 8u);
  for (int j = 0; j < 8; ++j) {
    EXPECT_NEAR((vec(g["anchors"][j]) * 1000.0 - geometry().anchor(j)).norm(), 0.0, 1e-9) << j;
  }
  EXPECT_EQ(g["t_min"], geometry().t_min());
  EXPECT_EQ(g["t_max"], geometry().t_max());
  ASSERT_EQ(g["cables"].size(), 18u);
  int active = 0;
  for (const json& c : g["cables"]) {
    const std::string from = c["from"], to = c["to"];
    if (c["active"].get<bool>()) {
      ++active;
      EXPECT_EQ(from[0], 'Q');
    } else {
      EXPECT_EQ(from[0], 'C');
    }
    EXPECT_EQ(to[0], 'C');
  }
  EXPECT_EQ(active, 8);
  EXPECT_TRUE(h["history"].empty());
}

TEST(MonitorState, PoseWindowKeepsTheExtremesAndTheLastSample) {
  MonitorState s(config(), &geometry(), kStart);
  const Eigen::Vector3d centre = geometry().spec().centre / 1000.0;
  const double rho = 0.45;
  // 33 poses at 1 kHz; x has one spike of +5 mm in the middle.
  for (int i = 0; i < 33; ++i) {
    Eigen::Vector3d x = centre + Eigen::Vector3d(0.0001 * i, -0.0002 * i, 0.0);
    if (i == 16) x.x() += 0.005;
    s.add_pose(pose_at(x, Eigen::Vector3d::Zero(), rho + 0.001 * i, 100 + i), kStart + i * kMs);
  }
  const json f = round_trip(s.frame(kStart + 33 * kMs));
  EXPECT_EQ(f["type"], "frame");
  EXPECT_EQ(f["seq"], 1);
  const json& p = f["pose"];
  EXPECT_EQ(p["samples"], 33);
  EXPECT_EQ(p["seq"], 132);
  EXPECT_TRUE(p["fresh"].get<bool>());
  EXPECT_NEAR(p["max"]["position_m"][0].get<double>(), centre.x() + 0.0016 + 0.005, 1e-12);
  EXPECT_NEAR(p["min"]["position_m"][0].get<double>(), centre.x(), 1e-12);
  EXPECT_NEAR(p["min"]["position_m"][1].get<double>(), centre.y() - 0.0064, 1e-12);
  EXPECT_NEAR(p["position_m"][0].get<double>(), centre.x() + 0.0032, 1e-12);
  EXPECT_NEAR(p["min"]["grasp_rad"].get<double>(), rho, 1e-12);
  EXPECT_NEAR(p["max"]["grasp_rad"].get<double>(), rho + 0.032, 1e-12);
  EXPECT_TRUE(p["presence"].get<bool>());

  // Next frame without a sample: the pose is held, the window is empty, no extremes.
  const json g = round_trip(s.frame(kStart + 500 * kMs));
  EXPECT_EQ(g["seq"], 2);
  EXPECT_EQ(g["pose"]["samples"], 0);
  EXPECT_FALSE(g["pose"].contains("min"));
  EXPECT_EQ(g["pose"]["seq"], 132);
  EXPECT_FALSE(g["pose"]["fresh"].get<bool>());  // 468 ms old > pose_stale_s
}

// The points of the live pose satisfy the design: the handle centre is the pose position,
// |C1 C2| = 2h along the platform z axis, and every passive cable has its design length.
TEST(MonitorState, PointsOfTheLivePoseSatisfyTheDesign) {
  MonitorState s(config(), &geometry(), kStart);
  const json h = s.hello(kStart);
  const Eigen::Vector3d x = geometry().spec().centre / 1000.0 + Eigen::Vector3d(0.01, -0.005, 0.02);
  const Eigen::Vector3d theta(0.1, -0.15, 0.2);
  s.add_pose(pose_at(x, theta, 0.5, 1), kStart);
  const json f = round_trip(s.frame(kStart + kMs));
  const json& pts = f["points"];
  ASSERT_TRUE(pts["ok"].get<bool>()) << pts.dump();
  ASSERT_EQ(pts["C"].size(), 6u);
  std::map<std::string, Eigen::Vector3d> at;
  for (int i = 0; i < 6; ++i) at[name('C', i + 1)] = vec(pts["C"][i]) * 1000.0;
  for (int j = 0; j < 8; ++j) at[name('Q', j + 1)] = vec(h["geometry"]["anchors"][j]) * 1000.0;
  const Eigen::Vector3d c1 = at["C1"], c2 = at["C2"];
  EXPECT_NEAR(((c1 + c2) / 2.0 - x * 1000.0).norm(), 0.0, 1e-6);
  EXPECT_NEAR((c1 - c2).norm(), 2.0 * geometry().h(), 1e-6);
  const Eigen::Matrix3d r = Eigen::AngleAxisd(theta.norm(), theta.normalized()).toRotationMatrix();
  EXPECT_NEAR(((c1 - c2).normalized() - r.col(2)).norm(), 0.0, 1e-9);
  EXPECT_NEAR((vec(pts["axes"][2]) - r.col(2)).norm(), 0.0, 1e-9);
  const auto& passive = geometry().passive_lengths();
  const json& cables = h["geometry"]["cables"];
  for (int i = 8; i < 18; ++i) {
    const Eigen::Vector3d a = at[cables[i]["from"].get<std::string>()];
    const Eigen::Vector3d b = at[cables[i]["to"].get<std::string>()];
    EXPECT_NEAR((a - b).norm(), passive[i - 8], 1e-6) << "cable " << i + 1;
  }
  // Active cable lengths: the frame's q equals the distances anchor -> attachment point.
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d a = at[cables[i]["from"].get<std::string>()];
    const Eigen::Vector3d b = at[cables[i]["to"].get<std::string>()];
    EXPECT_NEAR((a - b).norm(), pts["q"][i].get<double>() * 1000.0, 1e-6) << "cable " << i + 1;
  }
}

TEST(MonitorState, NoGeometryOrNoClosureSaysWhy) {
  MonitorState none(config(), nullptr, kStart);
  EXPECT_EQ(none.hello(kStart)["geometry"], nullptr);
  none.add_pose(pose_at(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), 0.4, 1), kStart);
  EXPECT_FALSE(none.frame(kStart)["points"]["ok"].get<bool>());
  MonitorState s(config(), &geometry(), kStart);
  EXPECT_EQ(s.frame(kStart)["points"]["error"], "no pose yet");
  // rho = 89 deg: the platform cannot close.
  s.add_pose(pose_at(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), 1.55, 1), kStart);
  const json f = s.frame(kStart);
  EXPECT_FALSE(f["points"]["ok"].get<bool>());
  EXPECT_NE(f["points"]["error"].get<std::string>().find("IPK"), std::string::npos);
}

TEST(MonitorState, ForeignAndNonFiniteSamplesAreCountedAndIgnored) {
  MonitorState s(config(), &geometry(), kStart);
  msg::PoseGrasp other = pose_at(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), 0.4, 1);
  other.device_id = msg::device_id_for("another");
  s.add_pose(other, kStart);
  msg::PoseGrasp bad = pose_at(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), 0.4, 2);
  bad.position[1] = std::numeric_limits<double>::quiet_NaN();
  s.add_pose(bad, kStart);
  msg::ForceCommand f;
  f.source_id = 4;
  f.force = {std::numeric_limits<double>::infinity(), 0, 0};
  s.add_force(f, kStart);
  msg::DeviceStatus st;
  st.device_id = msg::device_id_for("dev");
  st.tensions[3] = std::numeric_limits<double>::quiet_NaN();
  s.add_status(st, kStart);
  const json j = round_trip(s.frame(kStart));
  EXPECT_FALSE(j["pose"]["seen"].get<bool>());
  EXPECT_FALSE(j["status"]["seen"].get<bool>());
  EXPECT_TRUE(j["forces"].empty());
  EXPECT_EQ(j["monitor"]["foreign"]["measured_cp"], 1);
  EXPECT_EQ(j["monitor"]["rejected"]["measured_cp"], 1);
  EXPECT_EQ(j["monitor"]["rejected"]["servo_cf"], 1);
  EXPECT_EQ(j["monitor"]["rejected"]["status"], 1);
  // Passive tensions not computed (NaN: a pretension hold without a solved pose) are no
  // reason to drop the status: shown as null, left out of the extremes.
  st.tensions.fill(std::numeric_limits<double>::quiet_NaN());
  for (std::size_t i = 0; i < msg::kActiveCables; ++i) st.tensions[i] = 0.5 + 0.1 * i;
  s.add_status(st, kStart);
  const json k = round_trip(s.frame(kStart));
  ASSERT_TRUE(k["status"]["seen"].get<bool>());
  EXPECT_EQ(k["monitor"]["rejected"]["status"], 1);
  EXPECT_DOUBLE_EQ(k["status"]["tensions_n"][0].get<double>(), 0.5);
  EXPECT_TRUE(k["status"]["tensions_n"][8].is_null());
  EXPECT_TRUE(k["status"]["tensions_n"][17].is_null());
}

msg::DeviceStatus status_with(double t_scale, double rtt_us, double weight) {
  msg::DeviceStatus st;
  st.device_id = msg::device_id_for("dev");
  st.state = msg::OperatingStateKind::kEnabled;
  for (std::size_t i = 0; i < msg::kAllCables; ++i) st.tensions[i] = t_scale * (1.0 + i);
  st.source_count = 1;
  st.sources[0].source_id = 1;
  st.sources[0].mode = msg::SourceMode::kFadingOut;
  st.sources[0].weight = weight;
  st.sources[0].round_trip_us = rtt_us;
  st.timing.period_jitter_p99_us = 12.5;
  return st;
}

TEST(MonitorState, StatusWindowsPerCableAndOverTheCables) {
  MonitorState s(config(), &geometry(), kStart);
  s.add_status(status_with(1.0, 100.0, 1.0), kStart);
  s.add_status(status_with(3.0, 300.0, 0.5), kStart + 10 * kMs);
  s.add_status(status_with(2.0, 200.0, 0.25), kStart + 20 * kMs);
  const json j = round_trip(s.frame(kStart + 30 * kMs));
  const json& st = j["status"];
  EXPECT_EQ(st["samples"], 3);
  EXPECT_EQ(st["state"], "ENABLED");
  for (std::size_t i = 0; i < msg::kAllCables; ++i) {
    EXPECT_DOUBLE_EQ(st["tensions_n"][i].get<double>(), 2.0 * (1.0 + i));
    EXPECT_DOUBLE_EQ(st["tensions_min_n"][i].get<double>(), 1.0 * (1.0 + i));
    EXPECT_DOUBLE_EQ(st["tensions_max_n"][i].get<double>(), 3.0 * (1.0 + i));
  }
  // min over the cables per sample: 1, 3, 2 -> window min 1, max 3; max over cables: 18, 54, 36.
  EXPECT_DOUBLE_EQ(st["tension_min_n"]["min"].get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(st["tension_min_n"]["max"].get<double>(), 3.0);
  EXPECT_DOUBLE_EQ(st["tension_max_n"]["max"].get<double>(), 54.0);
  EXPECT_DOUBLE_EQ(st["tension_max_n"]["last"].get<double>(), 36.0);
  ASSERT_EQ(st["sources"].size(), 1u);
  const json& src = st["sources"][0];
  EXPECT_EQ(src["mode"], "fading_out");
  EXPECT_DOUBLE_EQ(src["weight_window"]["min"].get<double>(), 0.25);
  EXPECT_DOUBLE_EQ(src["weight_window"]["max"].get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(src["round_trip_window_us"]["max"].get<double>(), 300.0);
  EXPECT_DOUBLE_EQ(src["round_trip_1s_us"]["p50"].get<double>(), 200.0);
  EXPECT_DOUBLE_EQ(src["round_trip_1s_us"]["p99"].get<double>(), 300.0);
  EXPECT_DOUBLE_EQ(st["timing"]["period_jitter_p99_us"].get<double>(), 12.5);
  // A second later the round-trip samples have left the 1 s window, the status is stale.
  const json k = round_trip(s.frame(kStart + 1100 * kMs));
  EXPECT_TRUE(k["status"]["sources"][0]["round_trip_1s_us"]["p50"].is_null());
  EXPECT_FALSE(k["status"]["fresh"].get<bool>());
  EXPECT_FALSE(k["status"].contains("tensions_min_n"));
}

TEST(MonitorState, ForcesPerSourceKeepTheirNormExtremes) {
  MonitorState s(config(), &geometry(), kStart);
  for (int i = 0; i < 10; ++i) {
    msg::ForceCommand f;
    f.source_id = 1;
    f.force = {3.0 * (i == 4 ? 2.0 : 1.0), 4.0, 0.0};  // |F| = 5, one 7.2
    f.pose_seq = i;
    s.add_force(f, kStart + i * kMs);
    f.source_id = 9;
    f.force = {0.0, 0.0, -1.0};
    s.add_force(f, kStart + i * kMs);
  }
  const json j = round_trip(s.frame(kStart + 10 * kMs));
  ASSERT_EQ(j["forces"].size(), 2u);
  const json& a = j["forces"][0];
  EXPECT_EQ(a["source_id"], 1);
  EXPECT_EQ(a["samples"], 10);
  EXPECT_DOUBLE_EQ(a["force_norm_n"]["min"].get<double>(), 5.0);
  EXPECT_DOUBLE_EQ(a["force_norm_n"]["max"].get<double>(), std::hypot(6.0, 4.0));
  EXPECT_EQ(a["pose_seq"], 9);
  EXPECT_EQ(j["forces"][1]["source_id"], 9);
  EXPECT_DOUBLE_EQ(j["forces"][1]["force_n"][2].get<double>(), -1.0);
}

TEST(MonitorState, HistoryIsSentOnceAndWhollyInTheHello) {
  MonitorState s(config(), &geometry(), kStart);
  msg::OperatingState os;
  os.device_id = msg::device_id_for("dev");
  os.state = msg::OperatingStateKind::kEnabled;
  os.reason_code = msg::StateReason::kCommand;
  os.transitions = 1;
  s.set_operating_state(os, kStart);
  s.set_operating_state(os, kStart + kMs);  // the same state again: no new entry
  const json a = round_trip(s.frame(kStart + 2 * kMs));
  ASSERT_EQ(a["history_new"].size(), 1u);
  EXPECT_EQ(a["history_new"][0]["state"], "ENABLED");
  EXPECT_EQ(a["operating_state"]["state"], "ENABLED");
  os.state = msg::OperatingStateKind::kFault;
  os.reason_code = msg::StateReason::kEncoderJump;
  os.device_faults = 4;
  os.transitions = 2;
  os.set_reason("cable 3 jumped \xff\xfe");  // not UTF-8: must still give valid JSON text
  s.set_operating_state(os, kStart + 3 * kMs);
  const json b = round_trip(s.frame(kStart + 4 * kMs));
  ASSERT_EQ(b["history_new"].size(), 1u);
  EXPECT_EQ(b["history_new"][0]["state"], "FAULT");
  EXPECT_EQ(b["history_new"][0]["device_faults"], 4);
  EXPECT_EQ(b["history_new"][0]["reason_code"], "implausible encoder jump");
  EXPECT_TRUE(round_trip(s.frame(kStart + 5 * kMs))["history_new"].empty());
  const json h = round_trip(s.hello(kStart + 6 * kMs));
  ASSERT_EQ(h["history"].size(), 2u);
  EXPECT_EQ(h["history"][1]["state"], "FAULT");
}

TEST(MonitorState, CommandsContactsAndNodes) {
  MonitorState s(config(), &geometry(), kStart);
  remote::CommandRecord r;
  r.t_ns = kStart;
  r.command = "pause";
  r.remote = "127.0.0.1:5555";
  r.detail = "refused: no or wrong token";
  s.add_command(r);
  msg::ContactSet cs;
  cs.count = 2;
  cs.contacts[1].normal = {0.0, 0.0, 1.0};
  cs.contacts[1].object_id = 7;
  s.add_contacts(0, cs, kStart);
  msg::NodeStatus ns;
  ns.kind = msg::NodeKind::kMapper;
  ns.state = msg::NodeState::kHolding;
  ns.flags = msg::kNodeClutched | msg::kNodeMasterLost;
  ns.lost = 3;
  ns.force = {0.5, -1.0, 2.0};
  ns.grasp_moment = 0.25;
  ns.set_reason("master lost");
  s.add_node_status(1, ns, kStart);
  const json j = round_trip(s.frame(kStart + kMs));
  ASSERT_EQ(j["commands_new"].size(), 1u);
  EXPECT_FALSE(j["commands_new"][0]["accepted"].get<bool>());
  EXPECT_EQ(j["commands_new"][0]["remote"], "127.0.0.1:5555");
  ASSERT_EQ(j["contacts"].size(), 1u);
  EXPECT_EQ(j["contacts"][0]["env"], "env");
  ASSERT_EQ(j["contacts"][0]["contacts"].size(), 2u);
  EXPECT_EQ(j["contacts"][0]["contacts"][1]["object_id"], 7);
  ASSERT_EQ(j["nodes"].size(), 2u);
  EXPECT_FALSE(j["nodes"][0]["seen"].get<bool>());
  const json& n = j["nodes"][1];
  EXPECT_EQ(n["name"], "psm1");
  EXPECT_EQ(n["kind"], "mapper");
  EXPECT_EQ(n["state"], "HOLDING");
  EXPECT_EQ(n["flags"], msg::kNodeClutched | msg::kNodeMasterLost);
  EXPECT_EQ(n["flag_names"], json::array({"clutched", "master_lost"}));
  EXPECT_EQ(n["reason"], "master lost");
  EXPECT_EQ(n["lost"], 3);
  EXPECT_EQ(n["force_n"], json::array({0.5, -1.0, 2.0}));
  EXPECT_EQ(n["grasp_moment_nm"], 0.25);
  // One NodeStatus JSON: every key `cdhd topic echo` prints (msg_json) with the same value,
  // and no unit-less duplicate of it.
  const json as_echoed = json(common::msg_json::to_json(ns));
  for (const auto& [key, value] : as_echoed.items()) {
    EXPECT_EQ(n[key], value) << key;
  }
  EXPECT_FALSE(n.contains("force"));
  EXPECT_FALSE(n.contains("grasp_moment"));
  // Every bit by name, in bit order; a bit without a name is not dropped.
  EXPECT_EQ(json(common::msg_json::node_flag_names(msg::kNodePeerLost | msg::kNodeFollowing |
                                                   (1u << 10))),
            json::array({"following", "peer_lost", "bit10"}));
  EXPECT_TRUE(round_trip(s.frame(kStart + 2 * kMs))["commands_new"].empty());
  EXPECT_EQ(s.hello(kStart)["commands"].size(), 1u);
  // A contact set claiming more than kMaxContacts is rejected.
  cs.count = msg::kMaxContacts + 1;
  s.add_contacts(0, cs, kStart);
  EXPECT_EQ(s.frame(kStart)["monitor"]["rejected"]["contacts"], 1);
}

// Every key of `echoed` is in `served` with the same value; objects and arrays of objects
// compared key by key (the monitor adds its own keys, never renames or drops the echo's).
void expect_echo_keys(const json& served, const json& echoed, const std::string& where) {
  ASSERT_TRUE(served.is_object()) << where;
  for (const auto& [key, value] : echoed.items()) {
    ASSERT_TRUE(served.contains(key)) << where << "." << key;
    const json& got = served[key];
    if (value.is_object()) {
      expect_echo_keys(got, value, where + "." + key);
    } else if (value.is_array() && !value.empty() && value[0].is_object()) {
      ASSERT_EQ(got.size(), value.size()) << where << "." << key;
      for (std::size_t i = 0; i < value.size(); ++i) {
        expect_echo_keys(got[i], value[i], where + "." + key + "[" + std::to_string(i) + "]");
      }
    } else {
      EXPECT_EQ(got, value) << where << "." << key;
    }
  }
}

// One JSON form per message: the frame carries each message as `cdhd topic echo` prints it
// (msg_json.hpp), with the unit in every key, so the page and the echo read the same keys.
TEST(MonitorState, EveryMessageInTheFrameHasTheKeysOfTheEcho) {
  MonitorState s(config(), &geometry(), kStart);
  const msg::PoseGrasp pose =
      pose_at(geometry().spec().centre / 1000.0, Eigen::Vector3d::Zero(), 0.45, 7);
  s.add_pose(pose, kStart);
  msg::DeviceStatus st = status_with(1.0, 150.0, 0.75);
  st.wrench = {1.0, 2.0, 3.0, 0.1, 0.2, 0.3, 0.05};
  st.cable_lengths[2] = 0.25;
  st.dpk_residual = 1e-7;
  st.device_faults = 2;
  s.add_status(st, kStart);
  msg::OperatingState os;
  os.device_id = msg::device_id_for("dev");
  os.state = msg::OperatingStateKind::kFault;
  os.device_faults = 2;
  os.set_reason("drive fault");
  s.set_operating_state(os, kStart);
  msg::ForceCommand f;
  f.source_id = 3;
  f.force = {0.5, -0.25, 1.0};
  f.torque = {0.01, 0.0, -0.02};
  f.pose_seq = 7;
  s.add_force(f, kStart);
  msg::ContactSet cs;
  cs.source_id = 3;
  cs.count = 1;
  cs.contacts[0].point = {0.01, 0.02, 0.03};
  cs.contacts[0].depth = 0.002;
  s.add_contacts(0, cs, kStart);
  const json j = round_trip(s.frame(kStart + kMs));
  using common::msg_json::to_json;
  expect_echo_keys(j["pose"], json(to_json(pose)), "pose");
  expect_echo_keys(j["status"], json(to_json(st)), "status");
  expect_echo_keys(j["operating_state"], json(to_json(os)), "operating_state");
  expect_echo_keys(j["history_new"][0], json(to_json(os)), "history_new[0]");
  expect_echo_keys(j["forces"][0], json(to_json(f)), "forces[0]");
  expect_echo_keys(j["contacts"][0], json(to_json(cs)), "contacts[0]");
  // and no key of the old monitor-only shape
  for (const char* old : {"position", "rho", "orientation"}) EXPECT_FALSE(j["pose"].contains(old));
  for (const char* old : {"tensions", "faults", "cable_lengths", "dpk_residual"}) {
    EXPECT_FALSE(j["status"].contains(old)) << old;
  }
  EXPECT_FALSE(j["forces"][0].contains("id"));
  EXPECT_FALSE(j["forces"][0].contains("force"));
  EXPECT_FALSE(j["operating_state"].contains("faults"));
}

TEST(MonitorState, ConfigErrorsNameTheField) {
  MonitorConfig c = config();
  c.display_rate_hz = 0.5;
  try {
    MonitorState s(c, nullptr, 0);
    FAIL();
  } catch (const common::ConfigError& e) {
    EXPECT_EQ(e.field(), "monitor.display_rate_hz");
  }
  c = config();
  c.nodes = {"dev"};  // the device's own status is a DeviceStatus
  EXPECT_THROW(MonitorState(c, nullptr, 0), common::ConfigError);
  c = config();
  c.device.clear();
  EXPECT_THROW(MonitorState(c, nullptr, 0), common::ConfigError);
  c = config();
  c.pose_stale_s = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(MonitorState(c, nullptr, 0), common::ConfigError);
}

TEST(MonitorState, CommandNames) {
  msg::OperatingCommandKind k{};
  EXPECT_TRUE(remote::parse_command("clear_fault", k));
  EXPECT_EQ(k, msg::OperatingCommandKind::kClearFault);
  EXPECT_TRUE(remote::parse_command("home", k));
  EXPECT_EQ(k, msg::OperatingCommandKind::kHome);
  EXPECT_FALSE(remote::parse_command("Enable", k));
  EXPECT_FALSE(remote::parse_command("", k));
}

TEST(MonitorState, WorkspaceMeshIsTheRayBoundaryInMetres) {
  device::VolumeResult r;
  r.centre = {10.0, -20.0, 5.0};
  r.centre_inside = true;
  r.volume = 2e6;
  for (int i = 0; i < 3; ++i) {
    device::WorkspaceRay ray;
    ray.dir = Eigen::Vector3d::Unit(i);
    ray.march.exit = 100.0 * (i + 1);
    r.rays.push_back(ray);
  }
  r.triangles = {{0, 1, 2}};
  const json j = round_trip(remote::workspace_mesh_json(r));
  EXPECT_EQ(j["status"], "ready");
  ASSERT_EQ(j["vertices"].size(), 3u);
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d expected =
        (r.centre + 100.0 * (i + 1) * Eigen::Vector3d::Unit(i)) / 1000.0;
    EXPECT_NEAR((vec(j["vertices"][i]) - expected).norm(), 0.0, 1e-12);
  }
  EXPECT_EQ(j["triangles"][0], json::array({0, 1, 2}));
  EXPECT_DOUBLE_EQ(j["volume_m3"].get<double>(), 2e-3);
  r.centre_inside = false;
  EXPECT_EQ(remote::workspace_mesh_json(r)["status"], "empty");
}

}  // namespace
}  // namespace cdhd::test
