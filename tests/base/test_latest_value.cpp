#include <gtest/gtest.h>

#include <atomic>
#include <thread>

#include "cdhd/common/latest_value.hpp"

namespace {
struct Sample {
  std::uint64_t seq;
  std::uint64_t check;  // must always equal ~seq: a torn read would break it
};
}  // namespace

TEST(LatestValue, ReadsNothingUntilWrittenThenNewestOnce) {
  cdhd::common::LatestValue<Sample> lv;
  Sample s{};
  EXPECT_FALSE(lv.read(s));
  lv.write({1, ~1ull});
  lv.write({2, ~2ull});
  ASSERT_TRUE(lv.read(s));
  EXPECT_EQ(s.seq, 2u);
  EXPECT_FALSE(lv.read(s));
}

TEST(LatestValue, ConcurrentReaderNeverSeesTornOrOlderValues) {
  cdhd::common::LatestValue<Sample> lv;
  constexpr std::uint64_t kN = 2'000'000;
  std::atomic<bool> done{false};
  std::thread writer([&] {
    for (std::uint64_t i = 1; i <= kN; ++i) lv.write({i, ~i});
    done = true;
  });
  std::uint64_t last = 0, reads = 0;
  bool ok = true;
  Sample s{};
  while (!done || lv.fresh()) {
    if (lv.read(s)) {
      ++reads;
      ok = ok && s.check == ~s.seq && s.seq > last;
      last = s.seq;
    }
  }
  writer.join();
  EXPECT_TRUE(ok);
  EXPECT_EQ(last, kN);
  EXPECT_GT(reads, 0u);
}
