// Keyed reader slots: configured keys own their slots (a flood of unknown keys cannot lock
// them out), and without configured keys a slot whose writer is gone goes to a new key.
#include <gtest/gtest.h>

#include <atomic>
#include <cdhd/common/dds.hpp>
#include <cdhd/common/topics.hpp>
#include <chrono>
#include <memory>
#include <string>
#include <thread>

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

// A servo_cf topic whose two writers are in one participant (writers are told apart by their
// GUIDs, and each test participant takes one of the few participant ids the loopback initial
// peers cover), and the reader's participant.
struct TwoWriters {
  std::string name = topics::topic_name(unique_prefix(), topics::kServoCf);
  common::Participant writers{loopback_options(name + "-w", true)};
  common::Participant reader{loopback_options(name + "-r", true)};
};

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

// The key filter keeps unknown keys out of Fast DDS's history: no instance of theirs exists
// in the reader (Fast DDS keeps one per key ever seen, unless bounded: a writer inventing
// keys grew the master's memory by ~11 MB/s), and the reader's resource limits hold as many
// instances as it has expected keys. Catches the filter left out (lookup_instance finds the
// unknown keys) and unbounded resource limits.
TEST(DdsSlots, UnknownKeysCreateNoInstanceAndTheInstancesAreBounded) {
  const std::string name = topics::topic_name(unique_prefix(), topics::kServoCf);
  common::Participant a(loopback_options(name + "-w", true));
  common::Participant b(loopback_options(name + "-r", true));
  common::Writer<Force> writer(a, name, topics::kServoCf.writer_profile);
  common::ReaderOptions<Force> ropt;
  ropt.expected_keys = {1, 2};
  std::atomic<std::uint64_t> reported{0};
  ropt.on_unknown_key = [&](std::uint32_t) { reported.fetch_add(1); };
  common::Reader<Force> reader(b, name, topics::kServoCf.reader_profile, ropt);
  common::Reader<Force> tool(b, name, topics::kServoCf.reader_profile);  // no expected keys
  ASSERT_TRUE(writer.wait_for_matched(2, std::chrono::seconds(5)));
  ASSERT_TRUE(reader.wait_for_matched(1, std::chrono::seconds(5)));
  EXPECT_EQ(reader.native().get_qos().resource_limits().max_instances, 2);
  EXPECT_EQ(tool.native().get_qos().resource_limits().max_instances,
            common::detail::kToolReaderInstances);

  constexpr std::uint32_t kIds = 2000;  // far more than any bound
  ASSERT_TRUE(eventually([&] {
    for (std::uint32_t id = kFirstUnknown; id < kFirstUnknown + kIds; ++id)
      (void)writer.write(force(id));
    return reader.stats().unknown_keys >= kIds;
  }));
  EXPECT_EQ(reported.load(), reader.stats().unknown_keys);  // every refused sample reported
  Force wire;
  std::size_t known = 0;
  for (std::uint32_t id = kFirstUnknown; id < kFirstUnknown + kIds; ++id) {
    wire.source_id(id);
    if (reader.native().lookup_instance(&wire) !=
        eprosima::fastrtps::rtps::c_InstanceHandle_Unknown)
      ++known;
  }
  EXPECT_EQ(known, 0u) << "unknown keys reached the history of the filtered reader";
  // The expected keys still get through, after the flood.
  common::msg::ForceCommand got;
  ASSERT_TRUE(eventually([&] {
    (void)writer.write(force(2));
    return reader.read(1, got);
  }));
  EXPECT_EQ(got.source_id, 2u);
}

