// The echo force source notices a silent master: no pose for longer than its hold ->
// one kSilent event, nothing written until poses return (kReceiving), counted in stats.
#include <gtest/gtest.h>

#include <cdhd/common/errors.hpp>
#include <cdhd/common/topics.hpp>
#include <cdhd/remote/echo_node.hpp>
#include <mutex>
#include <thread>
#include <vector>

#include "dds_test_support.hpp"

namespace cdhd::test {
namespace {

namespace msg = common::msg;
namespace topics = common::topics;
using remote::EchoConfig;
using remote::EchoEvent;
using namespace std::chrono_literals;

struct Recorder {
  std::mutex mutex;
  std::vector<EchoEvent> events;
  std::vector<std::chrono::steady_clock::time_point> at;
  void operator()(const EchoEvent& e) {
    const std::lock_guard<std::mutex> lock(mutex);
    events.push_back(e);
    at.push_back(std::chrono::steady_clock::now());
  }
  std::size_t size() {
    const std::lock_guard<std::mutex> lock(mutex);
    return events.size();
  }
  EchoEvent get(std::size_t i) {
    const std::lock_guard<std::mutex> lock(mutex);
    return events.at(i);
  }
};

TEST(EchoNode, HoldMustBePositive) {
  EchoConfig c;
  c.hold = 0ms;
  EXPECT_THROW(c.validate(), common::ConfigError);
}

TEST(EchoNode, StopsCommandingWhenPosesStopAndResumesWhenTheyReturn) {
  EchoConfig c;
  c.device = unique_prefix();
  c.source_id = 4;
  c.hold = 100ms;  // well above a scheduling hiccup of the 1 ms pose stream
  Recorder rec;
  common::Participant echo_side(loopback_options("loss-echo"));
  remote::EchoNode node(echo_side, c, [&rec](const EchoEvent& e) { rec(e); });
  common::Participant master_side(loopback_options("loss-master"));
  common::Writer<cdhd::PoseGrasp> poses(master_side,
                                        topics::topic_name(c.device, topics::kMeasuredCp),
                                        topics::kMeasuredCp.writer_profile);
  common::Reader<cdhd::ForceCommand> forces(
      master_side, topics::topic_name(c.device, topics::kServoCf), topics::kServoCf.reader_profile);
  ASSERT_TRUE(node.wait_for_peer(5s));
  ASSERT_TRUE(poses.wait_for_matched(1, 5s));
  ASSERT_TRUE(forces.wait_for_matched(1, 5s));
  EXPECT_FALSE(node.stats().commanding) << "no pose yet";

  const auto stream = [&](int n) {
    msg::PoseGrasp pose;
    pose.device_id = msg::device_id_for(c.device);  // the device the echo serves
    for (int i = 0; i < n; ++i) {
      ASSERT_TRUE(poses.write(pose));
      std::this_thread::sleep_for(1ms);
    }
  };
  stream(100);
  ASSERT_TRUE(eventually([&] { return rec.size() >= 1; }));
  EXPECT_EQ(rec.get(0).kind, EchoEvent::Kind::kReceiving);
  EXPECT_TRUE(rec.get(0).first);
  EXPECT_TRUE(node.stats().commanding);
  const auto last_pose = std::chrono::steady_clock::now();

  // Silence: reported once, between the hold and hold + a loaded-machine margin.
  ASSERT_TRUE(eventually([&] { return rec.size() >= 2; }, 2s));
  const EchoEvent silent = rec.get(1);
  EXPECT_EQ(silent.kind, EchoEvent::Kind::kSilent);
  EXPECT_GE(silent.elapsed, c.hold);
  const auto noticed = rec.at.at(1) - last_pose;
  EXPECT_LT(noticed, 500ms);
  EXPECT_FALSE(node.stats().commanding);
  EXPECT_EQ(node.stats().silences, 1u);
  const std::uint64_t answered = node.stats().answered;
  std::this_thread::sleep_for(200ms);
  EXPECT_EQ(rec.size(), 2u) << "one event per silence";
  EXPECT_EQ(node.stats().answered, answered) << "nothing written while the master is silent";

  // Poses return: commanding again, and every pose is answered.
  stream(50);
  ASSERT_TRUE(eventually([&] { return rec.size() >= 3; }));
  EXPECT_EQ(rec.get(2).kind, EchoEvent::Kind::kReceiving);
  EXPECT_FALSE(rec.get(2).first);
  EXPECT_GE(rec.get(2).elapsed, 200ms) << "the length of the silence";
  EXPECT_TRUE(eventually([&] { return node.stats().answered == node.stats().poses; }));
  EXPECT_GT(node.stats().answered, answered);
}

}  // namespace
}  // namespace cdhd::test
