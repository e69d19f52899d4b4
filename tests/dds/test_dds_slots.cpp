// Keyed reader slots: configured keys own their slots (a flood of unknown keys cannot lock
// them out), and without configured keys a slot whose writer is gone goes to a new key.
#include <gtest/gtest.h>

#include <cdhd/common/dds.hpp>
#include <cdhd/common/topics.hpp>
#include <chrono>
#include <memory>
#include <string>

#include "dds_test_support.hpp"

namespace cdhd::test {
namespace {

namespace topics = common::topics;
using Force = ::cdhd::ForceCommand;

common::msg::ForceCommand force(std::uint32_t source_id) {
  common::msg::ForceCommand f;
  f.source_id = source_id;
  f.force = {1.0, 2.0, 3.0};
  return f;
}

constexpr std::uint32_t kFirstUnknown = 1000;
constexpr std::uint32_t kUnknownIds = 100;

TEST(DdsSlots, UnknownKeysFloodingFirstCannotLockOutAnExpectedKey) {
  const std::string name = topics::topic_name(unique_prefix(), topics::kServoCf);
  common::Participant a(loopback_options(name + "-w", true));
  common::Participant b(loopback_options(name + "-r", true));
  common::Writer<Force> writer(a, name, topics::kServoCf.writer_profile);
  common::ReaderOptions<Force> ropt;
  ropt.expected_keys = {1};
  common::Reader<Force> reader(b, name, topics::kServoCf.reader_profile, ropt);
  ASSERT_TRUE(writer.wait_for_matched(1, std::chrono::seconds(5)));
  ASSERT_TRUE(reader.wait_for_matched(1, std::chrono::seconds(5)));

  // 100 ids that are not configured, before the configured one (best effort: repeat the
  // flood until at least 100 of its samples arrived).
  ASSERT_TRUE(eventually([&] {
    for (std::uint32_t id = kFirstUnknown; id < kFirstUnknown + kUnknownIds; ++id)
      (void)writer.write(force(id));
    return reader.stats().unknown_keys >= kUnknownIds;
  }));
  for (std::uint32_t id = kFirstUnknown; id < kFirstUnknown + kUnknownIds; ++id)
    EXPECT_EQ(reader.find_slot(id), -1) << id;

  common::msg::ForceCommand got;
  ASSERT_TRUE(eventually([&] {
    (void)writer.write(force(1));
    return reader.find_slot(1) >= 0 &&
           reader.read(static_cast<std::size_t>(reader.find_slot(1)), got);
  }));
  EXPECT_EQ(reader.find_slot(1), 0);  // expected key 0 owns slot 0
  EXPECT_EQ(got.source_id, 1u);
  EXPECT_EQ(got.force[2], 3.0);
  const common::ReaderStats st = reader.stats();
  EXPECT_GE(st.unknown_keys, kUnknownIds);
  EXPECT_GE(st.last_unknown_key, kFirstUnknown);
  EXPECT_LT(st.last_unknown_key, kFirstUnknown + kUnknownIds);
  EXPECT_EQ(st.slots_full, 0u);
  EXPECT_GE(reader.slot_status(0).received, 1u);
}

TEST(DdsSlots, ExpectedKeysAreChecked) {
  const std::string name = topics::topic_name(unique_prefix(), topics::kServoCf);
  common::Participant b(loopback_options(name + "-r", true));
  common::ReaderOptions<Force> twice;
  twice.expected_keys = {3, 3};
  EXPECT_THROW(common::Reader<Force>(b, name, topics::kServoCf.reader_profile, twice),
               common::DdsError);
  common::ReaderOptions<Force> many;
  for (std::uint32_t k = 1; k <= common::Reader<Force>::kSlots + 1; ++k)
    many.expected_keys.push_back(k);
  EXPECT_THROW(common::Reader<Force>(b, name, topics::kServoCf.reader_profile, many),
               common::DdsError);
}

TEST(DdsSlots, WithoutExpectedKeysTheSlotOfAGoneWriterGoesToANewKey) {
  const std::string name = topics::topic_name(unique_prefix(), topics::kServoCf);
  common::Participant a(loopback_options(name + "-w", true));
  common::Participant b(loopback_options(name + "-r", true));
  common::Reader<Force> reader(b, name, topics::kServoCf.reader_profile);
  constexpr std::size_t kSlots = common::Reader<Force>::kSlots;
  {
    common::Writer<Force> first(a, name, topics::kServoCf.writer_profile);
    ASSERT_TRUE(first.wait_for_matched(1, std::chrono::seconds(5)));
    ASSERT_TRUE(reader.wait_for_matched(1, std::chrono::seconds(5)));
    ASSERT_TRUE(eventually([&] {
      for (std::uint32_t id = 1; id <= kSlots; ++id) (void)first.write(force(id));
      for (std::uint32_t id = 1; id <= kSlots; ++id)
        if (reader.find_slot(id) < 0) return false;
      return true;
    }));
    // Every slot taken by a live writer: a new key finds none.
    common::Writer<Force> extra(a, name, topics::kServoCf.writer_profile);
    ASSERT_TRUE(reader.wait_for_matched(2, std::chrono::seconds(5)));
    ASSERT_TRUE(eventually([&] {
      (void)extra.write(force(100));
      return reader.stats().slots_full > 0;
    }));
    EXPECT_EQ(reader.find_slot(100), -1);
  }  // both writers gone: their slots may be reused
  ASSERT_TRUE(eventually([&] { return reader.matched() == 0; }, std::chrono::seconds(5)));
  common::Writer<Force> second(a, name, topics::kServoCf.writer_profile);
  ASSERT_TRUE(second.wait_for_matched(1, std::chrono::seconds(5)));
  ASSERT_TRUE(eventually([&] {
    (void)second.write(force(200));
    return reader.find_slot(200) >= 0;
  }));
  const common::SlotStatus st = reader.slot_status(static_cast<std::size_t>(reader.find_slot(200)));
  EXPECT_EQ(st.source_id, 200u);
  EXPECT_TRUE(st.alive);
  EXPECT_GE(st.received, 1u);
  EXPECT_GE(reader.stats().slots_reclaimed, 1u);
}

}  // namespace
}  // namespace cdhd::test

namespace cdhd::test {
namespace {

TEST(DdsSlots, SecondMasterReasonCrossesTheWire) {
  common::msg::OperatingState s;
  s.state = common::msg::OperatingStateKind::kFault;
  s.reason_code = common::msg::StateReason::kSecondMaster;
  ::cdhd::OperatingState wire;
  common::WireTraits<::cdhd::OperatingState>::to_wire(s, wire);
  EXPECT_EQ(wire.reason_code(), ::cdhd::REASON_SECOND_MASTER);
  common::msg::OperatingState back;
  common::WireTraits<::cdhd::OperatingState>::from_wire(wire, back);
  EXPECT_EQ(back.reason_code, common::msg::StateReason::kSecondMaster);
  EXPECT_EQ(common::msg::to_string(common::msg::StateReason::kSecondMaster),
            "another master on this device");
}

}  // namespace
}  // namespace cdhd::test