// Exactly one writer owns a key: a second writer of it is refused and counted (its sequence
// counts as no loss), and once the owner is gone, the other takes over (a restart, sequence
// afresh). Catches accepting every writer (the slot alternates between the two, their
// sequences make "loss" and "restarts"), and never handing a key over (a restarted source
// would stay locked out).
TEST(DdsSlots, OneWriterOwnsAKeyAndAnotherTakesOverOnlyOnceItIsGone) {
  TwoWriters t;
  const std::string& name = t.name;
  common::ReaderOptions<Force> ropt;
  ropt.expected_keys = {1};
  std::atomic<int> competing_calls{0};
  ropt.on_competing = [&](std::size_t slot, const eprosima::fastrtps::rtps::InstanceHandle_t&) {
    EXPECT_EQ(slot, 0u);
    competing_calls.fetch_add(1);
  };
  common::Reader<Force> reader(t.reader, name, topics::kServoCf.reader_profile, ropt);
  auto owner =
      std::make_unique<common::Writer<Force>>(t.writers, name, topics::kServoCf.writer_profile);
  common::Writer<Force> second(t.writers, name, topics::kServoCf.writer_profile);
  ASSERT_TRUE(reader.wait_for_matched(2, std::chrono::seconds(5)));
  common::msg::ForceCommand mine = force(1), theirs = force(1);
  theirs.force = {-7.0, 0.0, 0.0};
  common::msg::ForceCommand got;
  ASSERT_TRUE(eventually([&] {
    (void)owner->write(mine);
    return reader.read(0, got);
  }));
  // Both write: only the owner's samples fill the slot.
  for (int i = 0; i < 300; ++i) {
    (void)owner->write(mine);
    (void)second.write(theirs);
    if (reader.read(0, got)) {
      EXPECT_EQ(got.force[0], 1.0) << "a second writer's sample";
    }
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  ASSERT_TRUE(eventually([&] { return reader.slot_status(0).competing > 0; }));
  common::SlotStatus st = reader.slot_status(0);
  // The second writer's sequence is not the owner's loss (interleaved, the two sequences
  // made a "gap" of the owner's lead at every switch); only real UDP drops may count here.
  EXPECT_LT(st.lost, 10u);
  EXPECT_EQ(st.owner_changes, 0u);
  EXPECT_GT(st.last_competing_ns, 0u);
  EXPECT_EQ(reader.stats().competing, st.competing);
  EXPECT_GE(competing_calls.load(), 1);
  const auto [owner_guid, competitor_guid] = reader.writers(0);
  EXPECT_FALSE(owner_guid.empty());
  EXPECT_FALSE(competitor_guid.empty());
  EXPECT_NE(owner_guid, competitor_guid);

  owner.reset();  // the owner leaves (unmatched): the second writer's samples are taken
  ASSERT_TRUE(eventually([&] {
    (void)second.write(theirs);
    return reader.read(0, got) && got.force[0] == -7.0;
  }));
  st = reader.slot_status(0);
  EXPECT_EQ(st.owner_changes, 1u);
  EXPECT_LT(st.lost, 10u);  // its sequence starts afresh: no gap from the old owner's
  EXPECT_EQ(reader.writers(0).first, competitor_guid);
}

// ReaderOptions::owner_timeout: an owner silent beyond it loses its key to a writer that
// writes it (a restarted source whose predecessor is not yet unmatched), within it not.
TEST(DdsSlots, AnOwnerSilentBeyondTheOwnerTimeoutLosesItsKey) {
  TwoWriters t;
  const std::string& name = t.name;
  common::ReaderOptions<Force> ropt;
  ropt.expected_keys = {1};
  ropt.owner_timeout = std::chrono::milliseconds(200);
  common::Reader<Force> reader(t.reader, name, topics::kServoCf.reader_profile, ropt);
  common::Writer<Force> owner(t.writers, name, topics::kServoCf.writer_profile);
  common::Writer<Force> next(t.writers, name, topics::kServoCf.writer_profile);
  ASSERT_TRUE(reader.wait_for_matched(2, std::chrono::seconds(5)));
  common::msg::ForceCommand got;
  ASSERT_TRUE(eventually([&] {
    (void)owner.write(force(1));
    return reader.read(0, got);
  }));
  (void)next.write(force(1));  // within the timeout: refused
  ASSERT_TRUE(eventually([&] { return reader.slot_status(0).competing > 0; }));
  EXPECT_EQ(reader.slot_status(0).owner_changes, 0u);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the owner falls silent
  ASSERT_TRUE(eventually([&] {
    (void)next.write(force(1));
    return reader.slot_status(0).owner_changes == 1;
  }));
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
