// Minimal force source (echo node).
#include "cdhd/remote/echo_node.hpp"

#include <algorithm>
#include <cdhd/common/errors.hpp>
#include <cdhd/common/stream_qos.hpp>
#include <cdhd/common/topics.hpp>
#include <cmath>
#include <string>

namespace cdhd::remote {

namespace topics = common::topics;
namespace msg = common::msg;

namespace {

void require_finite(const std::string& field, const msg::Vec3& v) {
  for (std::size_t i = 0; i < v.size(); ++i) {
    common::require_finite(field + "[" + std::to_string(i) + "]", v[i]);
  }
}

}  // namespace

void EchoConfig::validate() const {
  if (device.empty()) throw common::ConfigError("device", "empty topic prefix");
  require_finite("anchor", anchor);
  require_finite("force_offset", force_offset);
  require_finite("torque", torque);
  common::require_non_negative("stiffness", stiffness);  // N/m
  common::require_non_negative("damping", damping);      // N*s/m
  common::require_finite("grasp_moment", grasp_moment);
  common::require_positive("max_force", max_force);  // N
  if (hold.count() <= 0) throw common::ConfigError("hold", "must be > 0 s");
}

void echo_wrench(const EchoConfig& config, const msg::PoseGrasp& pose,
                 msg::ForceCommand& out) noexcept {
  out.source_id = config.source_id;
  out.pose_seq = pose.header.seq;
  out.pose_stamp_ns = pose.header.stamp_ns;
  double norm2 = 0.0;
  for (std::size_t i = 0; i < 3; ++i) {
    out.force[i] = config.force_offset[i] -
                   config.stiffness * (pose.position[i] - config.anchor[i]) -
                   config.damping * pose.linear_velocity[i];
    norm2 += out.force[i] * out.force[i];
  }
  const double norm = std::sqrt(norm2);
  if (!std::isfinite(norm)) {
    out.force = {0.0, 0.0, 0.0};  // a non-finite pose gets no force, never a NaN
  } else if (norm > config.max_force) {
    const double scale = config.max_force / norm;
    for (double& f : out.force) f *= scale;
  }
  out.torque = config.torque;
  out.grasp_moment = config.grasp_moment;
}

EchoNode::EchoNode(common::Participant& participant, EchoConfig config,
                   std::function<void(const EchoEvent&)> on_event)
    : config_(std::move(config)), on_event_(std::move(on_event)), created_ns_(now_ns()) {
  config_.validate();
  device_id_ = config_.device_id != 0 ? config_.device_id : msg::device_id_for(config_.device);
  writer_ = std::make_unique<common::Writer<cdhd::ForceCommand>>(
      participant, topics::topic_name(config_.device, topics::kServoCf),
      common::stream_qos(config_.light_qos, topics::kServoCf).writer_profile);
  // Light: the reader layer counts the pose stream's deadline (the profiles carry none).
  const common::StreamQos pose_qos = common::stream_qos(config_.light_qos, topics::kMeasuredCp);
  common::ReaderOptions<cdhd::PoseGrasp> options = pose_qos.reader_options<cdhd::PoseGrasp>();
  options.on_sample = [this](const msg::PoseGrasp& pose, std::size_t) { answer(pose); };
  reader_ = std::make_unique<common::Reader<cdhd::PoseGrasp>>(
      participant, topics::topic_name(config_.device, topics::kMeasuredCp), pose_qos.reader_profile,
      std::move(options));
  watchdog_ = std::thread([this] { watch(); });
  ready_.store(true, std::memory_order_release);
}

EchoNode::~EchoNode() {
  // Callbacks first, then the watchdog, then the entities: answer() (on a Fast DDS thread)
  // writes with writer_ and its events read stats(), and the watchdog's events read stats()
  // too, which reads reader_ and writer_. Resetting reader_ first (as before) nulled it
  // while both could still run: the watchdog's "silent" event during the DataReader's
  // deletion (slow on a loaded machine: longer than the hold) crashed cdhd-echo at exit.
  ready_.store(false, std::memory_order_release);
  reader_->close();  // no answer() runs after this; a running one has returned
  {
    const std::lock_guard<std::mutex> lock(stop_mutex_);
    stop_ = true;
  }
  stop_cv_.notify_all();
  if (watchdog_.joinable()) watchdog_.join();
  reader_.reset();
  writer_.reset();
}

std::int64_t EchoNode::now_ns() noexcept {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

void EchoNode::answer(const msg::PoseGrasp& pose) {
  if (!ready_.load(std::memory_order_acquire)) return;  // still being constructed
  if (pose.device_id != device_id_) {  // another device's master on this topic: not ours
    foreign_poses_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  const std::int64_t now = now_ns();
  const std::int64_t previous = last_pose_ns_.exchange(now);
  if (!commanding_.exchange(true) && on_event_) {
    EchoEvent e;
    e.kind = EchoEvent::Kind::kReceiving;
    e.first = previous == 0;
    e.elapsed = std::chrono::nanoseconds(now - (previous == 0 ? created_ns_ : previous));
    e.stats = stats();
    on_event_(e);
  }
  echo_wrench(config_, pose, command_);
  command_.header.stamp_ns = 0;  // stamped by the writer
  (void)writer_->write(command_);
}

void EchoNode::watch() {
  // Checked every hold / 5 (at least every 10 ms, at most every 1 ms): the silence is seen
  // between hold and 1.2 hold after the last pose.
  const auto step = std::clamp<std::chrono::nanoseconds>(
      config_.hold / 5, std::chrono::milliseconds(1), std::chrono::milliseconds(10));
  std::unique_lock<std::mutex> lock(stop_mutex_);
  while (!stop_cv_.wait_for(lock, step, [this] { return stop_; })) {
    if (!commanding_.load()) continue;
    const std::int64_t last = last_pose_ns_.load();
    const std::int64_t silent = now_ns() - last;
    if (silent <= config_.hold.count()) continue;
    bool expected = true;
    // A pose that arrives meanwhile restarts commanding (answer() sets it after the stamp).
    if (last_pose_ns_.load() != last || !commanding_.compare_exchange_strong(expected, false)) {
      continue;
    }
    silences_.fetch_add(1);
    if (on_event_) {
      EchoEvent e;
      e.kind = EchoEvent::Kind::kSilent;
      e.elapsed = std::chrono::nanoseconds(silent);
      e.stats = stats();
      on_event_(e);
    }
  }
}

EchoStats EchoNode::stats() const noexcept {
  const common::ReaderStats r = reader_->stats();
  const common::WriterStats w = writer_->stats();
  EchoStats s;
  s.poses = r.received;
  s.poses_lost = r.lost;
  s.answered = w.sent;
  s.failed = w.failed;
  s.silences = silences_.load();
  s.commanding = commanding_.load();
  s.foreign_poses = foreign_poses_.load();
  return s;
}

bool EchoNode::wait_for_peer(std::chrono::milliseconds timeout) const {
  return reader_->wait_for_matched(1, timeout) && writer_->wait_for_matched(1, timeout);
}

}  // namespace cdhd::remote
