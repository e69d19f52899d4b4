// common::StateClient (the state console's endpoints, cdhd state and the SDK's state_client)
// against a participant playing the master's side of the three topics over loopback DDS.
#include <gtest/gtest.h>

#include <cdhd/common/state_client.hpp>
#include <chrono>
#include <set>
#include <string>

#include "dds_test_support.hpp"

namespace cdhd::test {
namespace {

namespace msg = common::msg;
namespace topics = common::topics;
using namespace std::chrono_literals;

/// Every command has exactly one command-line name, the message's own name with '-' for '_'
/// (a name mapped to the wrong command would send another command than the one asked for).
TEST(StateClient, EveryCommandHasItsOwnName) {
  std::set<msg::OperatingCommandKind> seen;
  for (const auto& [name, command] : common::state_command_names()) {
    std::string wire(msg::to_string(command));
    for (char& c : wire) c = c == '_' ? '-' : c;
    EXPECT_EQ(name, wire);
    EXPECT_TRUE(seen.insert(command).second) << name;
  }
  EXPECT_EQ(seen.size(), 6u);  // enable, disable, pause, resume, home, clear-fault
}

/// The supervisor's transitions (docs/master.md): the state each accepted command ends in.
TEST(StateClient, TargetStateIsTheSupervisorsTransition) {
  using C = msg::OperatingCommandKind;
  using K = msg::OperatingStateKind;
  EXPECT_EQ(common::target_state(C::kEnable), K::kEnabled);
  EXPECT_EQ(common::target_state(C::kResume), K::kEnabled);
  EXPECT_EQ(common::target_state(C::kPause), K::kPaused);
  EXPECT_EQ(common::target_state(C::kDisable), K::kDisabled);
  EXPECT_EQ(common::target_state(C::kHome), K::kDisabled);
  EXPECT_EQ(common::target_state(C::kClearFault), K::kDisabled);
}

/// Without a master the wait ends at its timeout and says what is missing.
TEST(StateClient, NoMasterTimesOutAndSaysWhatIsMissing) {
  common::Participant p(loopback_options("state-client-alone"));
  common::StateClient client(p, unique_prefix());
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_FALSE(client.wait_for_master(300ms));
  EXPECT_GE(std::chrono::steady_clock::now() - t0, 300ms);
  EXPECT_FALSE(client.have_state);
  EXPECT_FALSE(client.have_status);
  EXPECT_FALSE(client.matched());
}

/// With the master's side present the wait returns its state and status, and a command goes
/// out on <device>/state_command with the master's own device id.
TEST(StateClient, FindsTheMasterAndSendsTheCommandWithItsDeviceId) {
  const std::string dev = unique_prefix();
  common::Participant master(loopback_options("state-client-master"));
  common::Writer<cdhd::OperatingState> state(master,
                                             topics::topic_name(dev, topics::kOperatingState),
                                             topics::kOperatingState.writer_profile);
  common::Writer<cdhd::DeviceStatus> status(master, topics::topic_name(dev, topics::kStatus),
                                            topics::kStatus.writer_profile);
  common::Reader<cdhd::OperatingStateCommand> commands(
      master, topics::topic_name(dev, topics::kStateCommand), topics::kStateCommand.reader_profile);
  msg::OperatingState s;
  s.device_id = 4242;
  s.state = msg::OperatingStateKind::kDisabled;
  ASSERT_TRUE(state.write(s));  // transient local: the client gets it on matching

  common::Participant console(loopback_options("state-client-console"));
  common::StateClient client(console, dev);
  msg::DeviceStatus st;
  st.counters.commands_refused = 7;
  // The status is periodic: written until the client has it.
  ASSERT_TRUE(eventually(
      [&] {
        (void)status.write(st);
        client.read();
        return client.have_status;
      },
      5s));
  ASSERT_TRUE(client.wait_for_master(5s));
  EXPECT_EQ(client.state.device_id, 4242u);
  EXPECT_EQ(client.status.counters.commands_refused, 7u);

  ASSERT_TRUE(client.send(msg::OperatingCommandKind::kPause, 99));
  msg::OperatingStateCommand got;
  ASSERT_TRUE(eventually([&] { return commands.read(0, got); }, 5s));
  EXPECT_EQ(got.device_id, 4242u);
  EXPECT_EQ(got.issuer_id, 99u);
  EXPECT_EQ(got.command, msg::OperatingCommandKind::kPause);
}

}  // namespace
}  // namespace cdhd::test
