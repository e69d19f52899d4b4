// The loop side of the DDS layer: reads through LatestValue, the command queue and post()
// to the publisher thread are allocation-free and never wait on DDS (allocation trap).
#include <gtest/gtest.h>

#include <alloc_trap.hpp>
#include <cdhd/common/topics.hpp>

#include "dds_test_support.hpp"

namespace cdhd::test {
namespace {

namespace msg = common::msg;
namespace topics = common::topics;
using namespace std::chrono_literals;

TEST(DdsLoopSide, ReadGivesTheNewestSampleOnceWithoutAllocating) {
  Link<cdhd::PoseGrasp> link(topics::kMeasuredCp);
  ASSERT_TRUE(link.matched());
  auto [writer, reader] = std::tie(link.writer, link.reader);
  msg::PoseGrasp pose;
  for (int i = 1; i <= 5; ++i) {
    pose.grasp = 0.1 * i;
    ASSERT_TRUE(writer.write(pose));
  }
  ASSERT_TRUE(eventually([&] { return reader.slot_status(0).last_seq == 5; }));

  msg::PoseGrasp got;
  bool first = false, second = true;
  common::SlotStatus st;
  common::ReaderStats stats;
  std::size_t allocations = 0;
  {
    AllocationTrap trap;
    first = reader.read(got);
    second = reader.read(got);
    st = reader.slot_status(0);
    stats = reader.stats();
    allocations = trap.count();
  }
  EXPECT_EQ(allocations, 0u);
  ASSERT_TRUE(first);
  EXPECT_FALSE(second) << "the same value is not delivered twice";
  EXPECT_EQ(got.header.seq, 5u);
  EXPECT_DOUBLE_EQ(got.grasp, 0.5);
  EXPECT_TRUE(st.used);
  EXPECT_GT(st.last_receive_ns, 0u);
  EXPECT_LE(st.last_receive_ns, common::monotonic_ns());
  EXPECT_EQ(stats.received, st.received);
}

TEST(DdsLoopSide, PostHandsOffToThePublisherThreadWithoutAllocating) {
  common::WriterOptions wopt;
  wopt.publisher_thread = true;
  Link<cdhd::PoseGrasp> link(topics::kMeasuredCp, wopt);
  ASSERT_TRUE(link.matched());
  auto [writer, reader] = std::tie(link.writer, link.reader);

  msg::PoseGrasp pose;
  pose.position = {0.01, 0.02, 0.03};
  std::uint64_t last = 0;
  std::size_t allocations = 0;
  // Warm up (the first write of a writer may allocate inside Fast DDS; that is on the
  // publisher thread, not here, but keep the measured cycles steady-state anyway).
  (void)writer.post(pose);
  ASSERT_TRUE(eventually([&] { return reader.stats().received >= 1; }));
  for (int i = 0; i < 200; ++i) {
    pose.grasp = i;
    {
      AllocationTrap trap;
      last = writer.post(pose);
      allocations += trap.count();
    }
    std::this_thread::sleep_for(1ms);
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(last, 201u);
  EXPECT_EQ(writer.last_seq(), 201u);
  ASSERT_TRUE(eventually([&] { return reader.slot_status(0).last_seq == 201; }));
  msg::PoseGrasp got;
  ASSERT_TRUE(reader.read(got));
  EXPECT_EQ(got.grasp, 199.0);
  EXPECT_EQ(got.position, pose.position);
  EXPECT_EQ(writer.stats().posted, 201u);
  // Samples posted faster than the publisher thread takes them are coalesced (newest
  // wins), never queued: sent <= posted.
  EXPECT_LE(writer.stats().sent, writer.stats().posted);
  EXPECT_GE(writer.stats().sent, 100u) << "the publisher thread wakes for posts 1 ms apart";
}

// A queued hand-off (handoff_depth n) sends every sample of a burst of up to n, in order,
// however late the publisher thread is: nothing is superseded before sending. The latest-value
// hand-off (depth 0) counts what it replaced: sent + superseded == posted once drained.
TEST(DdsLoopSide, QueuedHandOffSendsEveryPostedSampleWithoutAllocating) {
  constexpr std::size_t kDepth = 16;
  common::WriterOptions wopt;
  wopt.publisher_thread = true;
  wopt.handoff_depth = kDepth;
  common::ReaderOptions<cdhd::PoseGrasp> ropt;
  Link<cdhd::PoseGrasp> link(topics::kMeasuredCp, wopt, ropt);
  ASSERT_TRUE(link.matched());
  auto [writer, reader] = std::tie(link.writer, link.reader);
  msg::PoseGrasp pose;
  std::size_t allocations = 0;
  for (int burst = 0; burst < 5; ++burst) {
    const std::uint64_t before = writer.stats().sent;
    {
      AllocationTrap trap;
      for (std::size_t i = 0; i < kDepth; ++i) {  // back to back: faster than any write
        pose.grasp = static_cast<double>(i);
        (void)writer.post(pose);
      }
      allocations += trap.count();
    }
    ASSERT_TRUE(eventually([&] { return writer.stats().sent == before + kDepth; }))
        << "sent " << writer.stats().sent - before << " of a burst of " << kDepth;
  }
  EXPECT_EQ(allocations, 0u);
  const common::WriterStats st = writer.stats();
  EXPECT_EQ(st.posted, 5 * kDepth);
  EXPECT_EQ(st.superseded, 0u);
  EXPECT_EQ(st.failed, 0u);
  // The reader saw consecutive sequence numbers from this writer (best effort on loopback may
  // still drop on the wire; that is counted as lost there, never as superseded here).
  ASSERT_TRUE(eventually([&] { return reader.slot_status(0).last_seq == 5 * kDepth; }));
}

TEST(DdsLoopSide, LatestValueHandOffCountsWhatItSuperseded) {
  common::WriterOptions wopt;
  wopt.publisher_thread = true;  // handoff_depth 0
  Link<cdhd::PoseGrasp> link(topics::kMeasuredCp, wopt);
  ASSERT_TRUE(link.matched());
  msg::PoseGrasp pose;
  for (int i = 0; i < 200; ++i) (void)link.writer.post(pose);  // faster than it can write
  ASSERT_TRUE(eventually([&] {
    const common::WriterStats s = link.writer.stats();
    return s.sent + s.failed + s.superseded == s.posted;
  })) << "sent "
      << link.writer.stats().sent << ", superseded " << link.writer.stats().superseded;
  EXPECT_GT(link.writer.stats().superseded, 0u) << "200 back-to-back posts, one slot";
  EXPECT_EQ(link.writer.stats().posted, 200u);
}

TEST(DdsLoopSide, DirectWriteAllocationsAreMeasured) {
  // DataWriter::write from the calling thread: measured and stated, not assumed. The loop
  // uses post() (previous test) whatever this count is.
  Link<cdhd::PoseGrasp> link(topics::kMeasuredCp);
  ASSERT_TRUE(link.matched());
  auto [writer, reader] = std::tie(link.writer, link.reader);
  msg::PoseGrasp pose;
  for (int i = 0; i < 20; ++i) ASSERT_TRUE(writer.write(pose));  // warm-up
  constexpr int kWrites = 100;
  std::size_t allocations = 0;
  for (int i = 0; i < kWrites; ++i) {
    AllocationTrap trap;
    ASSERT_TRUE(writer.write(pose));
    allocations += trap.count();
  }
  RecordProperty("allocations_per_write_x100", static_cast<int>(allocations));
  std::printf(
      "DataWriter::write (best effort, keep last 1, SHM + UDPv4 loopback): %zu heap "
      "allocations in %d writes\n",
      allocations, kWrites);
  ASSERT_TRUE(eventually([&] { return reader.stats().received >= 100; }));
}

TEST(DdsLoopSide, CommandsAreQueuedInOrderAndPoppedWithoutAllocating) {
  common::ReaderOptions<cdhd::OperatingStateCommand> ropt;
  ropt.queue_depth = 16;
  Link<cdhd::OperatingStateCommand> link(topics::kStateCommand, {}, ropt);
  ASSERT_TRUE(link.matched());
  auto [writer, reader] = std::tie(link.writer, link.reader);
  const msg::OperatingCommandKind sequence[] = {
      msg::OperatingCommandKind::kHome, msg::OperatingCommandKind::kEnable,
      msg::OperatingCommandKind::kPause, msg::OperatingCommandKind::kResume,
      msg::OperatingCommandKind::kDisable};
  msg::OperatingStateCommand cmd;
  cmd.issuer_id = 4;
  for (auto kind : sequence) {  // back to back: LatestValue alone would keep only the last
    cmd.command = kind;
    ASSERT_TRUE(writer.write(cmd));
  }
  ASSERT_TRUE(eventually([&] { return reader.stats().received == 5; }));
  msg::OperatingStateCommand got[6];
  int n = 0;
  std::size_t allocations = 0;
  {
    AllocationTrap trap;
    while (n < 6 && reader.pop(got[n])) ++n;
    allocations = trap.count();
  }
  EXPECT_EQ(allocations, 0u);
  ASSERT_EQ(n, 5);
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(got[i].command, sequence[i]) << i;
    EXPECT_EQ(got[i].header.seq, static_cast<std::uint64_t>(i + 1));
    EXPECT_EQ(got[i].issuer_id, 4u);
  }
  EXPECT_EQ(reader.stats().queue_full, 0u);
}

}  // namespace
}  // namespace cdhd::test
