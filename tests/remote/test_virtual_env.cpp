// The virtual environment's hand: fingertips against the device model, the wrench map
// against the power of the point forces (finite differences of the model's IPK) and the
// documented finger frames, the pinch moment against squeeze, the shipped scene under the
// default operator motion, the node's cycle without allocation and its fade on master loss.
#include <gtest/gtest.h>
#include <sched.h>
#include <yaml-cpp/yaml.h>

#include <cdhd/common/errors.hpp>
#include <cdhd/common/topics.hpp>
#include <cdhd/device/model.hpp>
#include <cdhd/device/sim_device.hpp>
#include <cdhd/remote/virtual_env.hpp>
#include <cmath>
#include <numbers>
#include <random>
#include <thread>

#include "alloc_trap.hpp"
#include "dds_test_support.hpp"

namespace cdhd::test {
namespace {

namespace msg = common::msg;
namespace topics = common::topics;
using remote::HandModel;
using remote::HandPose;
using remote::HandRenderer;
using remote::Mat3;
using remote::Scene;
using remote::SceneObject;
using remote::ShapeKind;
using remote::Vec3;
using remote::Wrench;
using namespace std::chrono_literals;

constexpr double kDeg = std::numbers::pi / 180.0;

device::Geometry geometry() {
  return device::load_geometry(CDHD_SOURCE_DIR "/deploy/configs/default.yaml");
}

Mat3 rot(const Vec3& theta) {
  return device::rotation_from_vector(theta);
}

TEST(VirtualEnvHand, FingertipsAreTheModelsC3AndC4) {
  const device::Geometry g = geometry();
  const HandModel hand(g);
  for (double rho_deg : {15.0, 20.0, 27.5, 35.0, 40.0}) {
    const double rho = rho_deg * kDeg;
    device::Mat3x6 local;
    ASSERT_EQ(device::platform_local(g, rho, local), device::Status::kOk) << rho_deg;
    Vec3 f1, f2, d1, d2;
    hand.fingertips(rho, f1, f2);
    EXPECT_LT((1000.0 * f1 - local.col(2)).norm(), 1e-9) << rho_deg;
    EXPECT_LT((1000.0 * f2 - local.col(3)).norm(), 1e-9) << rho_deg;
    // ∂/∂ρ against central differences of the model.
    const double h = 1e-6;
    device::Mat3x6 lp, lm;
    ASSERT_EQ(device::platform_local(g, rho + h, lp), device::Status::kOk);
    ASSERT_EQ(device::platform_local(g, rho - h, lm), device::Status::kOk);
    hand.fingertip_rates(rho, d1, d2);
    EXPECT_LT((1000.0 * d1 - (lp.col(2) - lm.col(2)) / (2 * h)).norm(), 1e-6) << rho_deg;
    EXPECT_LT((1000.0 * d2 - (lp.col(3) - lm.col(3)) / (2 * h)).norm(), 1e-6) << rho_deg;
  }
}

// F·v + M·ω + τρ ρ̇ equals the power of the point forces, with the points' velocities from
// finite differences of the model's IPK world points (C3, C4) and of the rigid tool point.
TEST(VirtualEnvHand, WholeHandWrenchIsDualToTheHandsVelocity) {
  const device::Geometry g = geometry();
  const HandModel hand(g);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Vec3 tool(0.01, -0.02, 0.05);
  for (int trial = 0; trial < 20; ++trial) {
    const Vec3 x(0.02 * u(rng), -0.04 + 0.02 * u(rng), 0.02 * u(rng));
    const Mat3 R = rot(0.2 * Vec3(u(rng), u(rng), u(rng)));
    const double rho = (27.5 + 6 * u(rng)) * kDeg;
    const Vec3 v(u(rng), u(rng), u(rng));
    const Vec3 w(u(rng), u(rng), u(rng));
    const double rho_rate = u(rng);
    const std::array<Vec3, 3> f{Vec3(u(rng), u(rng), u(rng)), Vec3(u(rng), u(rng), u(rng)),
                                Vec3(u(rng), u(rng), u(rng))};
    auto points = [&](double t) {
      const Vec3 xt = x + t * v;
      const Mat3 Rt = Eigen::AngleAxisd(w.norm() * t, w.normalized()).toRotationMatrix() * R;
      device::IpkResult k;
      EXPECT_EQ(device::ipk(g, 1000.0 * xt, Rt, rho + t * rho_rate, k), device::Status::kOk);
      return std::array<Vec3, 3>{xt + Rt * tool, k.world.col(2) / 1000.0, k.world.col(3) / 1000.0};
    };
    const double h = 1e-6;
    const auto pp = points(h), pm = points(-h), p0 = points(0.0);
    double power = 0.0;
    for (int i = 0; i < 3; ++i) power += f[i].dot((pp[i] - pm[i]) / (2 * h));
    Vec3 d1, d2;
    hand.fingertip_rates(rho, d1, d2);
    const Wrench W = remote::hand_wrench(x, p0, f, R * d1, R * d2);
    const double dual = W.head<3>().dot(v) + W.segment<3>(3).dot(w) + W[6] * rho_rate;
    EXPECT_NEAR(dual, power, 1e-7) << trial;
  }
}

// τρ = m (g21·f_C4 − g11·f_C3) with the finger frames of docs/model.md §3.
TEST(VirtualEnvHand, GraspMomentMatchesTheDocumentedFingerFrames) {
  const device::Geometry g = geometry();
  const HandModel hand(g);
  const double m = g.m() / 1000.0;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 10; ++trial) {
    const Vec3 x(0.0, -0.04, -0.01);
    const Mat3 R = rot(0.3 * Vec3(u(rng), u(rng), u(rng)));
    const double rho = (27.5 + 6 * u(rng)) * kDeg;
    Vec3 c3, c4, d1, d2;
    hand.fingertips(rho, c3, c4);
    hand.fingertip_rates(rho, d1, d2);
    c3 = x + R * c3;
    c4 = x + R * c4;
    const Vec3 axis = R.col(2);
    auto frame1 = [&](const Vec3& c) {  // g_i1 = g_i3 × g_i2
      const Vec3 closest = x + axis * axis.dot(c - x);
      const Vec3 g3 = (closest - c).normalized();
      return Vec3(g3.cross(axis));
    };
    const std::array<Vec3, 3> f{Vec3::Zero(), Vec3(u(rng), u(rng), u(rng)),
                                Vec3(u(rng), u(rng), u(rng))};
    const Wrench W = remote::hand_wrench(x, {x, c3, c4}, f, R * d1, R * d2);
    const double doc = m * (frame1(c4).dot(f[2]) - frame1(c3).dot(f[1]));
    EXPECT_NEAR(W[6], doc, 1e-12) << trial;
  }
}

// A soft sphere centred between the fingertips: closing the grasp squeezes it; each finger
// sinks d = r − m sin ρ, the force on it is k d outwards and τρ = 2 k m cos ρ d (opening),
// while the net force and moment cancel by symmetry.
TEST(VirtualEnvHand, PinchMomentGrowsWithSqueeze) {
  const device::Geometry g = geometry();
  const HandModel hand(g);
  const double m = g.m() / 1000.0, k = 400.0, r = 0.030;
  Scene s;
  s.materials.push_back({"sponge", k, 0.0, 0.0, 0.0});
  SceneObject o;
  o.name = "sponge";
  o.id = 1;
  o.shape = ShapeKind::kSphere;
  o.radius = r;
  HandPose pose;
  pose.x = Vec3(0.0, -0.04, -0.01);
  Vec3 f1, f2;
  hand.fingertips(20.0 * kDeg, f1, f2);
  o.position = pose.x + Vec3(0.0, f1.y(), f1.z());  // on the fingers' mid-plane
  o.update_bounds();
  s.objects.push_back(o);
  s.tool_point = Vec3(0.0, 0.0, 0.0);
  HandRenderer renderer(s, g);
  double last = -1.0;
  int grasped = 0;
  for (int i = 0; i <= 400; ++i) {
    const double rho = (35.0 - 15.0 * i / 400.0) * kDeg;  // closing from 35° to 20°
    pose.rho = rho;
    // (the fingertips' y changes with ρ; the sphere stays put, so measure against it)
    const remote::HandContact& c = renderer.render(pose);
    Vec3 a, b;
    hand.fingertips(rho, a, b);
    a = pose.x + a;
    b = pose.x + b;
    const double d1 = std::max(0.0, r - (a - o.position).norm());
    const double d2 = std::max(0.0, r - (b - o.position).norm());
    if (d1 <= 0.0) {
      EXPECT_NEAR(c.wrench[6], 0.0, 1e-12);
      continue;
    }
    ASSERT_TRUE(c.grasping) << "rho " << rho / kDeg;
    ++grasped;
    // Expected from each finger's own depth and the sphere's radial normal.
    Vec3 d1r, d2r;
    hand.fingertip_rates(rho, d1r, d2r);
    const double expected = k * d1 * (a - o.position).normalized().dot(d1r) +
                            k * d2 * (b - o.position).normalized().dot(d2r);
    EXPECT_NEAR(c.wrench[6], expected, 1e-2 * std::abs(expected) + 1e-5) << rho / kDeg;
    EXPECT_GT(c.wrench[6], 0.0) << "the squeezed object pushes the fingers open";
    EXPECT_GE(c.wrench[6], last - 1e-9) << "more squeeze, more moment";
    last = c.wrench[6];
    // Symmetric about the mid-plane: no net sideways force.
    EXPECT_LT(std::abs(c.wrench[0]), 1e-3 * k * d1 + 1e-9);
  }
  EXPECT_GT(grasped, 50);
  // At 20° (the sphere sits at the fingertips' height there): d = r − m sin ρ, τρ = 2 k m cos ρ d.
  const double d = r - m * std::sin(20.0 * kDeg);
  EXPECT_NEAR(last, 2.0 * k * m * std::cos(20.0 * kDeg) * d, 0.01 * last);
}

// The shipped scene under the simulated device's default motion (deploy/master/master.yaml):
// every point moves, the scene is touched, forces stay in the master's envelope.
TEST(VirtualEnvHand, DefaultMotionTouchesTheShippedScene) {
  const device::Geometry g = geometry();
  const Scene s = remote::load_scene(CDHD_SOURCE_DIR "/deploy/scenes/default.yaml");
  const YAML::Node master = YAML::LoadFile(CDHD_SOURCE_DIR "/deploy/master/master.yaml");
  const device::SimDeviceConfig sim = device::parse_sim_config(master["device"]["sim"]);
  ASSERT_EQ(sim.motion, device::SimMotion::kLissajous);
  const device::Vec7 centre = device::centre_pose(g);
  auto pose_at = [&](double t) {
    device::Vec7 p;
    for (int i = 0; i < 7; ++i) {
      p[i] =
          centre[i] + sim.amplitude[i] *
                          std::sin(2 * std::numbers::pi * sim.frequency_hz[i] * t + sim.phase[i]);
    }
    return p;
  };
  HandRenderer renderer(s, g);
  std::vector<int> touched(s.objects.size(), 0);
  int contact_steps = 0, grasp_steps = 0;
  double max_force = 0.0;
  const double T = 0.001;
  const int steps = 30000;  // 30 s of motion
  for (int k = 0; k < steps; ++k) {
    const device::Vec7 p = pose_at(k * T), pn = pose_at((k + 1) * T);
    HandPose h;
    h.x = p.head<3>() / 1000.0;
    h.R = rot(p.segment<3>(3));
    h.rho = p[6];
    h.v = (pn - p).head<3>() / 1000.0 / T;
    h.rho_rate = (pn[6] - p[6]) / T;
    const remote::HandContact& c = renderer.render(h);
    if (c.contacts > 0) ++contact_steps;
    if (c.grasping) ++grasp_steps;
    for (const auto& r : c.points) {
      if (r.contact) ++touched[static_cast<std::size_t>(r.object)];
    }
    max_force = std::max(max_force, c.wrench.head<3>().norm());
  }
  for (std::size_t i = 0; i < s.objects.size(); ++i) {
    EXPECT_GT(touched[i], 100) << s.objects[i].name << " never touched";
  }
  EXPECT_GT(contact_steps, steps / 10);
  EXPECT_LT(max_force, 20.0) << "within the node's default max_force (the master limits to 10 N)";
  std::cout << "default motion over 30 s: " << contact_steps << " steps in contact, " << grasp_steps
            << " grasping, max force " << max_force << " N\n";
  for (std::size_t i = 0; i < s.objects.size(); ++i) {
    std::cout << "  " << s.objects[i].name << ": " << touched[i] << " point-steps\n";
  }
}

// The node's cycle, run here on the test thread with real DDS endpoints: no allocation per
// cycle, a deterministic fade on master loss and back.
class VirtualEnvTaskTest : public ::testing::Test {
 protected:
  VirtualEnvTaskTest()
      : prefix(unique_prefix()),
        a(loopback_options(prefix + "-test")),
        b(loopback_options(prefix + "-env")),
        scene(remote::load_scene(CDHD_SOURCE_DIR "/deploy/scenes/default.yaml")),
        g(geometry()) {
    config.device = prefix;
    config.name = prefix + "_env";
    common::WriterOptions wopt;
    wopt.publisher_thread = true;
    pose_writer = std::make_unique<common::Writer<cdhd::PoseGrasp>>(
        a, topics::topic_name(prefix, topics::kMeasuredCp), topics::kMeasuredCp.writer_profile);
    poses = std::make_unique<common::Reader<cdhd::PoseGrasp>>(
        b, topics::topic_name(prefix, topics::kMeasuredCp), topics::kMeasuredCp.reader_profile);
    forces = std::make_unique<common::Writer<cdhd::ForceCommand>>(
        b, topics::topic_name(prefix, topics::kServoCf), topics::kServoCf.writer_profile, wopt);
    contacts = std::make_unique<common::Writer<cdhd::ContactSet>>(
        b, topics::topic_name(config.name, topics::kContacts), topics::kContacts.writer_profile,
        wopt);
    status = std::make_unique<common::Writer<cdhd::NodeStatus>>(
        b, topics::topic_name(config.name, topics::kNodeStatus), topics::kNodeStatus.writer_profile,
        wopt);
    task = std::make_unique<remote::VirtualEnvTask>(config, scene, g, *poses, *forces, *contacts,
                                                    *status);
  }
  ~VirtualEnvTaskTest() override {
    task.reset();
    status.reset();
    contacts.reset();
    forces.reset();
    poses.reset();
    pose_writer.reset();
  }

