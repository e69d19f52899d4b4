// The virtual-environment node over real Fast DDS loopback: a plain PoseGrasp writer and
// ForceCommand / ContactSet / NodeStatus readers; and the cdhd-virtual-env executable
// (--help, a bad scene, SIGTERM exit 0 with its summary).
#include <gtest/gtest.h>

#include <cdhd/common/process.hpp>
#include <cdhd/common/topics.hpp>
#include <cdhd/remote/virtual_env.hpp>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>

#include "dds_test_support.hpp"

namespace cdhd::test {
namespace {

namespace msg = common::msg;
namespace topics = common::topics;
using namespace std::chrono_literals;

constexpr double kK = 1000.0;  // the floor's stiffness

remote::Scene floor_scene() {
  return remote::parse_scene(
      "materials:\n  - {name: floor, stiffness: 1000, damping: 0, static_friction: 0, "
      "dynamic_friction: 0}\nobjects:\n  - {name: floor, shape: plane, material: floor, "
      "position: [0, 0, 0], normal: [0, 0, 1]}\n",
      "floor.yaml", ".");
}

device::Geometry geometry() {
  return device::load_geometry(CDHD_SOURCE_DIR "/deploy/configs/default.yaml");
}

double norm(const msg::Vec3& v) {
  return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

TEST(VirtualEnvDds, AnswersPosesWithContactForcesAndFadesWhenTheMasterIsLost) {
  const std::string prefix = unique_prefix();
  const device::Geometry g = geometry();
  common::Participant a(loopback_options(prefix + "-master"));
  common::Participant b(loopback_options(prefix + "-env"));
  remote::VirtualEnvConfig config;
  config.device = prefix;
  config.name = prefix + "_env";
  remote::VirtualEnvNode node(b, config, floor_scene(), g);
  common::Writer<cdhd::PoseGrasp> poses(a, topics::topic_name(prefix, topics::kMeasuredCp),
                                        topics::kMeasuredCp.writer_profile);
  common::Reader<cdhd::ForceCommand> forces(a, topics::topic_name(prefix, topics::kServoCf),
                                            topics::kServoCf.reader_profile);
  common::Reader<cdhd::ContactSet> contacts(a, topics::topic_name(config.name, topics::kContacts),
                                            topics::kContacts.reader_profile);
  common::Reader<cdhd::NodeStatus> status(a, topics::topic_name(config.name, topics::kNodeStatus),
                                          topics::kNodeStatus.reader_profile);
  node.start();
  ASSERT_TRUE(node.wait_for_peer(10s));
  ASSERT_TRUE(contacts.wait_for_matched(1, 10s));
  ASSERT_TRUE(status.wait_for_matched(1, 10s));

  // A foreign device's pose is ignored.
  msg::PoseGrasp foreign;
  foreign.device_id = msg::device_id_for(prefix) + 1;
  foreign.grasp = 0.4;
  ASSERT_TRUE(eventually(
      [&] {
        (void)poses.write(foreign);
        return node.stats().foreign_poses > 0;
      },
      10s));

  // The hand comes down onto the floor (z = 0) and stays 3 mm into it.
  const double rho = 27.5 * std::numbers::pi / 180.0;
  const double depth = 0.003;
  auto pose_at = [&](int i) {
    msg::PoseGrasp p;
    p.device_id = msg::device_id_for(prefix);
    p.position = {0.0, -0.04, std::max(-depth, 0.02 - 0.0002 * i)};
    p.grasp = rho;
    return p;
  };
  // Expected: k times the depths of the tool point (the handle centre) and both fingertips.
  remote::HandModel hand(g);
  remote::Vec3 f1, f2;
  hand.fingertips(rho, f1, f2);
  const double expected_fz =
      kK * (depth + 2.0 * std::max(0.0, depth - f1.z()));  // fingertips at z_local above
  msg::ForceCommand last{};
  int i = 0;
  const bool pressed = eventually(
      [&] {
        msg::PoseGrasp p = pose_at(i++);
        p.header.stamp_ns = 5'000'000'000ull + poses.last_seq() + 1;  // seq + constant
        (void)poses.write(p);
        std::this_thread::sleep_for(1ms);
        if (forces.read(last) && i > 200 &&
            std::abs(last.force[2] - expected_fz) < 0.01 * expected_fz) {
          return true;
        }
        return false;
      },
      20s);
  ASSERT_TRUE(pressed) << "force " << last.force[2] << " N, expected " << expected_fz;
  EXPECT_LT(std::hypot(last.force[0], last.force[1]), 1e-6 * expected_fz) << "normal force";
  EXPECT_EQ(last.source_id, 3u);
  EXPECT_GT(last.pose_seq, 0u);
  EXPECT_LE(last.pose_seq, poses.last_seq());
  EXPECT_EQ(last.pose_stamp_ns, 5'000'000'000ull + last.pose_seq) << "echoes the pose it answers";
  // The moment about the handle centre: the fingertips' forces at +y (m cos ρ) tilt about x.
  EXPECT_GT(std::abs(last.torque[0]), 0.0);
  EXPECT_NEAR(last.torque[2], 0.0, 1e-9);

  msg::ContactSet cs;
  ASSERT_TRUE(eventually([&] { return contacts.read(cs) && cs.count == 3; }, 10s));
  for (std::uint32_t k = 0; k < cs.count; ++k) {
    EXPECT_EQ(cs.contacts[k].object_id, 1u);
    EXPECT_NEAR(cs.contacts[k].normal[2], 1.0, 1e-12);
    EXPECT_NEAR(cs.contacts[k].point[2], 1e-6, 1e-9) << "proxies on the floor";
    EXPECT_GT(cs.contacts[k].force[2], 0.0);
  }
  msg::NodeStatus st;
  ASSERT_TRUE(
      eventually([&] { return status.read(st) && st.state == msg::NodeState::kActive; }, 10s));
  EXPECT_EQ(st.kind, msg::NodeKind::kVirtualEnv);
  EXPECT_NE(st.flags & msg::kNodeInContact, 0u);
  EXPECT_GT(st.received, 0u);

  // The master falls silent: HOLDING, master lost, and the force fades to zero.
  ASSERT_TRUE(eventually(
      [&] {
        return status.read(st) && st.state == msg::NodeState::kHolding &&
               (st.flags & msg::kNodeMasterLost) != 0;
      },
      10s));
  ASSERT_TRUE(eventually(
      [&] {
        (void)forces.read(last);
        return norm(last.force) == 0.0 && last.grasp_moment == 0.0;
      },
      10s));
  EXPECT_EQ(node.stats().silences, 1u);
  node.stop();
  // answer_on_receipt and wake_on_pose (the defaults): poses started cycles at once (on the
  // receiving DDS thread, or by waking the loop); while the master was silent the loop went
  // on ticking (it noticed the silence and faded).
  const common::LoopThreadStats& t = node.loop().stats();
  EXPECT_GT(t.here + t.woken, 0u);
  EXPECT_LT(t.here + t.woken, t.cycles);
}

std::string exe() {
  return CDHD_BINARY_DIR "/remote/cdhd-virtual-env";
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(VirtualEnvCli, HelpRunsNothing) {
  common::SpawnOptions o;
  o.capture_stdout = true;
  auto child = common::ChildProcess::spawn({exe(), "--help"}, o);
  const std::string out = child.read_output();
  EXPECT_EQ(child.wait(), 0);
  for (const char* option :
       {"--scene", "--stream-qos", "--device-name", "--name", "--source-id", "--duration",
        "--summary-file", "--profile", "--domain", "Exit codes"}) {
    EXPECT_NE(out.find(option), std::string::npos) << option;
  }
}

TEST(VirtualEnvCli, BadSceneFailsNamingTheField) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("cdhd_venv_cli_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string scene = (dir / "bad.yaml").string();
  std::ofstream(scene) << "materials:\n  - {name: m, stiffness: 100}\nobjects:\n  - {name: s, "
                          "shape: sphere, material: m, position: [0, 0, 0]}\n";
  const std::string log = (dir / "bad.log").string();
  common::SpawnOptions o;
  o.log_file = log;
  auto child = common::ChildProcess::spawn(
      {exe(), "--scene", scene, "--profile", "cdhd.participant.loopback", "--duration", "1"}, o);
  const auto rc = child.wait_for(30s);
  ASSERT_TRUE(rc.has_value());
  EXPECT_EQ(*rc, 2);  // a config error
  EXPECT_NE(read_text(log).find("objects[0].radius"), std::string::npos) << read_text(log);
}

TEST(VirtualEnvCli, SigtermStopsCleanlyWithASummary) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("cdhd_venv_cli_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string summary = (dir / "summary.json").string();
  std::filesystem::remove(summary);
  const std::string log = (dir / "run.log").string();
  common::SpawnOptions o;
  o.log_file = log;
  auto child = common::ChildProcess::spawn(
      {exe(), "--profile", "cdhd.participant.loopback", "--domain", std::to_string(kTestDomain),
       "--device-name", unique_prefix(), "--stream-qos", "light", "--summary-file", summary},
      o);
  // Running: it logs its start line (the shipped scene loaded, the loop started).
  ASSERT_TRUE(
      eventually([&] { return read_text(log).find("rendering") != std::string::npos; }, 20s))
      << read_text(log);
  std::this_thread::sleep_for(300ms);
  child.signal(SIGTERM);
  const auto rc = child.wait_for(30s);
  ASSERT_TRUE(rc.has_value()) << "still running after SIGTERM";
  EXPECT_EQ(*rc, 0) << read_text(log);
  const nlohmann::json js = nlohmann::json::parse(read_text(summary));
  EXPECT_EQ(js.at("ending"), "signal");
  EXPECT_GT(js.at("cycles").get<std::uint64_t>(), 0u);
  EXPECT_EQ(js.at("poses").get<std::uint64_t>(), 0u) << "no master on this device";
  EXPECT_EQ(js.at("contacts").get<std::uint64_t>(), 0u);
  EXPECT_GE(js.at("triangles").get<std::uint64_t>(), 1u) << "the shipped scene has a mesh";
  EXPECT_EQ(js.at("state"), "STARTING");
}

}  // namespace
}  // namespace cdhd::test
