// The master over real Fast DDS on loopback (UDPv4 on 127.0.0.1, separate participants): the
// echo force source answering every pose for 10 s at 1 kHz; deadline-miss fade when the
// source stops; and the two executables as separate processes.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "cdhd/common/dds.hpp"
#include "cdhd/common/loop_thread.hpp"
#include "cdhd/common/process.hpp"
#include "cdhd/common/topics.hpp"
#include "cdhd/master/dds_io.hpp"
#include "cdhd/remote/echo_node.hpp"
#include "loop_fixture.hpp"

namespace cdhd::master::test {
namespace {

constexpr const char* kProfile = "cdhd.participant.loopback.udp";

/// A domain and topic prefix of our own: other test runs on this host stay apart.
std::uint32_t test_domain() {
  return 100u + static_cast<std::uint32_t>(getpid() % 100);
}
std::string test_device(const char* tag) {
  return std::string("t") + std::to_string(getpid()) + tag;
}

common::ParticipantOptions participant(const char* name) {
  common::ParticipantOptions o;
  o.profile = kProfile;
  o.domain_id = test_domain();
  o.name = name;
  return o;
}

LoopConfig dds_loop_config() {
  LoopConfig cfg;
  SourceConfig s = test_source(1);
  s.fade_out_s = 0.05;
  s.fade_in_s = 0.1;
  s.hold_s = 0.01;
  cfg.sources.push_back(s);
  return cfg;
}

remote::EchoConfig echo_config(const std::string& device) {
  remote::EchoConfig e;
  e.device = device;
  e.source_id = 1;
  e.stiffness = 50.0;  // spring to the origin: a few newtons at the workspace centre
  e.max_force = 5.0;
  return e;
}

TEST(MasterDdsTest, EchoAnswersEveryPoseForTenSeconds) {
  const std::string device = test_device("rt");
  const device::Geometry g = default_geometry();
  device::SimDevice sim(g, {});
  sim.configure();
  common::Participant master_participant(participant("master"));
  common::Participant echo_participant(participant("echo"));
  const LoopConfig cfg = dds_loop_config();
  DdsIo io(master_participant, device, cfg);
  remote::EchoNode echo(echo_participant, echo_config(device));
  ASSERT_TRUE(io.wait_for_matched_sources(1, std::chrono::seconds(10)));
  ASSERT_TRUE(echo.wait_for_peer(std::chrono::seconds(10)));

  auto loop = std::make_unique<HapticLoop>(cfg, sim, io);
  msg::OperatingStateCommand enable;
  enable.command = msg::OperatingCommandKind::kEnable;
  ASSERT_TRUE(loop->commands().push(enable));
  {
    common::LoopThread thread(*loop, 1000.0, common::RealtimeOptions{}, 10000);
    thread.start();
    thread.join();
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(100));  // last answers drain

  const remote::EchoStats es = echo.stats();
  const msg::SourceState& src = loop->sources().state(0);
  EXPECT_EQ(loop->counters().cycles, 10000u);
  EXPECT_EQ(loop->counters().poses, 10000u);
  // Poses superseded before sending (the hand-off to the publisher thread) leave gaps the echo
  // sees; the loopback wire loses none on top. The hand-off queue holds 32 poses, so none
  // is superseded unless the publisher thread was starved for 32 periods.
  const std::uint64_t superseded = io.poses_superseded();
  EXPECT_LE(es.poses_lost, superseded);
  EXPECT_LE(superseded - std::min(superseded, es.poses_lost), 3u) << "lost " << es.poses_lost;
  EXPECT_EQ(es.answered, es.poses);
  std::uint64_t servo_lost = 1;
  for (const TopicCounters& t : io.traffic()) {
    if (t.topic.find("servo_cf[1]") != std::string::npos) {
      servo_lost = t.lost_on_wire;
      EXPECT_EQ(t.received, es.answered);
    }
  }
  EXPECT_EQ(servo_lost, 0u);
  // Every answer was used by the loop or superseded by a newer one within the same cycle
  // (a few arrive after the last cycle). How many two-in-a-cycle arrivals there are depends on
  // the machine's load (7886 of 10000 accepted on a loaded 2-core CI run), so the bound is only
  // that most were used.
  EXPECT_GE(src.accepted + src.superseded + 20, es.answered)
      << "accepted " << src.accepted << " superseded " << src.superseded;
  EXPECT_GT(src.accepted, es.answered / 2);
  EXPECT_EQ(src.rejected, 0u);
  // Round trip through the echoed seq: one per accepted sample.
  const RttHistogram& rtt = loop->sources().rtt(0);
  EXPECT_EQ(rtt.count(), src.accepted);
  EXPECT_GT(rtt.percentile(0.5), 0);
  EXPECT_LT(rtt.percentile(0.5), 2000000);  // a sanity bound (2 ms), not a performance claim
  EXPECT_EQ(loop->state(), msg::OperatingStateKind::kDisabled);  // deactivated at the end
  EXPECT_EQ(loop->counters().transitions, 2u);                   // ENABLED, then DISABLED: no fault
}

// With the spec stream QoS the DDS deadline reports the miss; with the light QoS (no DDS
// timers) the reader layer does.
void source_that_stops_fades_out(bool light) {
  const std::string device = test_device(light ? "dll" : "dl");
  const device::Geometry g = default_geometry();
  device::SimDevice sim(g, {});
  sim.configure();
  common::Participant master_participant(participant("master"));
  common::Participant echo_participant(participant("echo"));
  const LoopConfig cfg = dds_loop_config();
  DdsIo io(master_participant, device, cfg, 0, light);
  remote::EchoConfig echo_cfg = echo_config(device);
  echo_cfg.light_qos = light;

  // Watch the published status (reliable, 100 Hz) from the other participant.
  std::mutex mutex;
  std::vector<common::msg::SourceState> seen;
  common::ReaderOptions<::cdhd::DeviceStatus> ropt;
  ropt.on_sample = [&](const common::msg::DeviceStatus& s, std::size_t) {
    std::lock_guard<std::mutex> lock(mutex);
    seen.push_back(s.sources[0]);
  };
  common::Reader<::cdhd::DeviceStatus> status_reader(
      echo_participant, common::topics::topic_name(device, common::topics::kStatus),
      common::topics::kStatus.reader_profile, ropt);

  auto echo = std::make_unique<remote::EchoNode>(echo_participant, echo_cfg);
  ASSERT_TRUE(io.wait_for_matched_sources(1, std::chrono::seconds(10)));
  ASSERT_TRUE(status_reader.wait_for_matched(1, std::chrono::seconds(10)));

  auto loop = std::make_unique<HapticLoop>(cfg, sim, io);
  msg::OperatingStateCommand enable;
  enable.command = msg::OperatingCommandKind::kEnable;
  ASSERT_TRUE(loop->commands().push(enable));
  common::LoopThread thread(*loop, 1000.0, common::RealtimeOptions{}, 0);
  thread.start();
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  std::size_t before_stop = 0;
  {
    std::lock_guard<std::mutex> lock(mutex);
    before_stop = seen.size();
    ASSERT_GT(before_stop, 50u);
    EXPECT_EQ(seen.back().mode, common::msg::SourceMode::kActive);
    EXPECT_DOUBLE_EQ(seen.back().weight, 1.0);
  }
  echo.reset();  // the source stops answering
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  thread.request_stop();
  thread.join();

  std::lock_guard<std::mutex> lock(mutex);
  ASSERT_GT(seen.size(), before_stop + 20);
  const common::msg::SourceState last = seen.back();
  EXPECT_EQ(last.mode, common::msg::SourceMode::kLost);
  EXPECT_DOUBLE_EQ(last.weight, 0.0);
  EXPECT_GT(last.deadline_missed, 0u);
  // The weight falls monotonically (no jump back up) and passes through intermediate values:
  // a fade, not a step. 50 ms of fade at 100 Hz status: a few samples in between.
  int intermediate = 0;
  for (std::size_t i = before_stop; i < seen.size(); ++i) {
    EXPECT_LE(seen[i].weight, seen[i - 1].weight + 1e-12);
    if (seen[i].weight > 0.0 && seen[i].weight < 1.0) ++intermediate;
  }
  EXPECT_GE(intermediate, 2);
}

TEST(MasterDdsTest, SourceThatStopsFadesOutOnDeadlineMiss) {
  source_that_stops_fades_out(false);
}

TEST(MasterDdsTest, SourceThatStopsFadesOutOnDeadlineMissLightQos) {
  source_that_stops_fades_out(true);
}

// --- Separate processes --------------------------------------------------------------------

common::ChildProcess spawn(const std::vector<std::string>& args, const std::string& log) {
  common::SpawnOptions o;
  o.log_file = log;
  return common::ChildProcess::spawn(args, o);
}

// --duration is seconds of wall time: a master frozen for 1 s of a 2 s run (SIGSTOP, as a
// starved machine does) still ends about 2 s after it started. Counting cycles, the skipped
// periods of the freeze had to be run again after it: ~3 s.
TEST(MasterProcessTest, DurationIsWallTimeAcrossAFreeze) {
  const std::string tmp = ::testing::TempDir();
  const std::string summary = tmp + "/cdhd_master_freeze_" + std::to_string(getpid()) + ".json";
  common::ChildProcess master =
      spawn({std::string(CDHD_BINARY_DIR) + "/master/cdhd-master", "--no-dds", "--priority", "0",
             "--duration", "2", "--summary-file", summary},
            tmp + "/cdhd_master_freeze.log");
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  master.signal(SIGSTOP);
  std::this_thread::sleep_for(std::chrono::seconds(1));
  master.signal(SIGCONT);
  EXPECT_EQ(master.wait_for(std::chrono::seconds(30)).value_or(-2), 0);
  std::ifstream in(summary);
  ASSERT_TRUE(in) << "no summary at " << summary;
  const nlohmann::json js = nlohmann::json::parse(in);
  EXPECT_EQ(js["ended_by"], "duration elapsed");
  EXPECT_GE(js["elapsed_s"].get<double>(), 2.0);
  EXPECT_LT(js["elapsed_s"].get<double>(), 2.8) << js.dump(2);
}

TEST(MasterProcessTest, MasterAndEchoExecutablesOverLoopback) {
  const std::string bin = CDHD_BINARY_DIR;
  const std::string device = test_device("proc");
  const std::string domain = std::to_string(test_domain());
  const std::string tmp = ::testing::TempDir();
  const std::string summary = tmp + "/cdhd_master_summary_" + std::to_string(getpid()) + ".json";
  common::ChildProcess echo =
      spawn({bin + "/remote/cdhd-echo", "--profile", kProfile, "--domain", domain, "--device-name",
             device, "--stiffness", "50", "--duration", "20"},
            tmp + "/cdhd_echo.log");
  common::ChildProcess master =
      spawn({bin + "/master/cdhd-master", "--device", "sim", "--profile", kProfile, "--domain",
             domain, "--device-name", device, "--duration", "3", "--enable", "--wait-sources", "1",
             "--summary-file", summary},
            tmp + "/cdhd_master.log");
  const int master_rc = master.wait_for(std::chrono::seconds(30)).value_or(-2);
  echo.signal(SIGTERM);  // a clean shutdown on SIGTERM
  const int echo_rc = echo.wait_for(std::chrono::seconds(10)).value_or(-2);
  EXPECT_EQ(master_rc, 0);
  EXPECT_EQ(echo_rc, 0);

  std::ifstream in(summary);
  ASSERT_TRUE(in) << "no summary at " << summary;
  const nlohmann::json js = nlohmann::json::parse(in);
  // --duration is wall time (it used to count 3000 cycles, however long they took).
  EXPECT_GE(js["elapsed_s"].get<double>(), 3.0);
  EXPECT_LE(js["cycles"].get<double>(), 1000.0 * js["elapsed_s"].get<double>() + 1.0);
  ASSERT_FALSE(js["sources"].empty());
  const nlohmann::json& echo_source = js["sources"][0];  // the echo source, first in the config
  EXPECT_EQ(echo_source["id"], 1);
  // Most cycles used an answer (how many depends on the machine's load: see above).
  EXPECT_GT(echo_source["accepted"].get<double>(), 1500.0);
  EXPECT_EQ(echo_source["rtt_count"], echo_source["accepted"]);
  EXPECT_EQ(js["state"], "DISABLED");
  bool servo_seen = false;
  for (const auto& t : js["topics"]) {
    if (t["topic"].get<std::string>().find("servo_cf[1]") == std::string::npos) continue;
    servo_seen = true;
    EXPECT_GE(t["received"].get<double>(), echo_source["accepted"].get<double>());
    EXPECT_EQ(t["lost_on_wire"].get<double>(), 0.0);
  }
  EXPECT_TRUE(servo_seen) << js.dump(2);
}

}  // namespace
}  // namespace cdhd::master::test
