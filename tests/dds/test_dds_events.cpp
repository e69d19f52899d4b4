// Deadline, liveliness, matching, loss counting and keyed sources over real Fast DDS
// participants on loopback.
#include <gtest/gtest.h>

#include <atomic>
#include <cdhd/common/topics.hpp>
#include <thread>

#include "dds_test_support.hpp"

namespace cdhd::test {
namespace {

using common::Participant;
using common::Reader;
using common::Writer;
namespace msg = common::msg;
namespace topics = common::topics;
using namespace std::chrono_literals;

/// Calls `write` every millisecond on its own thread until destroyed or stopped.
class Pacer {
 public:
  explicit Pacer(std::function<void()> write) : write_(std::move(write)) {
    thread_ = std::thread([this] {
      auto next = std::chrono::steady_clock::now();
      while (!stop_.load()) {
        write_();
        next += 1ms;
        std::this_thread::sleep_until(next);
      }
    });
  }
  ~Pacer() { stop(); }
  void stop() {
    stop_.store(true);
    if (thread_.joinable()) thread_.join();
  }

 private:
  std::function<void()> write_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

using PosePair = Link<cdhd::PoseGrasp>;

TEST(DdsEvents, DeadlineMissedFiresOnBothSidesWhenTheWriterStops) {
  std::atomic<int> reader_callbacks{0}, writer_callbacks{0};
  common::WriterOptions wopt;
  wopt.on_deadline_missed = [&] { writer_callbacks.fetch_add(1); };
  common::ReaderOptions<cdhd::PoseGrasp> ropt;
  ropt.on_deadline_missed = [&](std::size_t slot) {
    if (slot == 0) reader_callbacks.fetch_add(1);
  };
  PosePair p(topics::kMeasuredCp, wopt, ropt);
  ASSERT_TRUE(p.matched());
  {
    Pacer pacer([&] { (void)p.writer.write(msg::PoseGrasp{}); });
    ASSERT_TRUE(eventually([&] { return p.reader.stats().received >= 50; }));
  }
  // Writer silent now: the 2 ms deadline is missed again and again on both sides.
  const std::uint64_t reader_before = p.reader.slot_status(0).deadline_missed;
  const std::uint64_t writer_before = p.writer.stats().deadline_missed;
  EXPECT_TRUE(
      eventually([&] { return p.reader.slot_status(0).deadline_missed >= reader_before + 5; }));
  EXPECT_TRUE(eventually([&] { return p.writer.stats().deadline_missed >= writer_before + 5; }));
  EXPECT_GT(reader_callbacks.load(), 0);
  EXPECT_GT(writer_callbacks.load(), 0);
  EXPECT_EQ(p.reader.stats().deadline_missed, p.reader.slot_status(0).deadline_missed);
}

TEST(DdsEvents, MatchedCountsFollowReadersComingAndGoing) {
  const std::string name = topics::topic_name(unique_prefix(), topics::kStatus);
  Participant a(loopback_options("match-writer"));
  Participant b(loopback_options("match-reader"));
  std::atomic<int> last_matched{-1};
  common::WriterOptions wopt;
  wopt.on_matched = [&](std::int32_t n) { last_matched.store(n); };
  Writer<cdhd::DeviceStatus> writer(a, name, topics::kStatus.writer_profile, wopt);
  EXPECT_EQ(writer.matched(), 0);
  EXPECT_FALSE(writer.wait_for_matched(1, 50ms));
  {
    Reader<cdhd::DeviceStatus> r1(b, name, topics::kStatus.reader_profile);
    Reader<cdhd::DeviceStatus> r2(b, name, topics::kStatus.reader_profile);
    ASSERT_TRUE(writer.wait_for_matched(2, 5s));
    EXPECT_TRUE(r1.wait_for_matched(1, 5s));
    // Each side's count is stored before its callback runs, and each side hears the match on
    // its own: wait for both rather than read them at once.
    EXPECT_TRUE(r2.wait_for_matched(1, 5s));
    EXPECT_TRUE(eventually([&] { return last_matched.load() == 2; })) << last_matched.load();
  }
  EXPECT_TRUE(eventually([&] { return writer.matched() == 0; }));
  EXPECT_TRUE(eventually([&] { return last_matched.load() == 0; })) << last_matched.load();
}

TEST(DdsEvents, LivelinessIsLostWhenTheWriterStopsAndRegainedWhenItResumes) {
  std::atomic<int> lost_callbacks{0}, regained_callbacks{0};
  common::ReaderOptions<cdhd::PoseGrasp> ropt;
  ropt.on_liveliness = [&](std::size_t, bool alive) {
    (alive ? regained_callbacks : lost_callbacks).fetch_add(1);
  };
  PosePair p(topics::kMeasuredCp, {}, ropt);
  ASSERT_TRUE(p.matched());
  {
    Pacer pacer([&] { (void)p.writer.write(msg::PoseGrasp{}); });
    ASSERT_TRUE(eventually([&] { return p.reader.slot_status(0).received >= 20; }));
    EXPECT_TRUE(p.reader.slot_status(0).alive);
  }
  // MANUAL_BY_TOPIC, lease 100 ms: silence makes the writer not alive.
  EXPECT_TRUE(eventually([&] { return !p.reader.slot_status(0).alive; }, 2s));
  EXPECT_GE(p.reader.slot_status(0).liveliness_lost, 1u);
  EXPECT_GE(p.reader.stats().liveliness_lost, 1u);
  EXPECT_TRUE(eventually([&] { return p.writer.stats().liveliness_lost >= 1; }, 2s));
  EXPECT_GE(lost_callbacks.load(), 1);
  {
    Pacer pacer([&] { (void)p.writer.write(msg::PoseGrasp{}); });
    EXPECT_TRUE(eventually([&] { return p.reader.slot_status(0).alive; }));
  }
  EXPECT_GE(regained_callbacks.load(), 1);
}

TEST(DdsEvents, LostSamplesAreCountedFromSequenceGaps) {
  PosePair p(topics::kMeasuredCp);
  ASSERT_TRUE(p.matched());
  // Write wire samples directly with chosen sequence numbers: 3 and 4, then 7..9 missing.
  cdhd::PoseGrasp wire;
  std::uint64_t expected_received = 0;
  for (std::uint64_t seq : {1u, 2u, 5u, 6u, 10u}) {
    wire.header().seq(seq);
    ASSERT_TRUE(p.writer.native().write(&wire));
    ++expected_received;
    ASSERT_TRUE(eventually([&] { return p.reader.stats().received == expected_received; }));
  }
  EXPECT_EQ(p.reader.slot_status(0).lost, 2u + 3u);
  EXPECT_EQ(p.reader.slot_status(0).last_seq, 10u);
  // A restarted writer (seq back to 1) is not a loss.
  wire.header().seq(1);
  ASSERT_TRUE(p.writer.native().write(&wire));
  ASSERT_TRUE(eventually([&] { return p.reader.stats().received == expected_received + 1; }));
  EXPECT_EQ(p.reader.stats().lost, 5u);
  EXPECT_EQ(p.reader.slot_status(0).last_seq, 1u);
}

TEST(DdsEvents, KeyedSourcesKeepSeparateSlotsDeadlinesAndLiveliness) {
  const std::string name = topics::topic_name(unique_prefix(), topics::kServoCf);
  Participant master(loopback_options("keyed-master"));
  Participant s1(loopback_options("keyed-source-1"));
  Participant s2(loopback_options("keyed-source-2"));
  Reader<cdhd::ForceCommand> reader(master, name, topics::kServoCf.reader_profile);
  Writer<cdhd::ForceCommand> w1(s1, name, topics::kServoCf.writer_profile);
  Writer<cdhd::ForceCommand> w2(s2, name, topics::kServoCf.writer_profile);
  ASSERT_TRUE(reader.wait_for_matched(2, 5s));
  ASSERT_TRUE(w1.wait_for_matched(1, 5s));
  ASSERT_TRUE(w2.wait_for_matched(1, 5s));

  msg::ForceCommand c1, c2;
  c1.source_id = 11;
  c1.force = {1.0, 0.0, 0.0};
  c2.source_id = 22;
  c2.force = {0.0, 2.0, 0.0};
  Pacer pace1([&] { (void)w1.write(c1); });
  int slot1 = -1, slot2 = -1;
  {
    Pacer pace2([&] { (void)w2.write(c2); });
    ASSERT_TRUE(eventually([&] {
      slot1 = reader.find_slot(11);
      slot2 = reader.find_slot(22);
      return slot1 >= 0 && slot2 >= 0 &&
             reader.slot_status(static_cast<std::size_t>(slot2)).received >= 30;
    }));
  }
  ASSERT_NE(slot1, slot2);
  const auto s1i = static_cast<std::size_t>(slot1);
  const auto s2i = static_cast<std::size_t>(slot2);
  msg::ForceCommand got;
  ASSERT_TRUE(reader.read(s1i, got));
  EXPECT_EQ(got.source_id, 11u);
  EXPECT_EQ(got.force, c1.force);
  ASSERT_TRUE(reader.read(s2i, got));
  EXPECT_EQ(got.source_id, 22u);
  EXPECT_EQ(got.force, c2.force);
  EXPECT_EQ(reader.slot_status(s1i).source_id, 11u);
  EXPECT_EQ(reader.slot_status(s2i).source_id, 22u);

  // Source 22 stopped, source 11 still writes: only 22 misses deadlines and loses liveliness.
  const std::uint64_t d2 = reader.slot_status(s2i).deadline_missed;
  EXPECT_TRUE(eventually([&] { return reader.slot_status(s2i).deadline_missed >= d2 + 10; }));
  EXPECT_TRUE(eventually([&] { return !reader.slot_status(s2i).alive; }, 2s));
  EXPECT_TRUE(reader.slot_status(s1i).alive);
  EXPECT_LT(reader.slot_status(s1i).deadline_missed, reader.slot_status(s2i).deadline_missed);
  // Each source numbers its own samples: no false losses from interleaving.
  EXPECT_EQ(reader.slot_status(s1i).lost + reader.slot_status(s2i).lost, reader.stats().lost);
  EXPECT_LE(reader.stats().lost, 3u) << "best effort on loopback: at most a stray loss";
}

TEST(DdsEvents, MoreSourcesThanSlotsAreDroppedAndCounted) {
  Link<cdhd::ForceCommand> link(topics::kServoCf);
  ASSERT_TRUE(link.matched());
  auto [writer, reader] = std::tie(link.writer, link.reader);
  cdhd::ForceCommand wire;
  wire.header().seq(1);
  const std::uint32_t sources = msg::kMaxForceSources + 1;
  for (std::uint32_t id = 1; id <= sources; ++id) {
    wire.source_id(id);
    ASSERT_TRUE(writer.native().write(&wire));
    ASSERT_TRUE(eventually([&] {
      const auto st = reader.stats();
      return st.received + st.slots_full == id;
    }));
  }
  EXPECT_EQ(reader.stats().received, msg::kMaxForceSources);
  EXPECT_EQ(reader.stats().slots_full, 1u);
  EXPECT_EQ(reader.find_slot(sources), -1);
  for (std::uint32_t id = 1; id < sources; ++id) EXPECT_GE(reader.find_slot(id), 0) << id;
}

TEST(DdsEvents, LightProfilesCarryNoDdsDeadlineAndTheLayerCountsMisses) {
  const std::string name = topics::topic_name(unique_prefix(), topics::kServoCf);
  Participant a(loopback_options("light-writer"));
  Participant b(loopback_options("light-reader"));
  std::atomic<int> callbacks{0};
  common::ReaderOptions<cdhd::ForceCommand> ropt;
  ropt.deadline = topics::kStreamDeadline;
  ropt.on_deadline_missed = [&](std::size_t) { callbacks.fetch_add(1); };
  Writer<cdhd::ForceCommand> writer(a, name, topics::kLightStreamWriterProfile);
  Reader<cdhd::ForceCommand> reader(b, name, topics::kLightStreamReaderProfile, ropt);
  EXPECT_EQ(reader.native().get_qos().deadline().period, eprosima::fastrtps::c_TimeInfinite);
  EXPECT_EQ(writer.native().get_qos().deadline().period, eprosima::fastrtps::c_TimeInfinite);
  ASSERT_TRUE(writer.wait_for_matched(1, 5s));
  ASSERT_TRUE(reader.wait_for_matched(1, 5s));
  msg::ForceCommand cmd;
  cmd.source_id = 3;
  EXPECT_EQ(reader.slot_status(0).deadline_missed, 0u) << "no source yet, no deadline";
  {
    Pacer pacer([&] { (void)writer.write(cmd); });
    ASSERT_TRUE(eventually([&] { return reader.stats().received >= 100; }));
  }
  const int slot = reader.find_slot(3);
  ASSERT_GE(slot, 0);
  const auto s = static_cast<std::size_t>(slot);
  const std::uint64_t before = reader.slot_status(s).deadline_missed;
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_TRUE(eventually([&] { return reader.slot_status(s).deadline_missed >= before + 20; }));
  const double silent_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  // One miss per 2 ms period of silence: 20 misses need at least ~38 ms.
  EXPECT_GE(silent_ms, 30.0);
  EXPECT_GE(callbacks.load(), 20);
}

}  // namespace
}  // namespace cdhd::test
