// The monitor's DDS side: queued readers and the command writer.
#include "cdhd/remote/monitor_node.hpp"

#include <cdhd/common/topics.hpp>

namespace cdhd::remote {

namespace topics = common::topics;
namespace msg = common::msg;

namespace {

template <typename Wire>
common::ReaderOptions<Wire> queued(std::size_t depth) {
  common::ReaderOptions<Wire> o;
  o.queue_depth = depth;
  return o;
}

constexpr std::uint32_t kIssuerSalt = 0x6d6f6e00u;  // "mon\0": issuer id of the monitor

}  // namespace

struct MonitorNode::Impl {
  Impl(common::Participant& p, const MonitorConfig& c, const MonitorQueues& q)
      : config(c),
        device_id(c.effective_device_id()),
        pose(p, topics::topic_name(c.device, topics::kMeasuredCp),
             topics::kLightStreamReaderProfile, queued<::cdhd::PoseGrasp>(q.pose)),
        force(p, topics::topic_name(c.device, topics::kServoCf), topics::kLightStreamReaderProfile,
              queued<::cdhd::ForceCommand>(q.force)),
        status(p, topics::topic_name(c.device, topics::kStatus), topics::kStatus.reader_profile,
               queued<::cdhd::DeviceStatus>(q.status)),
        state(p, topics::topic_name(c.device, topics::kOperatingState),
              topics::kOperatingState.reader_profile, queued<::cdhd::OperatingState>(q.state)),
        command(p, topics::topic_name(c.device, topics::kStateCommand),
                topics::kStateCommand.writer_profile) {
    for (const std::string& env : c.environments) {
      contacts.push_back(std::make_unique<common::Reader<::cdhd::ContactSet>>(
          p, topics::topic_name(env, topics::kContacts), topics::kLightStreamReaderProfile,
          queued<::cdhd::ContactSet>(q.contacts)));
    }
    for (const std::string& node : c.nodes) {
      nodes.push_back(std::make_unique<common::Reader<::cdhd::NodeStatus>>(
          p, topics::topic_name(node, topics::kNodeStatus), topics::kNodeStatus.reader_profile,
          queued<::cdhd::NodeStatus>(q.node)));
    }
  }

  MonitorConfig config;
  std::uint32_t device_id;
  common::Reader<::cdhd::PoseGrasp> pose;
  common::Reader<::cdhd::ForceCommand> force;
  common::Reader<::cdhd::DeviceStatus> status;
  common::Reader<::cdhd::OperatingState> state;
  std::vector<std::unique_ptr<common::Reader<::cdhd::ContactSet>>> contacts;
  std::vector<std::unique_ptr<common::Reader<::cdhd::NodeStatus>>> nodes;
  std::mutex command_mutex;
  common::Writer<::cdhd::OperatingStateCommand> command;
  // Frame thread only: plain samples popped from the queues.
  msg::PoseGrasp pose_sample{};
  msg::ForceCommand force_sample{};
  msg::DeviceStatus status_sample{};
  msg::OperatingState state_sample{};
  msg::ContactSet contact_sample{};
  msg::NodeStatus node_sample{};
};

MonitorNode::MonitorNode(common::Participant& participant, const MonitorConfig& config,
                         const MonitorQueues& queues)
    : impl_(std::make_unique<Impl>(participant, config, queues)) {}

MonitorNode::~MonitorNode() = default;

std::size_t MonitorNode::pump(MonitorState& state, std::int64_t now_ns) {
  Impl& m = *impl_;
  std::size_t n = 0;
  while (m.pose.pop(m.pose_sample)) {
    state.add_pose(m.pose_sample, now_ns);
    ++n;
  }
  while (m.force.pop(m.force_sample)) {
    state.add_force(m.force_sample, now_ns);
    ++n;
  }
  while (m.status.pop(m.status_sample)) {
    state.add_status(m.status_sample, now_ns);
    ++n;
  }
  while (m.state.pop(m.state_sample)) {
    state.set_operating_state(m.state_sample, now_ns);
    ++n;
  }
  for (std::size_t e = 0; e < m.contacts.size(); ++e) {
    while (m.contacts[e]->pop(m.contact_sample)) {
      state.add_contacts(e, m.contact_sample, now_ns);
      ++n;
    }
    state.set_dropped(m.config.environments[e] + "/contacts", m.contacts[e]->stats().queue_full);
  }
  for (std::size_t k = 0; k < m.nodes.size(); ++k) {
    while (m.nodes[k]->pop(m.node_sample)) {
      state.add_node_status(k, m.node_sample, now_ns);
      ++n;
    }
    state.set_dropped(m.config.nodes[k] + "/status", m.nodes[k]->stats().queue_full);
  }
  state.set_dropped("measured_cp", m.pose.stats().queue_full);
  state.set_dropped("servo_cf", m.force.stats().queue_full);
  state.set_dropped("status", m.status.stats().queue_full);
  state.set_dropped("operating_state", m.state.stats().queue_full);
  return n;
}

bool MonitorNode::send(msg::OperatingCommandKind command) {
  msg::OperatingStateCommand c;
  c.device_id = impl_->device_id;
  c.issuer_id = msg::device_id_for("cdhd-monitor") ^ kIssuerSalt;
  c.command = command;
  std::lock_guard<std::mutex> lock(impl_->command_mutex);
  return impl_->command.write(c);
}

std::int32_t MonitorNode::command_readers() const noexcept {
  return impl_->command.matched();
}

std::int32_t MonitorNode::pose_writers() const noexcept {
  return impl_->pose.stats().matched;
}

}  // namespace cdhd::remote
