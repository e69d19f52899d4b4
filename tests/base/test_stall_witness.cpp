// The stall witness sees a stall of its process from outside: a child running it is frozen
// with SIGSTOP, and every witness thread (one per CPU) must report one gap that spans the
// freeze.

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <thread>
#include <vector>

#include "cdhd/common/clock.hpp"
#include "cdhd/common/stall_witness.hpp"

namespace {

using cdhd::common::monotonic_ns;
using cdhd::common::StallWitness;

TEST(StallWitness, EveryThreadSeesAFreezeOfItsProcess) {
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    close(fds[0]);
    StallWitness w;
    std::this_thread::sleep_for(std::chrono::milliseconds(1500));
    w.stop();
    const int threads = w.threads();
    const std::vector<StallWitness::Gap> gaps = w.gaps();
    bool ok = write(fds[1], &threads, sizeof threads) == sizeof threads;
    for (const StallWitness::Gap& g : gaps) ok = ok && write(fds[1], &g, sizeof g) == sizeof g;
    _exit(ok ? 0 : 1);
  }
  close(fds[1]);
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  ASSERT_EQ(kill(child, SIGSTOP), 0);
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, WUNTRACED), child);
  ASSERT_TRUE(WIFSTOPPED(status));
  const std::int64_t stopped = monotonic_ns();
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  const std::int64_t resumed = monotonic_ns();
  ASSERT_EQ(kill(child, SIGCONT), 0);

  int threads = 0;
  ASSERT_EQ(read(fds[0], &threads, sizeof threads), static_cast<ssize_t>(sizeof threads));
  std::vector<StallWitness::Gap> gaps;
  StallWitness::Gap g{};
  while (read(fds[0], &g, sizeof g) == static_cast<ssize_t>(sizeof g)) gaps.push_back(g);
  close(fds[0]);
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);

  EXPECT_GE(threads, 1);
  int spanning = 0;
  for (const StallWitness::Gap& gap : gaps) {
    EXPECT_LT(gap.from_ns, gap.to_ns);
    EXPECT_GT(gap.to_ns - gap.from_ns, 20'000'000);  // only gaps beyond the threshold
    if (gap.from_ns <= stopped && gap.to_ns >= resumed) ++spanning;
  }
  EXPECT_EQ(spanning, threads) << gaps.size() << " gap(s) in all";
}

TEST(StallWitness, StopsAndKeepsNoGapOnAnUnfrozenRun) {
  StallWitness::Options o;
  o.threshold_ns = 2'000'000'000;  // only a 2 s stall would count: none in this test
  StallWitness w(o);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  w.stop();
  w.stop();  // idempotent
  EXPECT_TRUE(w.gaps().empty());
  EXPECT_EQ(w.dropped(), 0u);
}

}  // namespace
