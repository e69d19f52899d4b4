// A process's own freeze beyond its participant lease is seen from a clock gap
// (common/freeze_watch.hpp), and the lease is the participant's own (Participant::lease()):
// the remote nodes re-join the domain after such a freeze (docs/dds.md).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cdhd/common/freeze_watch.hpp>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "dds_test_support.hpp"

namespace cdhd::test {
namespace {

using common::FreezeWatch;
using std::chrono::milliseconds;
using std::chrono::nanoseconds;
using std::chrono::seconds;

constexpr std::int64_t kMs = 1000000;

TEST(FreezeWatch, ThresholdIsAFixedShareOfTheLeaseAndNoneForAnInfiniteLease) {
  EXPECT_EQ(FreezeWatch::threshold_for_lease(seconds(10)), seconds(8));
  EXPECT_EQ(FreezeWatch::threshold_for_lease(seconds(2)), milliseconds(1600));
  EXPECT_EQ(FreezeWatch::threshold_for_lease(nanoseconds::max()), nanoseconds::max());
  EXPECT_EQ(FreezeWatch::threshold_for_lease(nanoseconds::zero()), nanoseconds::max());
  EXPECT_FALSE(FreezeWatch(nanoseconds::max()).armed());
  EXPECT_FALSE(FreezeWatch().armed());
}

TEST(FreezeWatch, ReportsOnlyAGapLongerThanTheThreshold) {
  FreezeWatch w(seconds(8));
  std::int64_t t = 1000 * kMs;
  EXPECT_EQ(w.check(t), nanoseconds::zero());  // the first check only starts the watch
  for (int i = 0; i < 50; ++i) {               // woken every 100-200 ms: no freeze
    t += (i % 2 == 0 ? 100 : 200) * kMs;
    EXPECT_EQ(w.check(t), nanoseconds::zero());
  }
  t += 8000 * kMs;  // exactly the threshold: not beyond it
  EXPECT_EQ(w.check(t), nanoseconds::zero());
  t += 12100 * kMs;  // SIGSTOP for 12 s
  EXPECT_EQ(w.check(t), milliseconds(12100));
  t += 100 * kMs;  // running again: reported once
  EXPECT_EQ(w.check(t), nanoseconds::zero());
  w.restart();  // work that blocked the watching thread on purpose (a re-join)
  t += 30000 * kMs;
  EXPECT_EQ(w.check(t), nanoseconds::zero());
  t += 8001 * kMs;
  EXPECT_EQ(w.check(t), milliseconds(8001));
}

TEST(FreezeWatch, MeasuresFromTheMarkOnly) {
  // A thread that marks before each wait: a long stretch of other work (blocked in a DDS call)
  // between a check and the next mark is no freeze; a long wait is.
  FreezeWatch w(seconds(1));
  std::int64_t t = 1000 * kMs;
  w.mark(t);
  t += 100 * kMs;
  EXPECT_EQ(w.check(t), nanoseconds::zero());
  t += 5000 * kMs;  // blocked outside the wait
  w.mark(t);
  t += 100 * kMs;
  EXPECT_EQ(w.check(t), nanoseconds::zero());
  w.mark(t);
  t += 4000 * kMs;  // frozen in the wait
  EXPECT_EQ(w.check(t), seconds(4));
}

TEST(FreezeWatch, ADisarmedWatchNeverReports) {
  FreezeWatch w;
  EXPECT_EQ(w.check(1 * kMs), nanoseconds::zero());
  EXPECT_EQ(w.check(1000000 * kMs), nanoseconds::zero());
  w.arm(seconds(1));
  EXPECT_EQ(w.check(1000001 * kMs), nanoseconds::zero());  // arm() restarts the watch
  EXPECT_EQ(w.check(1002001 * kMs), seconds(2));
}

TEST(FreezeWatch, SeesARealGapOfTheMonotonicClock) {
  FreezeWatch w(milliseconds(50));
  (void)w.check();
  usleep(120000);  // a sleep stands for a freeze: CLOCK_MONOTONIC runs on either way
  EXPECT_GE(w.check(), milliseconds(100));
}

TEST(ParticipantLease, IsTheLeaseOfTheParticipantsProfile) {
  // A profiles file of this test's own, with a lease no shipped profile has.
  const std::string path =
      (std::filesystem::temp_directory_path() / ("cdhd_lease_" + std::to_string(getpid()) + ".xml"))
          .string();
  {
    std::ofstream f(path);
    f << R"(<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="cdhd.test.lease">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseDuration><sec>3</sec><nanosec>250000000</nanosec></leaseDuration>
          <leaseAnnouncement><sec>1</sec><nanosec>0</nanosec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
)";
  }
  common::ParticipantOptions o = loopback_options("lease");
  o.profiles_file = path;
  o.profile = "cdhd.test.lease";
  {
    common::Participant p(o);
    EXPECT_EQ(p.lease(), milliseconds(3250));
  }
  std::filesystem::remove(path);
}

TEST(ParticipantLease, TheShippedLeaseOutlastsTheFaultPlansFreezes) {
  // The fault plans freeze nodes for 5 s (deploy/system/faults_freeze.yaml): a freeze the
  // peers survive must not make a node re-join; a longer one than the lease must.
  common::Participant p(loopback_options("lease-shipped"));
  EXPECT_EQ(p.lease(), seconds(10));
  EXPECT_GT(FreezeWatch::threshold_for_lease(p.lease()), seconds(5));
  EXPECT_LT(FreezeWatch::threshold_for_lease(p.lease()), p.lease());
}

}  // namespace
}  // namespace cdhd::test
