// The robot node (robot_sim_node.hpp).
#include "cdhd/remote/robot_sim_node.hpp"

#include <cdhd/common/clock.hpp>
#include <cdhd/common/config_error.hpp>
#include <cdhd/common/topics.hpp>
#include <cdhd/common/yaml_binding.hpp>
#include <cmath>

#include "mapper_robot_common.hpp"

namespace cdhd::remote {

namespace msg = common::msg;
namespace topics = common::topics;

// ---------------------------------------------------------------------------------------
// Config

void RobotNodeConfig::validate() const {
  detail::require_name(robot, "robot");
  if (backend != "sim") {
    throw common::ConfigError("backend", "'" + backend + "' is not a robot backend (known: sim)");
  }
  detail::validate_rates(rate_hz, status_rate_hz);
  common::require_range("command_hold_s", command_hold_s, 0.002, 1.0);
  sim.validate();
}

namespace {

void bind_node(common::YamlSchema& s, RobotNodeConfig& c) {
  s.text("robot", &c.robot,
         {.pattern = detail::kNamePattern,
          .optional = true,
          .doc = "robot name (topic prefix, <robot>/status)"});
  s.integer("robot_id", &c.robot_id,
            {.min = 0,
             .max = 4294967295LL,
             .optional = true,
             .doc = "robot id on every sample (0: derived from robot)"});
  s.text("backend", &c.backend,
         {.pattern = "sim", .optional = true, .doc = "robot backend (sim: the simulator)"});
  detail::bind_rates(s, c.rate_hz, c.status_rate_hz, "<robot>/status rate");
  s.number("command_hold_s", &c.command_hold_s,
           {.min = 0.002,
            .max = 1,
            .unit = "s",
            .optional = true,
            .doc = "servo_cp silent longer: the tool holds where it is"});
  s.boolean("step_on_command", &c.step_on_command,
            {.optional = true,
             .doc = "a new servo_cp is applied at once (one step on the DDS thread that "
                    "received it, the state answering it written at once); false: at the next "
                    "tick"});
  detail::bind_stream_qos(s, &c.light_qos);
  s.section("realtime",
            [&](common::YamlSchema& r) { common::bind_realtime_options(r, c.realtime); },
            {.optional = true, .doc = "loop thread real-time settings"});
  s.section("sim", [&](common::YamlSchema& m) { SimRobotConfig::bind(m, c.sim); },
            {.optional = true, .doc = "the simulated tool and tissue (docs/remote.md)"});
}

}  // namespace

RobotNodeConfig RobotNodeConfig::parse(const std::string& text, const std::string& origin) {
  return detail::parse_config<RobotNodeConfig>(text, origin, bind_node);
}

RobotNodeConfig RobotNodeConfig::load(const std::string& path) {
  return parse(common::read_config_file(path, "robot config"), path);
}

std::string RobotNodeConfig::describe() {
  return detail::describe_config<RobotNodeConfig>(bind_node);
}

std::unique_ptr<RobotBackend> make_robot_backend(const RobotNodeConfig& config) {
  if (config.backend == "sim") return std::make_unique<SimRobot>(config.sim);
  throw common::ConfigError("backend", "'" + config.backend + "' is not a robot backend");
}

// ---------------------------------------------------------------------------------------
// Node

namespace {

bool usable(const msg::RobotPose& p) noexcept {
  for (double x : p.position) {
    if (!std::isfinite(x)) return false;
  }
  double n2 = 0.0;
  for (double q : p.orientation) n2 += q * q;
  return std::isfinite(p.jaw) && std::isfinite(n2) && n2 > 0.81 && n2 < 1.21;
}

}  // namespace

RobotNode::RobotNode(common::Participant& participant, RobotNodeConfig config,
                     std::unique_ptr<RobotBackend> backend)
    : config_(std::move(config)), backend_(std::move(backend)) {
  config_.validate();
  if (!backend_) throw common::ConfigError("backend", "no backend given");
  robot_id_ = config_.robot_id != 0 ? config_.robot_id : msg::device_id_for(config_.robot);
  command_hold_ns_ = static_cast<std::int64_t>(config_.command_hold_s * 1e9);
  status_every_ = static_cast<std::uint64_t>(
      std::max(1.0, std::round(config_.rate_hz / config_.status_rate_hz)));
  reason_waiting_ = "waiting for " + config_.robot + "/servo_cp";
  reason_holding_ = config_.robot + "/servo_cp silent > " +
                    std::to_string(static_cast<int>(config_.command_hold_s * 1000.0)) +
                    " ms: tool held where it is";
  reason_active_ =
      "following " + config_.robot + "/servo_cp (" + std::string(backend_->name()) + " backend)";
  reason_ = reason_waiting_;
  meas_ = backend_->initial();

  // Every 1 kHz stream of this node has the same profiles (common/stream_qos.hpp).
  const common::StreamQos p = common::stream_qos(config_.light_qos, topics::kRobotServoCp);
  common::WriterOptions wopt;
  wopt.publisher_thread = true;
  pose_writer_ = std::make_unique<common::Writer<cdhd::RobotPose>>(
      participant, topics::topic_name(config_.robot, topics::kRobotMeasuredCp), p.writer_profile,
      wopt);
  wrench_writer_ = std::make_unique<common::Writer<cdhd::RobotWrench>>(
      participant, topics::topic_name(config_.robot, topics::kRobotMeasuredCf), p.writer_profile,
      wopt);
  status_writer_ = std::make_unique<common::Writer<cdhd::NodeStatus>>(
      participant, topics::topic_name(config_.robot, topics::kNodeStatus),
      topics::kNodeStatus.writer_profile, wopt);
  common::ReaderOptions<cdhd::RobotPose> command_options = p.reader_options<cdhd::RobotPose>();
  if (config_.step_on_command) {  // else (or while a cycle runs) it waits for the next tick
    command_options.on_sample = [this](const msg::RobotPose&, std::size_t) {
      (void)run_cycle_here();
    };
  }
  command_reader_ = std::make_unique<common::Reader<cdhd::RobotPose>>(
      participant, topics::topic_name(config_.robot, topics::kRobotServoCp), p.reader_profile,
      std::move(command_options));
  pose_out_.robot_id = robot_id_;
  wrench_out_.robot_id = robot_id_;
  status_.node_id = robot_id_;
  status_.kind = backend_->kind();
}

RobotNode::~RobotNode() {
  command_reader_.reset();
  pose_writer_.reset();
  wrench_writer_.reset();
  status_writer_.reset();
}

void RobotNode::activate(std::int64_t now_ns) noexcept {
  last_ns_ = now_ns;
}

void RobotNode::deactivate(std::int64_t) noexcept {
  reason_ = "stopped";
  state_value_ = msg::NodeState::kWaiting;
  state_.store(static_cast<std::uint32_t>(state_value_), std::memory_order_relaxed);
  post_status(msg::LoopTiming{});
}

void RobotNode::cycle(std::int64_t now_ns, const msg::LoopTiming& timing) noexcept {
  ++cycle_count_;
  cycles_.fetch_add(1, std::memory_order_relaxed);
  overruns_.store(timing.overruns, std::memory_order_relaxed);
  if (command_reader_->read(sample_)) {
    if (sample_.robot_id != robot_id_) {
      foreign_.fetch_add(1, std::memory_order_relaxed);
    } else if (!usable(sample_)) {
      rejected_.fetch_add(1, std::memory_order_relaxed);
    } else {
      command_.position = sample_.position;
      command_.orientation = sample_.orientation;
      command_.jaw = sample_.jaw;
      command_rx_ns_ = static_cast<std::int64_t>(command_reader_->slot_status(0).last_receive_ns);
      applied_seq_ = sample_.header.seq;
      applied_stamp_ns_ = sample_.header.stamp_ns;
      command_age_.add(static_cast<std::int64_t>(common::wire_clock_ns()) -
                       static_cast<std::int64_t>(sample_.header.stamp_ns));
      commands_.fetch_add(1, std::memory_order_relaxed);
    }
  }
  const bool have = command_rx_ns_ != 0;
  const bool fresh = have && now_ns - command_rx_ns_ <= command_hold_ns_;
  if (have && !fresh && !command_lost_) command_losses_.fetch_add(1, std::memory_order_relaxed);
  command_lost_ = have && !fresh;

  const double dt =
      last_ns_ == 0 ? 1.0 / config_.rate_hz : 1e-9 * static_cast<double>(now_ns - last_ns_);
  last_ns_ = now_ns;
  backend_->update(dt, fresh ? &command_ : nullptr, meas_);

  pose_out_.header = {};
  pose_out_.position = meas_.position;
  pose_out_.orientation = meas_.orientation;
  pose_out_.jaw = meas_.jaw;
  pose_out_.command_seq = applied_seq_;  // the servo_cp this state answers (end-to-end timing)
  pose_out_.command_stamp_ns = applied_stamp_ns_;
  // On the receiving DDS thread (step_on_command) the state is written at once.
  (void)pose_writer_->post_or_write_here(pose_out_, cycle_runs_here());
  wrench_out_.header = {};
  wrench_out_.force = meas_.force;
  wrench_out_.torque = meas_.torque;
  wrench_out_.jaw_effort = meas_.jaw_effort;
  wrench_out_.command_seq = applied_seq_;
  wrench_out_.command_stamp_ns = applied_stamp_ns_;
  (void)wrench_writer_->post_or_write_here(wrench_out_, cycle_runs_here());
  published_.fetch_add(1, std::memory_order_relaxed);

  std::uint32_t flags = 0;
  if (meas_.in_contact) {
    flags |= msg::kNodeInContact;
    contact_cycles_.fetch_add(1, std::memory_order_relaxed);
  }
  if (meas_.grasping) {
    flags |= msg::kNodeGrasping;
    grasp_cycles_.fetch_add(1, std::memory_order_relaxed);
  }
  if (!have) {
    state_value_ = msg::NodeState::kWaiting;
    reason_ = reason_waiting_;
  } else if (!fresh) {
    state_value_ = msg::NodeState::kHolding;
    flags |= msg::kNodePeerLost;
    reason_ = reason_holding_;
    holding_cycles_.fetch_add(1, std::memory_order_relaxed);
  } else {
    state_value_ = msg::NodeState::kActive;
    reason_ = reason_active_;
  }
  flags_value_ = flags;
  state_.store(static_cast<std::uint32_t>(state_value_), std::memory_order_relaxed);
  flags_.store(flags, std::memory_order_relaxed);
  if (cycle_count_ % status_every_ == 1 || status_every_ == 1) post_status(timing);
}

void RobotNode::post_status(const msg::LoopTiming& timing) noexcept {
  const common::ReaderStats r = command_reader_->stats();
  status_.header = {};
  status_.state = state_value_;
  status_.flags = flags_value_;
  status_.cycles = cycles_.load(std::memory_order_relaxed);
  status_.overruns = timing.overruns;
  status_.received = r.received;
  status_.lost = r.lost;
  status_.rejected = rejected_.load(std::memory_order_relaxed);
  status_.deadline_missed = r.deadline_missed;
  status_.round_trip_p50_us = 1e-3 * static_cast<double>(command_age_.percentile(0.5));
  status_.round_trip_p99_us = 1e-3 * static_cast<double>(command_age_.percentile(0.99));
  status_.force = meas_.force;
  status_.grasp_moment = meas_.jaw_effort;
  status_.set_reason(reason_);
  status_writer_->post(status_);
}

bool RobotNode::wait_for_peers(std::chrono::milliseconds timeout) const {
  return command_reader_->wait_for_matched(1, timeout) &&
         pose_writer_->wait_for_matched(1, timeout) && wrench_writer_->wait_for_matched(1, timeout);
}

RobotNodeStats RobotNode::stats() const noexcept {
  RobotNodeStats s;
  s.state = static_cast<msg::NodeState>(state_.load(std::memory_order_relaxed));
  s.flags = flags_.load(std::memory_order_relaxed);
  s.cycles = cycles_.load(std::memory_order_relaxed);
  s.commands = commands_.load(std::memory_order_relaxed);
  s.foreign = foreign_.load(std::memory_order_relaxed);
  s.rejected = rejected_.load(std::memory_order_relaxed);
  s.published = published_.load(std::memory_order_relaxed);
  s.command_losses = command_losses_.load(std::memory_order_relaxed);
  s.holding_cycles = holding_cycles_.load(std::memory_order_relaxed);
  s.contact_cycles = contact_cycles_.load(std::memory_order_relaxed);
  s.grasp_cycles = grasp_cycles_.load(std::memory_order_relaxed);
  s.overruns = overruns_.load(std::memory_order_relaxed);
  return s;
}

common::ReaderStats RobotNode::command_reader_stats() const noexcept {
  return command_reader_->stats();
}
common::WriterStats RobotNode::measured_cp_writer_stats() const noexcept {
  return pose_writer_->stats();
}

}  // namespace cdhd::remote
