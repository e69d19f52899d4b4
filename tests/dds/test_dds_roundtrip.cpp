// Typed round trips over real Fast DDS participants on loopback.
#include <gtest/gtest.h>

#include <cmath>

#include <cdhd/common/topics.hpp>

#include "dds_test_support.hpp"

namespace cdhd::test {
namespace {

using common::Participant;
using common::Reader;
using common::Writer;
namespace msg = common::msg;
namespace topics = common::topics;

msg::PoseGrasp distinct_pose(double base) {
  msg::PoseGrasp p;
  p.device_id = 3;
  p.position = {base + 0.1, base + 0.2, base + 0.3};
  const double n = std::sqrt(1.0 + 0.04 + 0.09 + 0.16);
  p.orientation = {1.0 / n, 0.2 / n, 0.3 / n, 0.4 / n};
  p.linear_velocity = {base + 1.1, base + 1.2, base + 1.3};
  p.angular_velocity = {base + 2.1, base + 2.2, base + 2.3};
  p.grasp = base + 0.5;
  p.grasp_rate = base - 0.5;
  p.buttons = msg::kButtonClutch | msg::kButtonPresence;
  return p;
}

TEST(DdsRoundTrip, PoseArrivesFieldForFieldWithSeqAndStamp) {
  const std::string dev = unique_prefix();
  Participant a(loopback_options("pose-writer"));
  Participant b(loopback_options("pose-reader"));
  const std::string name = topics::topic_name(dev, topics::kMeasuredCp);
  Writer<cdhd::PoseGrasp> writer(a, name, topics::kMeasuredCp.writer_profile);
  Reader<cdhd::PoseGrasp> reader(b, name, topics::kMeasuredCp.reader_profile);
  ASSERT_TRUE(writer.wait_for_matched(1, std::chrono::seconds(5)));
  ASSERT_TRUE(reader.wait_for_matched(1, std::chrono::seconds(5)));

  const msg::PoseGrasp sent = distinct_pose(7.0);
  const std::uint64_t before = common::wire_clock_ns();
  ASSERT_TRUE(writer.write(sent));
  msg::PoseGrasp got;
  ASSERT_TRUE(eventually([&] { return reader.read(got); }));
  EXPECT_EQ(got.header.seq, 1u);
  EXPECT_GE(got.header.stamp_ns, before);
  EXPECT_LE(got.header.stamp_ns, common::wire_clock_ns());
  EXPECT_EQ(got.device_id, sent.device_id);
  EXPECT_EQ(got.position, sent.position);
  EXPECT_EQ(got.orientation, sent.orientation);
  EXPECT_EQ(got.linear_velocity, sent.linear_velocity);
  EXPECT_EQ(got.angular_velocity, sent.angular_velocity);
  EXPECT_EQ(got.grasp, sent.grasp);
  EXPECT_EQ(got.grasp_rate, sent.grasp_rate);
  EXPECT_EQ(got.buttons, sent.buttons);
  EXPECT_FALSE(reader.read(got)) << "a value is read once";
  EXPECT_EQ(writer.stats().sent, 1u);
  EXPECT_EQ(reader.stats().received, 1u);
}

}  // namespace
}  // namespace cdhd::test
