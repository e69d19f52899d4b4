// The echo force source shuts down cleanly while its callbacks run: an answer blocked on
// its Fast DDS thread and the watchdog's "silent" event during the destructor. Before the
// fix the destructor nulled the reader while both could still read it: cdhd-echo crashed
// with SIGSEGV at exit (EchoNode::stats() from EchoNode::watch(), reader_ == nullptr).
#include <gtest/gtest.h>

#include <atomic>
#include <cdhd/common/topics.hpp>
#include <cdhd/remote/echo_node.hpp>
#include <memory>
#include <thread>

#include "dds_test_support.hpp"

namespace cdhd::test {
namespace {

namespace msg = common::msg;
namespace topics = common::topics;
using remote::EchoConfig;
using remote::EchoEvent;
using namespace std::chrono_literals;

/// Poses of `device` at about 1 kHz from a thread of the test, until destroyed.
class PoseStream {
 public:
  PoseStream(common::Participant& participant, const std::string& device)
      : writer_(participant, topics::topic_name(device, topics::kMeasuredCp),
                topics::kMeasuredCp.writer_profile) {
    pose_.device_id = msg::device_id_for(device);
    thread_ = std::thread([this] {
      while (!stop_.load()) {
        (void)writer_.write(pose_);
        std::this_thread::sleep_for(1ms);
      }
    });
  }
  ~PoseStream() {
    stop_.store(true);
    thread_.join();
  }
  PoseStream(const PoseStream&) = delete;
  PoseStream& operator=(const PoseStream&) = delete;

 private:
  common::Writer<cdhd::PoseGrasp> writer_;
  msg::PoseGrasp pose_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

// Deterministic: the first answer's kReceiving event blocks its Fast DDS thread for longer
// than the hold, and the node is destroyed meanwhile. The destructor waits for that answer;
// during the wait the watchdog sees the silence and reports it (its event reads the stats,
// the reader's among them). With the old order this dereferenced the reset reader.
TEST(EchoNode, ShutsDownWhileAnAnswerIsRunningAndTheWatchdogReportsSilence) {
  for (int round = 0; round < 3; ++round) {
    EchoConfig c;
    c.device = unique_prefix();
    c.hold = 100ms;
    constexpr auto kBlocked = 400ms;  // > hold + the watchdog's step + a loaded-machine margin
    std::atomic<bool> entered{false}, inside{false}, destroyed{false};
    std::atomic<int> receiving{0}, after_destruction{0};
    common::Participant echo_side(loopback_options("shutdown-echo"));
    common::Participant master_side(loopback_options("shutdown-master"));
    auto node = std::make_unique<remote::EchoNode>(echo_side, c, [&](const EchoEvent& e) {
      if (destroyed.load()) after_destruction.fetch_add(1);
      if (e.kind == EchoEvent::Kind::kReceiving && receiving.fetch_add(1) == 0) {
        inside.store(true);
        entered.store(true);
        std::this_thread::sleep_for(kBlocked);
        inside.store(false);
      }
    });
    PoseStream poses(master_side, c.device);
    ASSERT_TRUE(eventually([&] { return entered.load(); }, 10s)) << "round " << round;
    node.reset();  // while the first answer is blocked inside its callback
    destroyed.store(true);
    EXPECT_FALSE(inside.load()) << "the destructor returned while an answer was running";
    std::this_thread::sleep_for(50ms);
    EXPECT_EQ(after_destruction.load(), 0) << "an event after the destructor returned";
  }
}

// Many short lives against a 1 kHz pose stream, each ended at another moment of the
// answer / watchdog cycle (a 1 ms hold: the watchdog reports a silence between almost every
// pose, so its events run during every destruction).
TEST(EchoNode, RepeatedShutdownUnderAPoseStreamIsClean) {
  const std::string device = unique_prefix();
  common::Participant echo_side(loopback_options("restart-echo"));
  common::Participant master_side(loopback_options("restart-master"));
  PoseStream poses(master_side, device);
  EchoConfig c;
  c.device = device;
  c.hold = 1ms;
  for (int life = 0; life < 20; ++life) {
    std::atomic<bool> destroyed{false};
    std::atomic<int> events{0}, after_destruction{0};
    auto node = std::make_unique<remote::EchoNode>(echo_side, c, [&](const EchoEvent&) {
      if (destroyed.load()) after_destruction.fetch_add(1);
      events.fetch_add(1);
    });
    ASSERT_TRUE(eventually([&] { return node->stats().answered > 0; }, 10s)) << "life " << life;
    std::this_thread::sleep_for(std::chrono::microseconds(1000 * (life % 7)));
    node.reset();
    destroyed.store(true);
    std::this_thread::sleep_for(5ms);
    EXPECT_EQ(after_destruction.load(), 0) << "life " << life;
    EXPECT_GT(events.load(), 0) << "life " << life;
  }
}

}  // namespace
}  // namespace cdhd::test
