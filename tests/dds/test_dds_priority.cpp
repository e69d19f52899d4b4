// A node's whole DDS side at one real-time priority (RealtimeOptions::dds_priority): the
// Participant, a Writer with its publisher thread and a Reader created under a ScopedFifo.
// Read back from the kernel (sched_getscheduler per tid of /proc/self/task): every thread
// the creation started (Fast DDS's receive and event threads, the publisher thread) runs
// SCHED_FIFO at that priority; the creating thread gets its own scheduling back; a refusal
// (no CAP_SYS_NICE, RLIMIT_RTPRIO 0) leaves every thread at SCHED_OTHER with a clear report.
#include <gtest/gtest.h>
#include <linux/capability.h>
#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cdhd/common/realtime.hpp>
#include <cdhd/common/topics.hpp>
#include <cerrno>
#include <functional>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "dds_test_support.hpp"

namespace cdhd::test {
namespace {

namespace msg = common::msg;
namespace topics = common::topics;
using namespace std::chrono_literals;

constexpr int kDdsPriority = 17;

/// Runs `body` on a thread of its own (its scheduling and capabilities are the test's, not
/// the gtest main thread's) and waits for it.
void on_own_thread(const std::function<void()>& body) {
  std::thread t(body);
  t.join();
}

std::set<int> tids() {
  std::set<int> out;
  for (const common::ThreadScheduling& t : common::process_threads()) out.insert(t.tid);
  return out;
}

/// The threads of this process that are not in `before`, with their scheduling.
std::vector<common::ThreadScheduling> new_threads(const std::set<int>& before) {
  std::vector<common::ThreadScheduling> out;
  for (const common::ThreadScheduling& t : common::process_threads()) {
    if (before.count(t.tid) == 0) out.push_back(t);
  }
  return out;
}

std::string describe(const std::vector<common::ThreadScheduling>& threads) {
  std::ostringstream os;
  for (const auto& t : threads) {
    os << " tid " << t.tid << ": "
       << (t.policy == SCHED_FIFO    ? "SCHED_FIFO"
           : t.policy == SCHED_OTHER ? "SCHED_OTHER"
                                     : std::to_string(t.policy))
       << " " << t.priority << ";";
  }
  return os.str();
}

/// A participant with a writer (publisher thread) and a reader of the same topic, so that
/// the test also sees a sample go through the threads it checks.
struct DdsSide {
  explicit DdsSide(const std::string& name)
      : participant(loopback_options(name, /*udp_only=*/true)),
        writer(participant, name, topics::kMeasuredCp.writer_profile,
               [] {
                 common::WriterOptions o;
                 o.publisher_thread = true;
                 return o;
               }()),
        reader(participant, name, topics::kMeasuredCp.reader_profile) {}
  common::Participant participant;
  common::Writer<cdhd::PoseGrasp> writer;
  common::Reader<cdhd::PoseGrasp> reader;
};

/// Whether this process may use SCHED_FIFO at all (root / CAP_SYS_NICE / an rtprio limit).
bool fifo_permitted() {
  bool ok = false;
  on_own_thread([&] { ok = common::ScopedFifo(kDdsPriority).report().granted; });
  return ok;
}

TEST(DdsPriority, EveryThreadOfTheDdsSideRunsSchedFifoAtThePriority) {
  if (!fifo_permitted()) GTEST_SKIP() << "SCHED_FIFO not permitted here (not root, no rtprio)";
  const std::string name = topics::topic_name(unique_prefix(), topics::kMeasuredCp);
  on_own_thread([&] {
    ASSERT_EQ(common::thread_scheduling(common::current_tid()).policy, SCHED_OTHER);
    const std::set<int> before = tids();
    common::ScopedFifo scope(kDdsPriority);
    ASSERT_TRUE(scope.report().granted);
    // The scope's thread itself is SCHED_FIFO while it lasts.
    const common::ThreadScheduling self = common::thread_scheduling(common::current_tid());
    EXPECT_EQ(self.policy, SCHED_FIFO);
    EXPECT_EQ(self.priority, kDdsPriority);
    DdsSide side(name);
    const common::FifoReport report = scope.release();
    EXPECT_TRUE(report.granted);
    EXPECT_EQ(report.priority, kDdsPriority);
    EXPECT_EQ(common::describe_dds_scheduling(report), "DDS threads SCHED_FIFO 17");
    // Back to normal scheduling: the node's own thread (and the loop thread it starts next).
    EXPECT_EQ(common::thread_scheduling(common::current_tid()).policy, SCHED_OTHER);

    const std::vector<common::ThreadScheduling> created = new_threads(before);
    // At least Fast DDS's event thread, a receive thread and the writer's publisher thread.
    EXPECT_GE(created.size(), 3u) << describe(created);
    for (const auto& t : created) {
      EXPECT_EQ(t.policy, SCHED_FIFO) << describe(created);
      EXPECT_EQ(t.priority, kDdsPriority) << describe(created);
    }

    // The control: a participant created after the scope has normal-priority threads (the
    // check above can tell the two apart).
    const std::set<int> before_control = tids();
    DdsSide control(topics::topic_name(unique_prefix(), topics::kMeasuredCp));
    const std::vector<common::ThreadScheduling> normal = new_threads(before_control);
    EXPECT_GE(normal.size(), 3u) << describe(normal);
    for (const auto& t : normal) EXPECT_EQ(t.policy, SCHED_OTHER) << describe(normal);

    // And the SCHED_FIFO side works: a posted pose reaches the reader.
    ASSERT_TRUE(side.writer.wait_for_matched(1, 10s));
    ASSERT_TRUE(eventually(
        [&] {
          msg::PoseGrasp pose;
          pose.grasp = 0.25;
          (void)side.writer.post(pose);
          msg::PoseGrasp got;
          return side.reader.read(got) && got.grasp == 0.25;
        },
        10s));
  });
}

TEST(DdsPriority, ScopeRestoresAPreviousSchedFifoAndZeroChangesNothing) {
  if (!fifo_permitted()) GTEST_SKIP() << "SCHED_FIFO not permitted here (not root, no rtprio)";
  on_own_thread([] {
    {
      common::ScopedFifo none(0);  // dds_priority 0: nothing asked, nothing changed
      EXPECT_FALSE(none.report().granted);
      EXPECT_EQ(common::thread_scheduling(common::current_tid()).policy, SCHED_OTHER);
      EXPECT_EQ(common::describe_dds_scheduling(none.release()),
                "DDS threads: normal scheduling (dds_priority 0)");
    }
    // A process started SCHED_FIFO (cdhd-launch's fifo_priority) keeps its priority after.
    ASSERT_EQ(common::set_fifo_priority(5), 0);
    {
      common::ScopedFifo scope(kDdsPriority);
      EXPECT_EQ(common::thread_scheduling(common::current_tid()).priority, kDdsPriority);
    }  // the destructor restores, as release() does
    const common::ThreadScheduling after = common::thread_scheduling(common::current_tid());
    EXPECT_EQ(after.policy, SCHED_FIFO);
    EXPECT_EQ(after.priority, 5);
  });
}

/// Drops CAP_SYS_NICE from the calling thread's effective set (capabilities are per thread
/// in Linux; the raw syscall changes only this one, and the threads it creates inherit it).
bool drop_sys_nice_of_this_thread() {
  __user_cap_header_struct header{};
  header.version = _LINUX_CAPABILITY_VERSION_3;
  header.pid = 0;
  __user_cap_data_struct data[2]{};
  if (::syscall(SYS_capget, &header, data) != 0) return false;
  data[CAP_SYS_NICE / 32].effective &= ~(1u << (CAP_SYS_NICE % 32));
  return ::syscall(SYS_capset, &header, data) == 0;
}

TEST(DdsPriority, RefusalLeavesEveryThreadAtNormalSchedulingAndSaysSo) {
  // No CAP_SYS_NICE on the creating thread and RLIMIT_RTPRIO 0: what a node started by an
  // unprivileged user without an rtprio limit gets.
  rlimit old{};
  ASSERT_EQ(::getrlimit(RLIMIT_RTPRIO, &old), 0);
  rlimit none = old;
  none.rlim_cur = 0;
  ASSERT_EQ(::setrlimit(RLIMIT_RTPRIO, &none), 0);
  const std::string name = topics::topic_name(unique_prefix(), topics::kMeasuredCp);
  on_own_thread([&] {
    ASSERT_TRUE(drop_sys_nice_of_this_thread());
    const std::set<int> before = tids();
    common::ScopedFifo scope(kDdsPriority);
    DdsSide side(name);
    const common::FifoReport report = scope.release();
    EXPECT_FALSE(report.granted);
    EXPECT_EQ(report.priority, kDdsPriority);
    EXPECT_EQ(report.error, EPERM);
    EXPECT_EQ(common::describe_dds_scheduling(report),
              "DDS threads: SCHED_FIFO 17 not permitted (Operation not permitted): normal "
              "scheduling");
    EXPECT_EQ(common::thread_scheduling(common::current_tid()).policy, SCHED_OTHER);
    const std::vector<common::ThreadScheduling> created = new_threads(before);
    EXPECT_GE(created.size(), 3u) << describe(created);
    for (const auto& t : created) EXPECT_EQ(t.policy, SCHED_OTHER) << describe(created);
    // Not fatal: the side still delivers.
    ASSERT_TRUE(side.writer.wait_for_matched(1, 10s));
    ASSERT_TRUE(eventually(
        [&] {
          msg::PoseGrasp pose;
          pose.grasp = 0.5;
          (void)side.writer.post(pose);
          msg::PoseGrasp got;
          return side.reader.read(got) && got.grasp == 0.5;
        },
        10s));
  });
  EXPECT_EQ(::setrlimit(RLIMIT_RTPRIO, &old), 0);
}

}  // namespace
}  // namespace cdhd::test
