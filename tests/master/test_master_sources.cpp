// The master's DDS edge and its sources: configured source ids own their slots, a source
// counts as present only once it delivered a valid sample, every sample carries the device
// id, and a second master on the same device is detected (in process and between two
// cdhd-master processes).
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "cdhd/common/dds.hpp"
#include "cdhd/common/process.hpp"
#include "cdhd/common/topics.hpp"
#include "cdhd/master/config.hpp"
#include "cdhd/master/dds_io.hpp"
#include "loop_fixture.hpp"

namespace cdhd::master::test {
namespace {

namespace topics = common::topics;
constexpr const char* kProfile = "cdhd.participant.loopback.udp";

std::uint32_t test_domain() {
  return 100u + static_cast<std::uint32_t>(getpid() % 100);
}
std::string test_device(const char* tag) {
  return std::string("t") + std::to_string(getpid()) + tag;
}
common::ParticipantOptions participant(const std::string& name) {
  common::ParticipantOptions o;
  o.profile = kProfile;
  o.domain_id = test_domain();
  o.name = name;
  return o;
}
LoopConfig one_source(std::uint32_t id) {
  LoopConfig cfg;
  cfg.sources.push_back(test_source(id));
  return cfg;
}
msg::ForceCommand force(std::uint32_t source_id) {
  msg::ForceCommand f;
  f.source_id = source_id;
  f.force = {0.5, 0.0, 0.0};
  return f;
}
bool eventually(const std::function<bool()>& done,
                std::chrono::milliseconds timeout = std::chrono::seconds(5)) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (!done()) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return true;
}

/// A force source's ends: a servo_cf writer and a measured_cp reader.
struct FakeSource {
  explicit FakeSource(const std::string& device)
      : p(participant("source")),
        writer(p, topics::topic_name(device, topics::kServoCf), topics::kServoCf.writer_profile),
        poses(p, topics::topic_name(device, topics::kMeasuredCp),
              topics::kMeasuredCp.reader_profile) {}
  common::Participant p;
  common::Writer<::cdhd::ForceCommand> writer;
  common::Reader<::cdhd::PoseGrasp> poses;
};

TEST(MasterSourcesTest, UnknownSourceIdsFloodingFirstDoNotLockOutTheConfiguredOne) {
  const std::string device = test_device("flood");
  common::Participant mp(participant("master"));
  DdsIo io(mp, device, one_source(1), 9);
  FakeSource src(device);
  ASSERT_TRUE(src.writer.wait_for_matched(1, std::chrono::seconds(10)));
  ASSERT_TRUE(eventually([&] {
    for (std::uint32_t id = 500; id < 600; ++id) (void)src.writer.write(force(id));
    return io.unknown_sources() >= 100;
  }));
  ReceivedForce got;
  ASSERT_TRUE(eventually([&] {
    (void)src.writer.write(force(1));
    return io.read_force(0, got);
  }));
  EXPECT_EQ(got.command.source_id, 1u);
  EXPECT_EQ(got.command.force[0], 0.5);
  EXPECT_TRUE(io.link(0).alive);
  EXPECT_GE(io.unknown_sources(), 100u);
  EXPECT_GE(io.last_unknown_source(), 500u);
  EXPECT_LT(io.last_unknown_source(), 600u);
  const std::vector<std::uint32_t> ids = io.unknown_source_ids();
  EXPECT_FALSE(ids.empty());
  EXPECT_LE(ids.size(), DdsIo::kMaxUnknownIds);
  for (const std::uint32_t id : ids) {
    EXPECT_GE(id, 500u);
    EXPECT_LT(id, 600u);
  }
}

TEST(MasterSourcesTest, AMatchedSourceThatNeverWritesIsNotCountedAsPresent) {
  const std::string device = test_device("silent");
  common::Participant mp(participant("master"));
  DdsIo io(mp, device, one_source(1), 42);
  FakeSource src(device);
  ASSERT_TRUE(src.writer.wait_for_matched(1, std::chrono::seconds(10)));
  ASSERT_TRUE(src.poses.wait_for_matched(1, std::chrono::seconds(10)));
  // Matched both ways, nothing written: not a source yet.
  EXPECT_FALSE(io.wait_for_sources(1, std::chrono::milliseconds(500)));
  EXPECT_EQ(io.delivering_sources(), 0);
  // An unknown id delivering does not count either.
  for (int i = 0; i < 20; ++i) (void)src.writer.write(force(2));
  EXPECT_FALSE(io.wait_for_sources(1, std::chrono::milliseconds(200)));

  std::thread writes([&] {
    for (int i = 0; i < 200; ++i) {
      (void)src.writer.write(force(1));
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  });
  EXPECT_TRUE(io.wait_for_sources(1, std::chrono::seconds(5)));
  writes.join();
  EXPECT_EQ(io.delivering_sources(), 1);

  // The device id on the published pose.
  msg::PoseGrasp pose;
  msg::PoseGrasp seen;
  EXPECT_TRUE(eventually([&] {
    (void)io.post_pose(pose);
    return src.poses.read(seen);
  }));
  EXPECT_EQ(seen.device_id, 42u);
}

TEST(MasterSourcesTest, ASecondMasterOnTheDeviceIsSeenByBothAndItsDepartureToo) {
  const std::string device = test_device("two");
  common::Participant pa(participant("master-a"));
  auto a = std::make_unique<DdsIo>(pa, device, one_source(1), 5);
  // Alone (with a force source, which writes no status): no foreign master.
  FakeSource src(device);
  ASSERT_TRUE(src.writer.wait_for_matched(1, std::chrono::seconds(10)));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(a->foreign_masters(), 0);
  EXPECT_FALSE(a->foreign_master());

  // Another device's master: not ours.
  common::Participant pc(participant("master-c"));
  auto other_device = std::make_unique<DdsIo>(pc, device + "x", one_source(1), 6);
  common::Participant pb(participant("master-b"));
  auto b = std::make_unique<DdsIo>(pb, device, one_source(1), 5);
  EXPECT_TRUE(eventually([&] { return a->foreign_master() && b->foreign_master(); }));
  EXPECT_EQ(a->foreign_masters(), 1);
  EXPECT_EQ(b->foreign_masters(), 1);
  b.reset();
  EXPECT_TRUE(eventually([&] { return !a->foreign_master(); }));
  EXPECT_EQ(a->foreign_masters_seen(), 1);
  EXPECT_EQ(other_device->foreign_masters_seen(), 0);
}

// --- Two cdhd-master processes on one device -------------------------------------------------

TEST(MasterProcessTest, TwoMastersOnOneDeviceSeeEachOther) {
  const std::string bin = CDHD_BINARY_DIR;
  const std::string device = test_device("dup");
  const std::string domain = std::to_string(test_domain());
  const std::string tmp = ::testing::TempDir();
  const std::string tag = std::to_string(getpid());
  const std::string summary_a = tmp + "/cdhd_master_a_" + tag + ".json";
  const std::string summary_b = tmp + "/cdhd_master_b_" + tag + ".json";
  const auto spawn = [&](const std::string& summary, const std::string& log,
                         std::vector<std::string> extra) {
    std::vector<std::string> args = {bin + "/master/cdhd-master",
                                     "--device",
                                     "sim",
                                     "--profile",
                                     kProfile,
                                     "--domain",
                                     domain,
                                     "--device-name",
                                     device,
                                     "--duration",
                                     "3",
                                     "--summary-file",
                                     summary};
    args.insert(args.end(), extra.begin(), extra.end());
    common::SpawnOptions o;
    o.log_file = log;
    return common::ChildProcess::spawn(args, o);
  };
  common::ChildProcess a = spawn(summary_a, tmp + "/cdhd_master_a.log", {"--device-id", "77"});
  common::ChildProcess b = spawn(summary_b, tmp + "/cdhd_master_b.log", {});
  // Each was refused by the other (common::Exit::kRefused): neither may exit 0 as if its run
  // had been a good one.
  EXPECT_EQ(a.wait_for(std::chrono::seconds(30)).value_or(-2), 5);
  EXPECT_EQ(b.wait_for(std::chrono::seconds(30)).value_or(-2), 5);

  std::ifstream in_a(summary_a);
  std::ifstream in_b(summary_b);
  ASSERT_TRUE(in_a) << summary_a;
  ASSERT_TRUE(in_b) << summary_b;
  const nlohmann::json ja = nlohmann::json::parse(in_a);
  const nlohmann::json jb = nlohmann::json::parse(in_b);
  EXPECT_EQ(ja["foreign_masters"], 1) << ja.dump(2);
  EXPECT_EQ(jb["foreign_masters"], 1) << jb.dump(2);
  EXPECT_EQ(ja["device_id"], 77);
  EXPECT_EQ(jb["device_id"], device_id_for(device));
  EXPECT_EQ(ja["unknown_sources"]["samples"], 0);
}

}  // namespace
}  // namespace cdhd::master::test