  // From free space (i = 0) in 50 steps to a pose pressing the handle onto the tray, F1 into
  // the tissue patch and F2 into the sponge; then it stays there.
  msg::PoseGrasp touching_pose(std::uint64_t i) const {
    const double s = std::min(1.0, static_cast<double>(i) / 50.0);
    msg::PoseGrasp p;
    p.device_id = msg::device_id_for(prefix);
    p.position = {0.019 * s, -0.040, -0.008 - 0.0105 * s};
    p.grasp = 27.5 * kDeg;
    p.header.stamp_ns = 1000000 + i;
    return p;
  }

  // Writes a pose until the node's reader has it (best effort: a lost sample is written
  // again; outside any trap).
  bool deliver(const msg::PoseGrasp& p) {
    const auto end = std::chrono::steady_clock::now() + 10s;
    while (std::chrono::steady_clock::now() < end) {
      const std::uint64_t before = poses->stats().received;
      if (!pose_writer->write(p)) return false;
      if (eventually([&] { return poses->stats().received > before; }, 200ms)) {
        ++delivered;
        return true;
      }
    }
    return false;
  }

  std::string prefix;
  common::Participant a, b;
  Scene scene;
  device::Geometry g;
  remote::VirtualEnvConfig config;
  std::unique_ptr<common::Writer<cdhd::PoseGrasp>> pose_writer;
  std::unique_ptr<common::Reader<cdhd::PoseGrasp>> poses;
  std::unique_ptr<common::Writer<cdhd::ForceCommand>> forces;
  std::unique_ptr<common::Writer<cdhd::ContactSet>> contacts;
  std::unique_ptr<common::Writer<cdhd::NodeStatus>> status;
  std::unique_ptr<remote::VirtualEnvTask> task;
  std::uint64_t delivered = 0;
};

TEST_F(VirtualEnvTaskTest, CycleDoesNotAllocate) {
  ASSERT_TRUE(pose_writer->wait_for_matched(1, 5s));
  msg::LoopTiming timing;
  std::int64_t now = 1'000'000'000;
  task->activate(now);
  std::size_t allocations = 0;
  for (std::uint64_t i = 0; i < 200; ++i) {
    ASSERT_TRUE(deliver(touching_pose(i)));
    now += 1'000'000;
    AllocationTrap trap;
    task->cycle(now, timing);  // reads the pose, renders 3 proxies, posts 2-3 samples
    allocations += trap.count();
  }
  EXPECT_EQ(allocations, 0u);
  const remote::VirtualEnvStats s = task->stats();
  EXPECT_EQ(s.poses, 200u);
  EXPECT_GT(s.contact_cycles, 150u) << "the pose touches the scene";
  EXPECT_EQ(s.state, msg::NodeState::kActive);
  // The master goes silent: the loss, the fade and the zero command, still allocation-free.
  {
    AllocationTrap trap;
    for (int i = 0; i < 200; ++i) {
      now += 1'000'000;
      task->cycle(now, timing);
    }
    EXPECT_EQ(trap.count(), 0u);
  }
  EXPECT_EQ(task->stats().state, msg::NodeState::kHolding);
  task->deactivate(now);
}

TEST_F(VirtualEnvTaskTest, ForceFadesOutOnMasterLossAndBackIn) {
  ASSERT_TRUE(pose_writer->wait_for_matched(1, 5s));
  msg::LoopTiming timing;
  std::int64_t now = 1'000'000'000;
  const std::int64_t period = 1'000'000;
  const double fade_cycles = config.fade_s * config.rate_hz;  // 50
  std::uint64_t i = 0;
  // Render until the weight is full.
  for (; i < 100; ++i) {
    ASSERT_TRUE(deliver(touching_pose(i)));
    task->cycle(now += period, timing);
  }
  const msg::ForceCommand full = task->last_command();
  const double f_full = std::hypot(full.force[0], full.force[1], full.force[2]);
  ASSERT_GT(f_full, 0.5) << "in contact";
  EXPECT_EQ(full.pose_seq, pose_writer->last_seq()) << "answers the newest pose";
  EXPECT_EQ(full.pose_stamp_ns, touching_pose(i - 1).header.stamp_ns);
  EXPECT_EQ(full.source_id, 3u);
  // Silence: nothing changes until the hold has passed, then a linear fade, no step.
  const std::uint64_t commands_before = task->stats().commands;
  const std::int64_t hold_cycles = config.hold.count() / period;
  for (std::int64_t c = 0; c < hold_cycles; ++c) task->cycle(now += period, timing);
  EXPECT_EQ(task->stats().state, msg::NodeState::kActive);
  EXPECT_EQ(task->stats().commands, commands_before) << "no answers without poses";
  double previous = f_full;
  int fading = 0;
  for (int c = 0; c < 120; ++c) {
    task->cycle(now += period, timing);
    const msg::ForceCommand& cmd = task->last_command();
    const double f = std::hypot(cmd.force[0], cmd.force[1], cmd.force[2]);
    EXPECT_LE(f, previous + 1e-12);
    EXPECT_LE(previous - f, f_full / fade_cycles * 1.01 + 1e-12) << "a fade, not a step";
    if (f > 0.0) ++fading;
    previous = f;
  }
  EXPECT_EQ(previous, 0.0);
  EXPECT_NEAR(fading, fade_cycles, 2);
  EXPECT_EQ(task->stats().commands - commands_before, static_cast<std::uint64_t>(fading) + 20u)
      << "the fade, then the zero command 20 times (best effort)";
  const remote::VirtualEnvStats lost = task->stats();
  EXPECT_EQ(lost.state, msg::NodeState::kHolding);
  EXPECT_NE(lost.flags & msg::kNodeMasterLost, 0u);
  EXPECT_EQ(lost.silences, 1u);
  const std::uint64_t commands_lost = lost.commands;
  for (int c = 0; c < 20; ++c) task->cycle(now += period, timing);
  EXPECT_EQ(task->stats().commands, commands_lost) << "stops commanding once faded out";
  // Poses return: the proxies restart at the hand (a point inside a solid then feels nothing
  // until it leaves it), so the same approach as before, and the force fades in.
  ASSERT_TRUE(deliver(touching_pose(0)));
  task->cycle(now += period, timing);
  EXPECT_EQ(task->stats().state, msg::NodeState::kActive);
  previous = 0.0;
  for (std::uint64_t j = 1; j <= 60; ++j) {
    ASSERT_TRUE(deliver(touching_pose(j)));
    task->cycle(now += period, timing);
    const msg::ForceCommand& cmd = task->last_command();
    const double f = std::hypot(cmd.force[0], cmd.force[1], cmd.force[2]);
    // The rendered force times a weight rising by 1 / fade_cycles per cycle.
    const double raw = task->renderer().last().wrench.head<3>().norm();
    const double weight = std::min(1.0, static_cast<double>(j + 1) / fade_cycles);
    EXPECT_NEAR(f, weight * raw, 1e-9 + 1e-9 * raw) << "fades in, no step: cycle " << j;
    previous = f;
  }
  EXPECT_NEAR(previous, f_full, 1e-6 * f_full) << "the same approach, the same force";
}

// A deep press with a small max_force: the command is the rendered wrench scaled as a whole
// (force, torque, grasp moment) down to max_force, never more. Kills dropping the max_force
// clamp of VirtualEnvTask::cycle (the command then follows the renderer's several newtons).
TEST_F(VirtualEnvTaskTest, DeepPenetrationIsScaledToMaxForce) {
  config.max_force = 0.2;
  task = std::make_unique<remote::VirtualEnvTask>(config, scene, g, *poses, *forces, *contacts,
                                                  *status);
  ASSERT_TRUE(pose_writer->wait_for_matched(1, 5s));
  msg::LoopTiming timing;
  std::int64_t now = 1'000'000'000;
  double deepest = 0.0;
  for (std::uint64_t i = 0; i < 120; ++i) {
    ASSERT_TRUE(deliver(touching_pose(i)));
    task->cycle(now += 1'000'000, timing);
    const remote::Wrench raw = task->renderer().last().wrench;
    const msg::ForceCommand& cmd = task->last_command();
    const double f = std::hypot(cmd.force[0], cmd.force[1], cmd.force[2]);
    EXPECT_LE(f, config.max_force * (1 + 1e-12))
        << "cycle " << i << ", rendered " << raw.head<3>().norm();
    deepest = std::max(deepest, raw.head<3>().norm());
    if (i < 100) continue;  // faded in (fade_s 0.05 s): weight 1
    const double scale = config.max_force / raw.head<3>().norm();
    ASSERT_LT(scale, 1.0);
    EXPECT_NEAR(f, config.max_force, 1e-9);
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(cmd.force[static_cast<std::size_t>(k)], scale * raw[k], 1e-9) << k;
      EXPECT_NEAR(cmd.torque[static_cast<std::size_t>(k)], scale * raw[3 + k], 1e-9) << k;
    }
    EXPECT_NEAR(cmd.grasp_moment, scale * raw[6], 1e-9);
  }
  EXPECT_GT(deepest, 5 * config.max_force) << "a deep penetration";
}

