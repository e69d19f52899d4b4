// Destruction of readers and writers while their callbacks run (docs/dds.md "Destruction"):
// Reader::close() and both destructors return only once no callback of the entity is
// running, and none runs afterwards. DataReader/DataWriter::set_listener(nullptr) alone does
// not wait for a callback that already holds the listener.
#include <gtest/gtest.h>

#include <atomic>
#include <cdhd/common/topics.hpp>
#include <memory>
#include <thread>

#include "dds_test_support.hpp"

namespace cdhd::test {
namespace {

namespace msg = common::msg;
namespace topics = common::topics;
using namespace std::chrono_literals;

/// Samples on `topic` at about 2 kHz from a thread of the test, until destroyed.
class Flood {
 public:
  Flood(common::Participant& participant, const std::string& topic)
      : writer_(participant, topic, topics::kMeasuredCp.writer_profile) {
    thread_ = std::thread([this] {
      msg::PoseGrasp pose;
      while (!stop_.load()) {
        (void)writer_.write(pose);
        std::this_thread::sleep_for(500us);
      }
    });
  }
  ~Flood() {
    stop_.store(true);
    thread_.join();
  }
  Flood(const Flood&) = delete;
  Flood& operator=(const Flood&) = delete;

 private:
  common::Writer<cdhd::PoseGrasp> writer_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

// A callback blocked on its Fast DDS thread when close() is called: close() returns after
// it, and no callback (sample, deadline monitor) runs afterwards.
TEST(DdsShutdown, ReaderCloseWaitsForTheRunningCallbackAndEndsThemAll) {
  const std::string topic = topics::topic_name(unique_prefix(), topics::kMeasuredCp);
  common::Participant a(loopback_options("close-writer"));
  common::Participant b(loopback_options("close-reader"));
  Flood flood(a, topic);
  std::atomic<bool> entered{false}, inside{false}, closed{false};
  std::atomic<int> samples{0}, after_close{0};
  common::ReaderOptions<cdhd::PoseGrasp> ropt;
  ropt.deadline = 1ms;  // the monitor thread's callback too
  ropt.on_deadline_missed = [&](std::size_t) {
    if (closed.load()) after_close.fetch_add(1);
  };
  ropt.on_sample = [&](const msg::PoseGrasp&, std::size_t) {
    if (closed.load()) after_close.fetch_add(1);
    if (samples.fetch_add(1) == 10) {
      inside.store(true);
      entered.store(true);
      std::this_thread::sleep_for(300ms);
      inside.store(false);
    }
  };
  common::Reader<cdhd::PoseGrasp> reader(b, topic, topics::kMeasuredCp.reader_profile, ropt);
  ASSERT_TRUE(eventually([&] { return entered.load(); }, 10s));
  reader.close();
  closed.store(true);
  EXPECT_FALSE(inside.load()) << "close() returned while a callback was running";
  EXPECT_TRUE(reader.closed());
  const common::ReaderStats at_close = reader.stats();
  std::this_thread::sleep_for(50ms);
  EXPECT_EQ(after_close.load(), 0) << "a callback after close()";
  EXPECT_EQ(reader.stats().received, at_close.received) << "a sample taken after close()";
  EXPECT_GT(at_close.received, 10u);
  reader.close();  // idempotent
}

// Readers created and destroyed many times while a peer floods samples, each destroyed at
// another moment (a callback sleeps now and then): no callback after the destructor.
TEST(DdsShutdown, ReadersDestroyedUnderAFloodRunNoCallbackAfterwards) {
  const std::string topic = topics::topic_name(unique_prefix(), topics::kMeasuredCp);
  common::Participant a(loopback_options("flood-writer"));
  common::Participant b(loopback_options("flood-reader"));
  Flood flood(a, topic);
  for (int life = 0; life < 20; ++life) {
    std::atomic<bool> destroyed{false}, inside{false};
    std::atomic<int> samples{0}, after{0};
    common::ReaderOptions<cdhd::PoseGrasp> ropt;
    ropt.on_sample = [&](const msg::PoseGrasp&, std::size_t) {
      if (destroyed.load()) after.fetch_add(1);
      inside.store(true);
      if (samples.fetch_add(1) % 5 == 4) std::this_thread::sleep_for(2ms);
      inside.store(false);
    };
    auto reader = std::make_unique<common::Reader<cdhd::PoseGrasp>>(
        b, topic, topics::kMeasuredCp.reader_profile, ropt);
    ASSERT_TRUE(eventually([&] { return samples.load() > 0; }, 10s)) << "life " << life;
    std::this_thread::sleep_for(std::chrono::microseconds(700 * (life % 9)));
    reader.reset();
    EXPECT_FALSE(inside.load()) << "life " << life;
    destroyed.store(true);
    std::this_thread::sleep_for(5ms);
    EXPECT_EQ(after.load(), 0) << "life " << life;
  }
}

// A writer destroyed while its on_matched callback is blocked on a Fast DDS thread: the
// destructor returns after it (before the gate it did not wait at all).
TEST(DdsShutdown, WriterDestructionWaitsForItsRunningCallback) {
  const std::string topic = topics::topic_name(unique_prefix(), topics::kMeasuredCp);
  common::Participant a(loopback_options("wclose-writer"));
  common::Participant b(loopback_options("wclose-reader"));
  common::Reader<cdhd::PoseGrasp> reader(b, topic, topics::kMeasuredCp.reader_profile);
  std::atomic<bool> entered{false}, inside{false};
  common::WriterOptions wopt;
  wopt.on_matched = [&](std::int32_t matched) {
    if (matched < 1 || entered.exchange(true)) return;
    inside.store(true);
    std::this_thread::sleep_for(300ms);
    inside.store(false);
  };
  auto writer = std::make_unique<common::Writer<cdhd::PoseGrasp>>(
      a, topic, topics::kMeasuredCp.writer_profile, wopt);
  ASSERT_TRUE(eventually([&] { return entered.load(); }, 10s));
  writer.reset();
  EXPECT_FALSE(inside.load()) << "the writer was destroyed while its callback ran";
}

}  // namespace
}  // namespace cdhd::test
