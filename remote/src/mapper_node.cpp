// The slave-robot mapper node (mapper_node.hpp).
#include "cdhd/remote/mapper_node.hpp"

#include <cdhd/common/clock.hpp>
#include <cdhd/common/config_error.hpp>
#include <cdhd/common/topics.hpp>
#include <cdhd/common/yaml_binding.hpp>
#include <cmath>
#include <fstream>
#include <sstream>

#include "mapper_robot_common.hpp"

namespace cdhd::remote {

namespace msg = common::msg;
namespace topics = common::topics;

// ---------------------------------------------------------------------------------------
// Config

void MapperNodeConfig::validate() const {
  detail::require_name(device, "device");
  detail::require_name(robot, "robot");
  detail::require_name(name, "name");
  if (source_id == 0) throw common::ConfigError("source_id", "must be >= 1");
  detail::validate_rates(rate_hz, status_rate_hz);
  common::require_range("robot_answer_wait_s", robot_answer_wait_s, 0.0, 0.001);
  mapping.validate();
}

namespace {

void bind_node(common::YamlSchema& s, MapperNodeConfig& c) {
  detail::bind_names(s, c.device, c.robot, c.name, c.device_id, c.robot_id);
  s.integer("source_id", &c.source_id,
            {.min = 1,
             .max = 4294967295LL,
             .optional = true,
             .doc = "key of the mapper's servo_cf instance (the master's source id)"});
  detail::bind_rates(s, c.rate_hz, c.status_rate_hz, "<name>/status rate");
  detail::bind_stream_qos(s, &c.light_qos);
  s.boolean("wake_on_pose", &c.wake_on_pose,
            {.optional = true,
             .doc = "a new master pose starts a cycle at once (answered without waiting for "
                    "the next tick; cycles follow the inputs, at most 4 x rate_hz), and so does a "
                    "robot state an answer waits for; false: fixed rate"});
  s.boolean("answer_on_receipt", &c.answer_on_receipt,
            {.optional = true,
             .doc = "the DDS thread that receives a master pose or robot wrench runs the cycle "
                    "and writes servo_cp / servo_cf at once (no thread hand-off); false: "
                    "every cycle on the loop thread"});
  s.number("robot_answer_wait_s", &c.robot_answer_wait_s,
           {.min = 0,
            .max = 0.001,
            .unit = "s",
            .optional = true,
            .doc = "a pose's servo_cf waits for the robot state answering it, at most this "
                   "long (or to the next pose); 0: answered at once with the newest force"});
  s.section("realtime",
            [&](common::YamlSchema& r) { common::bind_realtime_options(r, c.realtime); },
            {.optional = true, .doc = "loop thread real-time settings"});
  s.section("mapping", [&](common::YamlSchema& m) { MapperConfig::bind(m, c.mapping); },
            {.optional = true, .doc = "the master -> robot mapping (docs/remote.md)"});
}

}  // namespace

MapperNodeConfig MapperNodeConfig::parse(const std::string& text, const std::string& origin) {
  return detail::parse_config<MapperNodeConfig>(text, origin, bind_node);
}

MapperNodeConfig MapperNodeConfig::load(const std::string& path) {
  return parse(common::read_config_file(path, "mapper config"), path);
}

std::string MapperNodeConfig::describe() {
  return detail::describe_config<MapperNodeConfig>(bind_node);
}

// ---------------------------------------------------------------------------------------
// Node

MapperNode::MapperNode(common::Participant& participant, MapperNodeConfig config)
    : config_(std::move(config)),
      device_id_(config_.device_id != 0 ? config_.device_id : msg::device_id_for(config_.device)),
      robot_id_(config_.robot_id != 0 ? config_.robot_id : msg::device_id_for(config_.robot)),
      node_id_(msg::device_id_for(config_.name)),
      mapper_((config_.validate(), config_.mapping), config_.device, config_.robot) {
  period_ns_ = static_cast<std::int64_t>(std::llround(1e9 / config_.rate_hz));
  status_period_ns_ = static_cast<std::int64_t>(std::llround(1e9 / config_.status_rate_hz));
  answer_wait_ns_ = static_cast<std::int64_t>(std::llround(config_.robot_answer_wait_s * 1e9));
  // Every 1 kHz stream of this node has the same profiles (common/stream_qos.hpp).
  const common::StreamQos p = common::stream_qos(config_.light_qos, topics::kRobotServoCp);
  common::WriterOptions wopt;
  wopt.publisher_thread = true;
  servo_cp_writer_ = std::make_unique<common::Writer<cdhd::RobotPose>>(
      participant, topics::topic_name(config_.robot, topics::kRobotServoCp), p.writer_profile,
      wopt);
  servo_cf_writer_ = std::make_unique<common::Writer<cdhd::ForceCommand>>(
      participant, topics::topic_name(config_.device, topics::kServoCf), p.writer_profile, wopt);
  status_writer_ = std::make_unique<common::Writer<cdhd::NodeStatus>>(
      participant, topics::topic_name(config_.name, topics::kNodeStatus),
      topics::kNodeStatus.writer_profile, wopt);
  common::ReaderOptions<cdhd::PoseGrasp> master_options = p.reader_options<cdhd::PoseGrasp>();
  common::ReaderOptions<cdhd::RobotWrench> wrench_options = p.reader_options<cdhd::RobotWrench>();
  // A new master pose (stored for the loop) is handled at once, not at the next tick: the
  // robot commanded and the pose answered on this DDS thread (answer_on_receipt), else (or
  // while a cycle runs) by waking the loop's cycle (loop_thread.hpp). So is a robot wrench
  // that a pose's answer waits for (robot_answer_wait_s).
  auto on_input = [this] {
    if (config_.answer_on_receipt && run_cycle_here()) return;
    if (config_.wake_on_pose) wake_.notify();
  };
  if (config_.wake_on_pose || config_.answer_on_receipt) {
    master_options.on_sample = [on_input](const msg::PoseGrasp&, std::size_t) { on_input(); };
    if (answer_wait_ns_ > 0) {
      wrench_options.on_sample = [on_input](const msg::RobotWrench&, std::size_t) { on_input(); };
    }
  }
  master_reader_ = std::make_unique<common::Reader<cdhd::PoseGrasp>>(
      participant, topics::topic_name(config_.device, topics::kMeasuredCp), p.reader_profile,
      std::move(master_options));
  robot_pose_reader_ = std::make_unique<common::Reader<cdhd::RobotPose>>(
      participant, topics::topic_name(config_.robot, topics::kRobotMeasuredCp), p.reader_profile,
      p.reader_options<cdhd::RobotPose>());
  robot_wrench_reader_ = std::make_unique<common::Reader<cdhd::RobotWrench>>(
      participant, topics::topic_name(config_.robot, topics::kRobotMeasuredCf), p.reader_profile,
      std::move(wrench_options));
  status_.node_id = node_id_;
  status_.kind = msg::NodeKind::kMapper;
  servo_cp_.robot_id = robot_id_;
  answer_cmd_.source_id = config_.source_id;
}

MapperNode::~MapperNode() {
  // Readers first (no more samples), then the writers' publisher threads.
  master_reader_.reset();
  robot_pose_reader_.reset();
  robot_wrench_reader_.reset();
  servo_cp_writer_.reset();
  servo_cf_writer_.reset();
  status_writer_.reset();
}

void MapperNode::activate(std::int64_t) noexcept {}

void MapperNode::deactivate(std::int64_t now_ns) noexcept {
  // A last status saying the node stops (the robot holds its own pose from here).
  out_.state = msg::NodeState::kWaiting;
  out_.reason = "stopped";
  state_.store(static_cast<std::uint32_t>(out_.state), std::memory_order_relaxed);
  post_status(now_ns, msg::LoopTiming{});
}

void MapperNode::cycle(std::int64_t now_ns, const msg::LoopTiming& timing) noexcept {
  cycles_.fetch_add(1, std::memory_order_relaxed);
  overruns_.store(timing.overruns, std::memory_order_relaxed);
  const std::uint64_t wire_now = common::wire_clock_ns();
  auto age = [wire_now](std::uint64_t stamp) {
    return static_cast<std::int64_t>(wire_now) - static_cast<std::int64_t>(stamp);
  };

  bool new_pose = false;
  if (master_reader_->read(pose_)) {
    if (pose_.device_id != device_id_) {
      foreign_.fetch_add(1, std::memory_order_relaxed);
    } else if (mapper_.set_master(pose_, static_cast<std::int64_t>(
                                             master_reader_->slot_status(0).last_receive_ns))) {
      master_poses_.fetch_add(1, std::memory_order_relaxed);
      pose_age_.add(age(pose_.header.stamp_ns));
      // A pose still waiting for its robot state is answered now, with the newest force.
      if (answer_pending_) answer();
      new_pose = true;
      answer_pending_ = true;
      pending_since_ns_ = now_ns;
      pending_servo_seq_ = 0;
      pending_answer_seq_ = pose_.header.seq;
      pending_answer_stamp_ = pose_.header.stamp_ns;
      master_stamp_ns_ = pose_.header.stamp_ns;
    }
  }
  if (robot_pose_reader_->read(robot_pose_)) {
    if (robot_pose_.robot_id != robot_id_) {
      foreign_.fetch_add(1, std::memory_order_relaxed);
    } else if (mapper_.set_robot_pose(
                   robot_pose_,
                   static_cast<std::int64_t>(robot_pose_reader_->slot_status(0).last_receive_ns))) {
      robot_poses_.fetch_add(1, std::memory_order_relaxed);
      robot_age_.add(age(robot_pose_.header.stamp_ns));
    }
  }
  if (robot_wrench_reader_->read(robot_wrench_)) {
    if (robot_wrench_.robot_id != robot_id_) {
      foreign_.fetch_add(1, std::memory_order_relaxed);
    } else if (mapper_.set_robot_wrench(
                   robot_wrench_, static_cast<std::int64_t>(
                                      robot_wrench_reader_->slot_status(0).last_receive_ns))) {
      robot_wrenches_.fetch_add(1, std::memory_order_relaxed);
      robot_command_seq_ = robot_wrench_.command_seq;
    }
  }

  mapper_.step(now_ns, out_);

  // The robot is commanded with each new master pose, and at the loop rate while the poses
  // pause; not again in a cycle run for a robot state (that would double both rates).
  if (out_.command_robot && (new_pose || now_ns - last_servo_ns_ >= period_ns_ / 2)) {
    last_servo_ns_ = now_ns;
    servo_cp_.header = {};
    servo_cp_.position = out_.position;
    servo_cp_.orientation = out_.orientation;
    servo_cp_.jaw = out_.jaw;
    const std::uint64_t seq = servo_cp_writer_->post_or_write_here(servo_cp_, cycle_runs_here());
    origin_[seq % kOriginRing] = {seq, master_stamp_ns_};
    if (new_pose) pending_servo_seq_ = seq;
    commands_.fetch_add(1, std::memory_order_relaxed);
  }
  // One answer per new master pose, echoing it: once the robot state answering its servo_cp
  // is here (its force then answers this pose), at once when no servo_cp went out for it,
  // else after robot_answer_wait_s.
  if (answer_pending_ && (pending_servo_seq_ == 0 || robot_command_seq_ >= pending_servo_seq_ ||
                          now_ns - pending_since_ns_ >= answer_wait_ns_)) {
    answer();
  }

  if (out_.state == msg::NodeState::kHolding)
    holding_cycles_.fetch_add(1, std::memory_order_relaxed);
  const MapperCounters& c = mapper_.counters();
  state_.store(static_cast<std::uint32_t>(out_.state), std::memory_order_relaxed);
  flags_.store(out_.flags, std::memory_order_relaxed);
  rejected_.store(c.rejected, std::memory_order_relaxed);
  engagements_.store(c.engagements, std::memory_order_relaxed);
  clutches_.store(c.clutches, std::memory_order_relaxed);
  alignments_.store(c.alignments, std::memory_order_relaxed);
  presence_losses_.store(c.presence_losses, std::memory_order_relaxed);
  master_losses_.store(c.master_losses, std::memory_order_relaxed);
  robot_losses_.store(c.robot_losses, std::memory_order_relaxed);

  if (now_ns - last_status_ns_ >= status_period_ns_) {
    last_status_ns_ = now_ns;
    post_status(now_ns, timing);
  }
}

void MapperNode::answer() noexcept {
  answer_cmd_.header = {};
  answer_cmd_.pose_seq = pending_answer_seq_;
  answer_cmd_.pose_stamp_ns = pending_answer_stamp_;
  const OriginEntry& o = origin_[robot_command_seq_ % kOriginRing];
  answer_cmd_.origin_stamp_ns =
      (robot_command_seq_ != 0 && o.servo_seq == robot_command_seq_) ? o.pose_stamp_ns : 0;
  answer_cmd_.force = out_.force;
  answer_cmd_.torque = out_.torque;
  answer_cmd_.grasp_moment = out_.grasp_moment;
  (void)servo_cf_writer_->post_or_write_here(answer_cmd_, cycle_runs_here());
  answer_.add(static_cast<std::int64_t>(common::wire_clock_ns()) -
              static_cast<std::int64_t>(pending_answer_stamp_));
  answers_.fetch_add(1, std::memory_order_relaxed);
  answer_pending_ = false;
}

void MapperNode::post_status(std::int64_t, const msg::LoopTiming& timing) noexcept {
  const common::ReaderStats m = master_reader_->stats();
  const common::ReaderStats rp = robot_pose_reader_->stats();
  const common::ReaderStats rw = robot_wrench_reader_->stats();
  status_.header = {};
  status_.state = out_.state;
  status_.flags = out_.flags;
  status_.cycles = cycles_.load(std::memory_order_relaxed);
  status_.overruns = timing.overruns;
  status_.received = m.received;
  status_.lost = m.lost + rp.lost + rw.lost;
  status_.rejected = mapper_.counters().rejected;
  status_.deadline_missed = m.deadline_missed + rp.deadline_missed + rw.deadline_missed;
  status_.round_trip_p50_us = 1e-3 * static_cast<double>(answer_.percentile(0.5));
  status_.round_trip_p99_us = 1e-3 * static_cast<double>(answer_.percentile(0.99));
  status_.force = out_.force;
  status_.grasp_moment = out_.grasp_moment;
  status_.set_reason(out_.reason);
  status_writer_->post(status_);
}

bool MapperNode::wait_for_peers(std::chrono::milliseconds timeout) const {
  return master_reader_->wait_for_matched(1, timeout) &&
         robot_pose_reader_->wait_for_matched(1, timeout) &&
         robot_wrench_reader_->wait_for_matched(1, timeout) &&
         servo_cp_writer_->wait_for_matched(1, timeout) &&
         servo_cf_writer_->wait_for_matched(1, timeout);
}

MapperNodeStats MapperNode::stats() const noexcept {
  MapperNodeStats s;
  s.state = static_cast<msg::NodeState>(state_.load(std::memory_order_relaxed));
  s.flags = flags_.load(std::memory_order_relaxed);
  s.cycles = cycles_.load(std::memory_order_relaxed);
  s.master_poses = master_poses_.load(std::memory_order_relaxed);
  s.robot_poses = robot_poses_.load(std::memory_order_relaxed);
  s.robot_wrenches = robot_wrenches_.load(std::memory_order_relaxed);
  s.answers = answers_.load(std::memory_order_relaxed);
  s.commands = commands_.load(std::memory_order_relaxed);
  s.foreign = foreign_.load(std::memory_order_relaxed);
  s.rejected = rejected_.load(std::memory_order_relaxed);
  s.engagements = engagements_.load(std::memory_order_relaxed);
  s.clutches = clutches_.load(std::memory_order_relaxed);
  s.alignments = alignments_.load(std::memory_order_relaxed);
  s.presence_losses = presence_losses_.load(std::memory_order_relaxed);
  s.master_losses = master_losses_.load(std::memory_order_relaxed);
  s.robot_losses = robot_losses_.load(std::memory_order_relaxed);
  s.holding_cycles = holding_cycles_.load(std::memory_order_relaxed);
  s.overruns = overruns_.load(std::memory_order_relaxed);
  return s;
}

common::ReaderStats MapperNode::master_reader_stats() const noexcept {
  return master_reader_->stats();
}
common::ReaderStats MapperNode::robot_pose_reader_stats() const noexcept {
  return robot_pose_reader_->stats();
}
common::ReaderStats MapperNode::robot_wrench_reader_stats() const noexcept {
  return robot_wrench_reader_->stats();
}
common::WriterStats MapperNode::servo_cp_writer_stats() const noexcept {
  return servo_cp_writer_->stats();
}
common::WriterStats MapperNode::servo_cf_writer_stats() const noexcept {
  return servo_cf_writer_->stats();
}

}  // namespace cdhd::remote
