// Across processes: the `cdhd-echo` executable answers poses from this process; killed with
// SIGKILL (no goodbye on the wire), its source misses deadlines and loses liveliness.
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <atomic>
#include <cdhd/common/topics.hpp>
#include <cstdlib>
#include <thread>

#include "dds_test_support.hpp"

extern char** environ;

namespace cdhd::test {
namespace {

namespace msg = common::msg;
namespace topics = common::topics;
using namespace std::chrono_literals;

pid_t spawn_echo(const std::string& device, std::uint32_t source_id) {
  const std::string exe = std::string(CDHD_BINARY_DIR) + "/remote/cdhd-echo";
  std::vector<std::string> args = {exe,
                                   "--device-name",
                                   device,
                                   "--source-id",
                                   std::to_string(source_id),
                                   "--stiffness",
                                   "50",
                                   "--profile",
                                   "cdhd.participant.loopback",
                                   "--domain",
                                   std::to_string(kTestDomain),
                                   "--duration",
                                   "30"};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = -1;
  if (posix_spawn(&pid, exe.c_str(), nullptr, nullptr, argv.data(), environ) != 0) return -1;
  return pid;
}

TEST(DdsProcess, EchoProcessAnswersAndItsSigkillIsDetected) {
  const std::string dev = unique_prefix();
  common::Participant master(loopback_options("process-master"));
  common::Writer<cdhd::PoseGrasp> poses(master, topics::topic_name(dev, topics::kMeasuredCp),
                                        topics::kMeasuredCp.writer_profile);
  common::Reader<cdhd::ForceCommand> forces(master, topics::topic_name(dev, topics::kServoCf),
                                            topics::kServoCf.reader_profile);
  const pid_t echo = spawn_echo(dev, 9);
  ASSERT_GT(echo, 0) << "cannot start cdhd-echo";
  struct Reaper {
    pid_t pid;
    ~Reaper() {
      kill(pid, SIGKILL);
      waitpid(pid, nullptr, 0);
    }
  } reaper{echo};
  ASSERT_TRUE(poses.wait_for_matched(1, 10s));
  ASSERT_TRUE(forces.wait_for_matched(1, 10s));

  std::atomic<bool> stop{false};
  std::thread pacer([&] {
    msg::PoseGrasp pose;
    pose.device_id = msg::device_id_for(dev);  // the device the echo serves
    pose.position = {0.02, 0.0, 0.0};
    auto next = std::chrono::steady_clock::now();
    while (!stop.load()) {
      (void)poses.write(pose);
      next += 1ms;
      std::this_thread::sleep_until(next);
    }
  });
  int slot = -1;
  const bool answered = eventually(
      [&] {
        slot = forces.find_slot(9);
        return slot >= 0 && forces.slot_status(static_cast<std::size_t>(slot)).received >= 200;
      },
      5s);
  common::SlotStatus before{};
  msg::ForceCommand cmd;
  bool got = false;
  if (answered) {
    before = forces.slot_status(static_cast<std::size_t>(slot));
    got = forces.read(static_cast<std::size_t>(slot), cmd);
    kill(echo, SIGKILL);
  }
  bool lost_liveliness = false;
  std::uint64_t misses_after = 0;
  if (answered) {
    const auto s = static_cast<std::size_t>(slot);
    lost_liveliness = eventually([&] { return !forces.slot_status(s).alive; }, 3s);
    misses_after = forces.slot_status(s).deadline_missed;
  }
  stop.store(true);
  pacer.join();
  ASSERT_TRUE(answered) << "no answers from the cdhd-echo process";
  ASSERT_TRUE(got);
  EXPECT_EQ(cmd.source_id, 9u);
  EXPECT_NEAR(cmd.force[0], -50.0 * 0.02, 1e-12);
  EXPECT_GE(cmd.pose_seq, 1u);
  EXPECT_LE(cmd.pose_seq, poses.last_seq());
  EXPECT_TRUE(before.alive);
  EXPECT_TRUE(lost_liveliness) << "liveliness of the killed source not lost";
  EXPECT_GE(misses_after, before.deadline_missed + 10) << "deadline misses after the kill";
  // The killed process left its shared-memory segments behind.
  EXPECT_EQ(std::system("fastdds shm clean > /dev/null 2>&1"), 0);
}

}  // namespace
}  // namespace cdhd::test
