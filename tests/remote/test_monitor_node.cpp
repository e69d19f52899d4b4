// The monitor's DDS side over real loopback participants: test writers of the device's
// topics (written the way the master writes them), of <env>/contacts (ContactSet) and of
// <node>/status (NodeStatus) reach the frame; two force sources are read separately; a
// state command sent by the monitor reaches a reader of <dev>/state_command.
#include <gtest/gtest.h>

#include <cdhd/common/clock.hpp>
#include <cdhd/common/topics.hpp>
#include <cdhd/remote/monitor_node.hpp>
#include <chrono>

#include "dds_test_support.hpp"

namespace cdhd::test {
namespace {

namespace msg = common::msg;
namespace topics = common::topics;
using nlohmann::json;
using namespace std::chrono_literals;

TEST(MonitorNode, EveryTopicReachesTheFrameAndCommandsGoOut) {
  const std::string dev = unique_prefix();
  const std::string env = dev + "_env";
  const std::string node_name = dev + "_mapper";
  remote::MonitorConfig config;
  config.device = dev;
  config.environments = {env};
  config.nodes = {node_name};
  common::Participant writer_side(loopback_options(dev + "-writers", true));
  common::Participant monitor_side(loopback_options(dev + "-monitor", true));
  remote::MonitorNode node(monitor_side, config);
  remote::MonitorState state(config, nullptr, common::monotonic_ns());

  common::Writer<::cdhd::PoseGrasp> pose(writer_side, topics::topic_name(dev, topics::kMeasuredCp),
                                         topics::kMeasuredCp.writer_profile);  // spec profile
  common::Writer<::cdhd::ForceCommand> force(writer_side, topics::topic_name(dev, topics::kServoCf),
                                             topics::kLightStreamWriterProfile);
  common::Writer<::cdhd::DeviceStatus> status(writer_side, topics::topic_name(dev, topics::kStatus),
                                              topics::kStatus.writer_profile);
  common::Writer<::cdhd::OperatingState> op(writer_side,
                                            topics::topic_name(dev, topics::kOperatingState),
                                            topics::kOperatingState.writer_profile);
  common::Writer<::cdhd::ContactSet> contacts(
      writer_side, topics::topic_name(env, topics::kContacts), topics::kContacts.writer_profile);
  common::Writer<::cdhd::NodeStatus> node_status(writer_side,
                                                 topics::topic_name(node_name, topics::kNodeStatus),
                                                 topics::kNodeStatus.writer_profile);
  common::ReaderOptions<::cdhd::OperatingStateCommand> copt;
  copt.queue_depth = 8;
  common::Reader<::cdhd::OperatingStateCommand> commands(
      writer_side, topics::topic_name(dev, topics::kStateCommand),
      topics::kStateCommand.reader_profile, copt);
  ASSERT_TRUE(pose.wait_for_matched(1, 5s));
  ASSERT_TRUE(force.wait_for_matched(1, 5s));
  ASSERT_TRUE(status.wait_for_matched(1, 5s));
  ASSERT_TRUE(op.wait_for_matched(1, 5s));
  ASSERT_TRUE(contacts.wait_for_matched(1, 5s));
  ASSERT_TRUE(node_status.wait_for_matched(1, 5s));
  ASSERT_TRUE(commands.wait_for_matched(1, 5s));

  const std::uint32_t id = msg::device_id_for(dev);
  msg::OperatingState os;
  os.device_id = id;
  os.state = msg::OperatingStateKind::kEnabled;
  os.reason_code = msg::StateReason::kCommand;
  ASSERT_TRUE(op.write(os));

  json frame;
  const auto seen_all = [&] {
    msg::PoseGrasp p;
    p.device_id = id;
    p.position = {0.01, -0.02, 0.0};
    p.grasp = 0.45;
    (void)pose.write(p);
    for (std::uint32_t src : {1u, 5u}) {
      msg::ForceCommand f;
      f.source_id = src;
      f.force = {0.0, 0.0, static_cast<double>(src)};
      (void)force.write(f);
    }
    msg::DeviceStatus s;
    s.device_id = id;
    s.tensions.fill(2.0);
    (void)status.write(s);
    msg::ContactSet c;
    c.count = 1;
    c.contacts[0].point = {0.0, 0.0, 0.05};
    c.contacts[0].normal = {0.0, 0.0, 1.0};
    (void)contacts.write(c);
    msg::NodeStatus n;
    n.kind = msg::NodeKind::kMapper;
    n.state = msg::NodeState::kActive;
    n.flags = msg::kNodeFollowing;
    (void)node_status.write(n);
    std::this_thread::sleep_for(5ms);
    node.pump(state, common::monotonic_ns());
    frame = state.frame(common::monotonic_ns());
    return frame["pose"]["seen"].get<bool>() && frame["status"]["seen"].get<bool>() &&
           frame["operating_state"]["seen"].get<bool>() && frame["forces"].size() == 2 &&
           frame["contacts"][0]["seen"].get<bool>() && frame["nodes"][0]["seen"].get<bool>();
  };
  ASSERT_TRUE(eventually(seen_all, 10s)) << frame.dump();
  EXPECT_EQ(frame["operating_state"]["state"], "ENABLED");
  EXPECT_DOUBLE_EQ(frame["pose"]["position_m"][1].get<double>(), -0.02);
  for (const json& f : frame["forces"]) {
    EXPECT_DOUBLE_EQ(f["force_n"][2].get<double>(), f["source_id"].get<double>());  // per source
  }
  EXPECT_EQ(frame["contacts"][0]["contacts"].size(), 1u);
  EXPECT_EQ(frame["nodes"][0]["state"], "ACTIVE");
  EXPECT_EQ(frame["nodes"][0]["flags"], msg::kNodeFollowing);
  EXPECT_EQ(frame["nodes"][0]["flag_names"], json::array({"following"}));
  EXPECT_GE(node.pose_writers(), 1);

  ASSERT_GE(node.command_readers(), 1);
  ASSERT_TRUE(node.send(msg::OperatingCommandKind::kPause));
  msg::OperatingStateCommand got;
  ASSERT_TRUE(eventually([&] { return commands.pop(got); }, 5s));
  EXPECT_EQ(got.command, msg::OperatingCommandKind::kPause);
  EXPECT_EQ(got.device_id, id);
}

}  // namespace
}  // namespace cdhd::test
