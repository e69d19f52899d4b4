// Virtual-environment renderer: hand model, wrench map, loop task and node.
#include "cdhd/remote/virtual_env.hpp"

#include <algorithm>
#include <cdhd/common/errors.hpp>
#include <cdhd/common/stream_qos.hpp>
#include <cdhd/common/topics.hpp>
#include <cmath>
#include <numbers>

namespace cdhd::remote {

namespace msg = common::msg;
namespace topics = common::topics;

namespace {

constexpr double kMPerMm = 1e-3;

bool finite(const msg::Vec3& v) noexcept {
  return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
}

Vec3 vec(const msg::Vec3& v) noexcept {
  return Vec3(v[0], v[1], v[2]);
}
msg::Vec3 arr(const Vec3& v) noexcept {
  return {v.x(), v.y(), v.z()};
}

void atomic_max(std::atomic<double>& a, double v) noexcept {
  double cur = a.load(std::memory_order_relaxed);
  while (v > cur && !a.compare_exchange_weak(cur, v, std::memory_order_relaxed)) {
  }
}

}  // namespace

HandPose hand_pose(const msg::PoseGrasp& pose) noexcept {
  HandPose h;
  h.x = vec(pose.position);
  Eigen::Quaterniond q(pose.orientation[0], pose.orientation[1], pose.orientation[2],
                       pose.orientation[3]);
  const double n = q.norm();
  h.R = n > 0.0 ? Eigen::Quaterniond(q.coeffs() / n).toRotationMatrix() : Mat3::Identity();
  h.rho = pose.grasp;
  h.v = vec(pose.linear_velocity);
  h.w = vec(pose.angular_velocity);
  h.rho_rate = pose.grasp_rate;
  return h;
}

bool valid_pose(const msg::PoseGrasp& pose) noexcept {
  if (!finite(pose.position) || !finite(pose.linear_velocity) || !finite(pose.angular_velocity) ||
      !std::isfinite(pose.grasp) || !std::isfinite(pose.grasp_rate)) {
    return false;
  }
  double qn = 0.0;
  for (double c : pose.orientation) {
    if (!std::isfinite(c)) return false;
    qn += c * c;
  }
  qn = std::sqrt(qn);
  if (qn < 0.9 || qn > 1.1) return false;
  if (pose.grasp < 0.0 || pose.grasp > std::numbers::pi / 2.0) return false;
  return vec(pose.position).norm() <= 10.0;
}

HandModel::HandModel(const device::Geometry& g) noexcept
    : m_(g.m() * kMPerMm), z_((g.gz() - g.h()) * kMPerMm) {}

void HandModel::fingertips(double rho, Vec3& f1, Vec3& f2) const noexcept {
  const double s = std::sin(rho);
  const double c = std::cos(rho);
  f1 = Vec3(m_ * s, m_ * c, z_);
  f2 = Vec3(-m_ * s, m_ * c, z_);
}

void HandModel::fingertip_rates(double rho, Vec3& df1, Vec3& df2) const noexcept {
  const double s = std::sin(rho);
  const double c = std::cos(rho);
  df1 = Vec3(m_ * c, -m_ * s, 0.0);
  df2 = Vec3(-m_ * c, -m_ * s, 0.0);
}

Wrench hand_wrench(const Vec3& x, const std::array<Vec3, kHandPoints>& p,
                   const std::array<Vec3, kHandPoints>& f, const Vec3& dp1,
                   const Vec3& dp2) noexcept {
  Wrench w = Wrench::Zero();
  for (int i = 0; i < kHandPoints; ++i) {
    w.head<3>() += f[static_cast<std::size_t>(i)];
    w.segment<3>(3) += (p[static_cast<std::size_t>(i)] - x).cross(f[static_cast<std::size_t>(i)]);
  }
  w[6] = f[kFinger1].dot(dp1) + f[kFinger2].dot(dp2);
  return w;
}

// ---------------------------------------------------------------------------------------
// HandRenderer

HandRenderer::HandRenderer(const Scene& scene, const device::Geometry& geometry)
    : scene_(scene), model_(geometry) {}

void HandRenderer::reset() noexcept {
  proxies_ = {};
  contact_ = HandContact{};
}

const HandContact& HandRenderer::render(const HandPose& h) noexcept {
  Vec3 f1, f2, df1, df2;
  model_.fingertips(h.rho, f1, f2);
  model_.fingertip_rates(h.rho, df1, df2);
  const std::array<Vec3, kHandPoints> local{scene_.tool_point, f1, f2};
  const Vec3 dp1 = h.R * df1;
  const Vec3 dp2 = h.R * df2;
  std::array<Vec3, kHandPoints> forces{};
  contact_.contacts = 0;
  for (int i = 0; i < kHandPoints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const Vec3 r = h.R * local[k];
    const Vec3 p = h.x + r;
    Vec3 v = h.v + h.w.cross(r);
    if (i == kFinger1) v += dp1 * h.rho_rate;
    if (i == kFinger2) v += dp2 * h.rho_rate;
    contact_.positions[k] = p;
    contact_.points[k] = proxies_[k].step(scene_, p, v);
    forces[k] = contact_.points[k].force;
    if (contact_.points[k].contact) ++contact_.contacts;
  }
  contact_.wrench = hand_wrench(h.x, contact_.positions, forces, dp1, dp2);
  const ProxyResult& a = contact_.points[kFinger1];
  const ProxyResult& b = contact_.points[kFinger2];
  contact_.grasping =
      a.contact && b.contact && a.object == b.object && a.normal.dot(b.normal) < 0.0;
  return contact_;
}

void HandRenderer::contacts(msg::ContactSet& out) const noexcept {
  out.count = 0;
  for (const ProxyResult& r : contact_.points) {
    if (!r.contact || out.count >= msg::kMaxContacts) continue;
    msg::Contact& c = out.contacts[out.count++];
    c.object_id = scene_.objects[static_cast<std::size_t>(r.object)].id;
    c.point = arr(r.proxy);
    c.normal = arr(r.normal);
    c.depth = r.depth;
    c.force = arr(r.force);
  }
}

// ---------------------------------------------------------------------------------------
// Config

void VirtualEnvConfig::validate() const {
  auto fail = [](const std::string& field, const std::string& why) {
    throw common::ConfigError(field, why);
  };
  if (device.empty()) fail("device", "empty topic prefix");
  if (name.empty()) fail("name", "empty environment name");
  if (!std::isfinite(rate_hz) || rate_hz < 100.0 || rate_hz > 4000.0) {
    fail("rate_hz", "must be in [100, 4000] Hz");
  }
  if (!std::isfinite(status_rate_hz) || status_rate_hz <= 0.0 || status_rate_hz > rate_hz) {
    fail("status_rate_hz", "must be in (0, rate_hz] Hz");
  }
  if (hold.count() <= 0) fail("hold", "must be > 0 s");
  if (!std::isfinite(fade_s) || fade_s <= 0.0 || fade_s > 10.0) {
    fail("fade_s", "must be in (0, 10] s");
  }
  if (!std::isfinite(max_force) || max_force <= 0.0) fail("max_force", "must be > 0 N");
  if (realtime.cpu >= 0 && !common::cpu_allowed(realtime.cpu)) {
    fail("realtime.cpu (--cpu)", "CPU " + std::to_string(realtime.cpu) +
                                     " is not available to this process (CPUs available: " +
                                     common::allowed_cpus() + "; -1: no pinning)");
  }
}

// ---------------------------------------------------------------------------------------
// VirtualEnvTask

VirtualEnvTask::VirtualEnvTask(const VirtualEnvConfig& config, const Scene& scene,
                               const device::Geometry& geometry,
                               common::Reader<cdhd::PoseGrasp>& poses,
                               common::Writer<cdhd::ForceCommand>& forces,
                               common::Writer<cdhd::ContactSet>& contacts,
                               common::Writer<cdhd::NodeStatus>& status, common::LoopWake* wake)
    : config_(config),
      device_id_(config.device_id != 0 ? config.device_id : msg::device_id_for(config.device)),
      hold_ns_(config.hold.count()),
      status_period_ns_(static_cast<std::int64_t>(std::llround(1e9 / config.status_rate_hz))),
      poses_(poses),
      forces_(forces),
      contacts_(contacts),
      status_(status),
      wake_(wake),
      renderer_(scene, geometry) {
  command_.source_id = config.source_id;
  contact_set_.source_id = config.source_id;
  node_status_.node_id = msg::device_id_for(config.name);
  node_status_.kind = msg::NodeKind::kVirtualEnv;
  node_status_.set_reason("waiting for measured_cp");
}

void VirtualEnvTask::activate(std::int64_t) noexcept {}

void VirtualEnvTask::deactivate(std::int64_t) noexcept {}

void VirtualEnvTask::cycle(std::int64_t now_ns, const msg::LoopTiming& timing) noexcept {
  ++cycle_count_;
  cycles_.store(cycle_count_, std::memory_order_relaxed);
  overruns_.store(timing.overruns, std::memory_order_relaxed);

  bool fresh = false;
  msg::PoseGrasp pose;
  if (poses_.read(pose)) {
    if (pose.device_id != device_id_) {
      foreign_.fetch_add(1, std::memory_order_relaxed);
    } else if (!valid_pose(pose)) {
      rejected_.fetch_add(1, std::memory_order_relaxed);
    } else {
      fresh = true;
      pose_ = pose;
      last_pose_ns_ = now_ns;
      have_pose_ = true;
    }
  }

  if (fresh) {
    if (lost_) {
      lost_ = false;  // poses are back: the proxies restart at the hand, force fades in
      renderer_.reset();
    }
    const HandContact& c = renderer_.render(hand_pose(pose_));
    wrench_ = c.wrench;
    const double fnorm = wrench_.head<3>().norm();
    if (fnorm > config_.max_force) wrench_ *= config_.max_force / fnorm;
    if (!wrench_.allFinite()) wrench_.setZero();
    poses_used_.fetch_add(1, std::memory_order_relaxed);
    if (c.contacts > 0) contact_cycles_.fetch_add(1, std::memory_order_relaxed);
    if (c.grasping) grasp_cycles_.fetch_add(1, std::memory_order_relaxed);
    for (std::size_t i = 0; i < kHandPoints; ++i) {
      if (c.points[i].contact && !in_contact_[i]) {
        contact_onsets_.fetch_add(1, std::memory_order_relaxed);
      }
      in_contact_[i] = c.points[i].contact;
    }
    renderer_.contacts(contact_set_);
  } else if (have_pose_ && !lost_ && now_ns - last_pose_ns_ > hold_ns_) {
    lost_ = true;  // the master is gone: fade out from the last wrench, forget the contacts
    zero_sent_ = false;
    zero_repeats_ = 0;
    silences_.fetch_add(1, std::memory_order_relaxed);
    renderer_.reset();
    in_contact_ = {};
    contact_set_.count = 0;
  }

  // The fade runs on time, not on cycles (cycles follow the poses).
  const double dt =
      last_cycle_ns_ == 0
          ? 1.0 / config_.rate_hz
          : std::clamp(1e-9 * static_cast<double>(now_ns - last_cycle_ns_), 0.0, 0.05);
  last_cycle_ns_ = now_ns;
  const double fade_step = dt / config_.fade_s;
  const double target = have_pose_ && !lost_ ? 1.0 : 0.0;
  weight_ = target > weight_ ? std::min(target, weight_ + fade_step)
                             : std::max(target, weight_ - fade_step);

  if (fresh || (lost_ && !zero_sent_)) {
    command_.header.stamp_ns = 0;  // stamped by the writer
    command_.pose_seq = pose_.header.seq;
    command_.pose_stamp_ns = pose_.header.stamp_ns;
    const Wrench w = weight_ * wrench_;
    for (int i = 0; i < 3; ++i) {
      command_.force[static_cast<std::size_t>(i)] = w[i];
      command_.torque[static_cast<std::size_t>(i)] = w[3 + i];
    }
    command_.grasp_moment = w[6];
    // On the receiving DDS thread (answer_on_receipt) written at once: no hand-off.
    (void)forces_.post_or_write_here(command_, cycle_runs_here());
    commands_.fetch_add(1, std::memory_order_relaxed);
    atomic_max(max_force_, w.head<3>().norm());
    atomic_max(max_grasp_, std::abs(w[6]));
    // Faded out: the zero command goes out kZeroRepeats times (best effort: one may be lost),
    // then the node stops commanding until poses return.
    if (lost_ && weight_ <= 0.0 && ++zero_repeats_ >= kZeroRepeats) zero_sent_ = true;
  }

  contact_set_.header.stamp_ns = 0;
  (void)contacts_.post(contact_set_);
  contact_sets_.fetch_add(1, std::memory_order_relaxed);

  msg::NodeState state = msg::NodeState::kStarting;
  std::uint32_t flags = 0;
  if (lost_) {
    state = msg::NodeState::kHolding;
    flags |= msg::kNodeMasterLost;
  } else if (have_pose_) {
    state = msg::NodeState::kActive;
    const HandContact& c = renderer_.last();
    if (c.contacts > 0) flags |= msg::kNodeInContact;
    if (c.grasping) flags |= msg::kNodeGrasping;
  }
  state_.store(static_cast<std::uint32_t>(state), std::memory_order_relaxed);
  flags_.store(flags, std::memory_order_relaxed);
  node_status_.state = state;
  node_status_.flags = flags;
  if (last_status_ns_ == 0 || now_ns - last_status_ns_ >= status_period_ns_) {
    last_status_ns_ = now_ns;
    post_status(now_ns, timing);
  }
}

void VirtualEnvTask::post_status(std::int64_t, const msg::LoopTiming& timing) noexcept {
  const common::ReaderStats r = poses_.stats();
  msg::NodeStatus& s = node_status_;
  s.header.stamp_ns = 0;
  s.cycles = cycle_count_;
  s.overruns = timing.overruns;
  s.received = r.received;
  s.lost = r.lost;
  s.rejected = rejected_.load(std::memory_order_relaxed);
  s.deadline_missed = r.deadline_missed;
  s.force = command_.force;
  s.grasp_moment = command_.grasp_moment;
  switch (s.state) {
    case msg::NodeState::kStarting:
      s.set_reason("waiting for measured_cp");
      break;
    case msg::NodeState::kHolding:
      s.set_reason("measured_cp silent beyond the hold: force faded out");
      break;
    default:
      if ((s.flags & msg::kNodeGrasping) != 0) {
        s.set_reason("rendering: pinch grasp");
      } else if ((s.flags & msg::kNodeInContact) != 0) {
        s.set_reason("rendering: in contact");
      } else {
        s.set_reason("rendering: free space");
      }
      break;
  }
  (void)status_.post(s);
  statuses_.fetch_add(1, std::memory_order_relaxed);
}

VirtualEnvStats VirtualEnvTask::stats() const noexcept {
  VirtualEnvStats s;
  s.cycles = cycles_.load(std::memory_order_relaxed);
  s.poses = poses_used_.load(std::memory_order_relaxed);
  s.rejected = rejected_.load(std::memory_order_relaxed);
  s.foreign_poses = foreign_.load(std::memory_order_relaxed);
  s.commands = commands_.load(std::memory_order_relaxed);
  s.contact_sets = contact_sets_.load(std::memory_order_relaxed);
  s.statuses = statuses_.load(std::memory_order_relaxed);
  s.silences = silences_.load(std::memory_order_relaxed);
  s.contact_cycles = contact_cycles_.load(std::memory_order_relaxed);
  s.contact_onsets = contact_onsets_.load(std::memory_order_relaxed);
  s.grasp_cycles = grasp_cycles_.load(std::memory_order_relaxed);
  s.overruns = overruns_.load(std::memory_order_relaxed);
  s.max_force = max_force_.load(std::memory_order_relaxed);
  s.max_grasp_moment = max_grasp_.load(std::memory_order_relaxed);
  s.state = static_cast<msg::NodeState>(state_.load(std::memory_order_relaxed));
  s.flags = flags_.load(std::memory_order_relaxed);
  return s;
}

// ---------------------------------------------------------------------------------------
// VirtualEnvNode

VirtualEnvNode::VirtualEnvNode(common::Participant& participant, VirtualEnvConfig config,
                               Scene scene, const device::Geometry& geometry)
    : config_(std::move(config)), scene_(std::move(scene)) {
  config_.validate();
  scene_.validate();
  const common::StreamQos pose_qos = common::stream_qos(config_.light_qos, topics::kMeasuredCp);
  common::WriterOptions wopt;
  wopt.publisher_thread = true;
  common::ReaderOptions<cdhd::PoseGrasp> ropt = pose_qos.reader_options<cdhd::PoseGrasp>();
  // A new pose (stored for the loop) is answered at once: on this DDS thread
  // (answer_on_receipt), else, or while a cycle runs, by waking the loop's cycle instead of
  // waiting for the next tick (loop_thread.hpp).
  if (config_.wake_on_pose || config_.answer_on_receipt) {
    ropt.on_sample = [this](const msg::PoseGrasp&, std::size_t) {
      VirtualEnvTask* task = answering_task_.load(std::memory_order_acquire);
      if (task != nullptr && task->run_cycle_here()) return;
      if (config_.wake_on_pose) wake_.notify();
    };
  }
  poses_ = std::make_unique<common::Reader<cdhd::PoseGrasp>>(
      participant, topics::topic_name(config_.device, topics::kMeasuredCp), pose_qos.reader_profile,
      std::move(ropt));
  forces_ = std::make_unique<common::Writer<cdhd::ForceCommand>>(
      participant, topics::topic_name(config_.device, topics::kServoCf),
      common::stream_qos(config_.light_qos, topics::kServoCf).writer_profile, wopt);
  contacts_ = std::make_unique<common::Writer<cdhd::ContactSet>>(
      participant, topics::topic_name(config_.name, topics::kContacts),
      common::stream_qos(config_.light_qos, topics::kContacts).writer_profile, wopt);
  status_ = std::make_unique<common::Writer<cdhd::NodeStatus>>(
      participant, topics::topic_name(config_.name, topics::kNodeStatus),
      topics::kNodeStatus.writer_profile, wopt);
  task_ = std::make_unique<VirtualEnvTask>(config_, scene_, geometry, *poses_, *forces_, *contacts_,
                                           *status_, config_.wake_on_pose ? &wake_ : nullptr);
  loop_ = std::make_unique<common::LoopThread>(*task_, config_.rate_hz, config_.realtime);
  if (config_.answer_on_receipt) answering_task_.store(task_.get(), std::memory_order_release);
}

VirtualEnvNode::~VirtualEnvNode() {
  stop();
  poses_.reset();  // first: its callback runs the task's cycles (no callback after this)
  loop_.reset();
  task_.reset();
  status_.reset();
  contacts_.reset();
  forces_.reset();
}

void VirtualEnvNode::start() {
  if (running_) return;
  loop_->start();
  running_ = true;
}

void VirtualEnvNode::stop() {
  if (!running_) return;
  loop_->request_stop();
  loop_->join();
  running_ = false;
}

bool VirtualEnvNode::wait_for_peer(std::chrono::milliseconds timeout) const {
  return poses_->wait_for_matched(1, timeout) && forces_->wait_for_matched(1, timeout);
}

}  // namespace cdhd::remote