TEST(VirtualEnvConfig, InvalidValuesNameTheField) {
  auto field = [](auto mutate) {
    remote::VirtualEnvConfig c;
    mutate(c);
    try {
      c.validate();
    } catch (const common::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("<no error>");
  };
  EXPECT_NE(field([](auto& c) { c.rate_hz = 50; }).find("rate_hz"), std::string::npos);
  EXPECT_NE(field([](auto& c) { c.status_rate_hz = 5000; }).find("status_rate_hz"),
            std::string::npos);
  EXPECT_NE(field([](auto& c) { c.fade_s = 0; }).find("fade_s"), std::string::npos);
  EXPECT_NE(field([](auto& c) { c.max_force = -1; }).find("max_force"), std::string::npos);
  EXPECT_NE(field([](auto& c) { c.hold = 0ns; }).find("hold"), std::string::npos);
  EXPECT_NE(field([](auto& c) { c.name.clear(); }).find("name"), std::string::npos);
  // --cpu: a CPU the machine does not have is refused before the loop tries to pin it.
  const std::string cpu = field(
      [](auto& c) { c.realtime.cpu = static_cast<int>(std::thread::hardware_concurrency()); });
  EXPECT_NE(cpu.find("realtime.cpu (--cpu)"), std::string::npos) << cpu;
  EXPECT_NE(cpu.find("CPUs available: 0"), std::string::npos) << cpu;
  EXPECT_EQ(field([](auto& c) { c.realtime.cpu = sched_getcpu(); }), "<no error>");
  EXPECT_EQ(field([](auto&) {}), "<no error>");
}

TEST(VirtualEnvConfig, PosesAreCheckedBeforeRendering) {
  msg::PoseGrasp p;
  p.grasp = 0.4;
  EXPECT_TRUE(remote::valid_pose(p));
  auto bad = [&](auto mutate) {
    msg::PoseGrasp q = p;
    mutate(q);
    return !remote::valid_pose(q);
  };
  EXPECT_TRUE(bad([](auto& q) { q.position[1] = std::nan(""); }));
  EXPECT_TRUE(bad([](auto& q) { q.linear_velocity[0] = INFINITY; }));
  EXPECT_TRUE(bad([](auto& q) { q.orientation = {0, 0, 0, 0}; }));
  EXPECT_TRUE(bad([](auto& q) { q.grasp = -0.1; }));
  EXPECT_TRUE(bad([](auto& q) { q.grasp = 2.0; }));
  EXPECT_TRUE(bad([](auto& q) { q.position[0] = 100.0; }));
  EXPECT_TRUE(bad([](auto& q) { q.grasp_rate = std::nan(""); }));
}

}  // namespace
}  // namespace cdhd::test
