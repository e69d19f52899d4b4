// The monitor's display-rate decimation: each window keeps its extremes (a one-sample spike
// survives), windows partition the samples, and the sliding percentiles are nearest-rank.
#include <gtest/gtest.h>

#include <algorithm>
#include <cdhd/remote/monitor_decimator.hpp>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <vector>

namespace cdhd::test {
namespace {

using remote::Decimator;
using remote::Extremes;
using remote::WindowPercentiles;

// 1 kHz samples of a slow sine with one spike, decimated to ~30 Hz windows of 33 samples.
TEST(MonitorDecimator, EveryWindowBracketsItsSamplesAndTheSpikeSurvives) {
  constexpr int kSamples = 1000;
  constexpr int kWindow = 33;
  constexpr int kSpikeAt = 517;  // not at a window edge
  constexpr double kSpike = 7.5;
  std::vector<double> x(kSamples);
  for (int i = 0; i < kSamples; ++i) x[i] = std::sin(2.0 * M_PI * 0.7 * i / 1000.0);
  x[kSpikeAt] = kSpike;

  Decimator d(1);
  std::vector<Extremes> windows;
  std::vector<std::vector<double>> seen;
  std::vector<double> current;
  for (int i = 0; i < kSamples; ++i) {
    d.add(0, x[i]);
    current.push_back(x[i]);
    if ((i + 1) % kWindow == 0 || i + 1 == kSamples) {
      windows.push_back(d.take()[0]);
      seen.push_back(current);
      current.clear();
    }
  }
  ASSERT_EQ(windows.size(), seen.size());
  std::uint64_t total = 0;
  int spike_windows = 0;
  for (std::size_t w = 0; w < windows.size(); ++w) {
    const Extremes& e = windows[w];
    ASSERT_EQ(e.count, seen[w].size());
    total += e.count;
    for (double v : seen[w]) {
      EXPECT_LE(e.min, v);
      EXPECT_GE(e.max, v);
    }
    // The extremes are samples of the window, not bounds from elsewhere.
    EXPECT_NE(std::find(seen[w].begin(), seen[w].end(), e.min), seen[w].end());
    EXPECT_NE(std::find(seen[w].begin(), seen[w].end(), e.max), seen[w].end());
    EXPECT_EQ(e.last, seen[w].back());
    if (e.max == kSpike) ++spike_windows;
  }
  EXPECT_EQ(total, static_cast<std::uint64_t>(kSamples));
  EXPECT_EQ(spike_windows, 1);  // the spike shows in its window, though it is not its last
  EXPECT_NE(windows[kSpikeAt / kWindow].last, kSpike);
  EXPECT_EQ(d.windows(), windows.size());
}

TEST(MonitorDecimator, TakeStartsAnEmptyWindow) {
  Decimator d(2);
  const double a[] = {1.0, -1.0};
  d.add(a);
  const std::vector<Extremes> first = d.take();
  EXPECT_EQ(first[0].count, 1u);
  EXPECT_EQ(first[1].min, -1.0);
  const std::vector<Extremes> second = d.take();
  EXPECT_TRUE(second[0].empty());
  EXPECT_TRUE(std::isnan(second[0].min));
  EXPECT_TRUE(std::isnan(second[1].last));
}

TEST(MonitorDecimator, NonFiniteSamplesAreCountedNotFolded) {
  Extremes e;
  e.add(2.0);
  e.add(std::numeric_limits<double>::quiet_NaN());
  e.add(std::numeric_limits<double>::infinity());
  e.add(-3.0);
  EXPECT_EQ(e.count, 2u);
  EXPECT_EQ(e.rejected, 2u);
  EXPECT_EQ(e.min, -3.0);
  EXPECT_EQ(e.max, 2.0);
  EXPECT_EQ(e.last, -3.0);
}

TEST(MonitorDecimator, ChannelsOutOfRangeAreCounted) {
  Decimator d(3);
  d.add(3, 1.0);
  const double four[] = {1.0, 2.0, 3.0, 4.0};
  d.add(four);
  EXPECT_EQ(d.out_of_range(), 2u);
  const std::vector<Extremes> w = d.take();
  ASSERT_EQ(w.size(), 3u);
  EXPECT_EQ(w[2].max, 3.0);
  EXPECT_THROW(Decimator(0), std::invalid_argument);
}

// Merging two consecutive windows is the window that saw both sequences.
TEST(MonitorDecimator, MergeEqualsTheWindowOfBothSequences) {
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0.0, 3.0);
  for (int trial = 0; trial < 50; ++trial) {
    Extremes a, b, both;
    const int na = trial % 5, nb = (trial / 5) % 7;
    for (int i = 0; i < na; ++i) {
      const double v = n(rng);
      a.add(v);
      both.add(v);
    }
    for (int i = 0; i < nb; ++i) {
      const double v = n(rng);
      b.add(v);
      both.add(v);
    }
    const Extremes m = Extremes::merge(a, b);
    EXPECT_EQ(m.count, both.count);
    if (both.count == 0) {
      EXPECT_TRUE(m.empty());
      continue;
    }
    EXPECT_EQ(m.min, both.min);
    EXPECT_EQ(m.max, both.max);
    EXPECT_EQ(m.last, both.last);
  }
}

TEST(MonitorPercentiles, NearestRankOverTheWindow) {
  WindowPercentiles p(1000000000);  // 1 s
  std::vector<int> values(100);
  std::iota(values.begin(), values.end(), 1);
  std::shuffle(values.begin(), values.end(), std::mt19937(3));
  for (int i = 0; i < 100; ++i) p.add(i * 1000000LL, values[i]);  // 0..99 ms
  const std::int64_t now = 100000000;
  const double qs[] = {0.0, 0.5, 0.99, 1.0};
  const std::vector<double> r = p.percentiles(now, qs);
  EXPECT_EQ(r[0], 1.0);
  EXPECT_EQ(r[1], 50.0);  // ceil(0.5 * 100) = 50th smallest
  EXPECT_EQ(r[2], 99.0);
  EXPECT_EQ(r[3], 100.0);
  // A single sample is every percentile.
  WindowPercentiles one(1000);
  one.add(5, 42.0);
  EXPECT_EQ(one.percentile(5, 0.5), 42.0);
  EXPECT_EQ(one.percentile(5, 0.99), 42.0);
}

TEST(MonitorPercentiles, OldSamplesLeaveTheWindow) {
  WindowPercentiles p(1000);
  p.add(0, 1000.0);  // an outlier, 1000 ns before the others
  for (int t = 1; t <= 10; ++t) p.add(t, 1.0);
  EXPECT_EQ(p.percentile(999, 1.0), 1000.0);  // still inside (t > now - window)
  EXPECT_EQ(p.percentile(1000, 1.0), 1.0);    // expired exactly at the window's length
  EXPECT_EQ(p.size(), 10u);
  EXPECT_TRUE(std::isnan(p.percentile(5000, 0.5)));
  EXPECT_EQ(p.size(), 0u);
  p.add(6000, std::numeric_limits<double>::quiet_NaN());
  EXPECT_EQ(p.size(), 0u);
}

TEST(MonitorPercentiles, BoundedNumberOfSamples) {
  WindowPercentiles p(1000000000, 10);
  for (int i = 0; i < 100; ++i) p.add(i, i);
  EXPECT_EQ(p.size(), 10u);
  EXPECT_EQ(p.percentile(100, 0.0), 90.0);  // the ten newest
  EXPECT_THROW(WindowPercentiles(0), std::invalid_argument);
  EXPECT_THROW(WindowPercentiles(1, 0), std::invalid_argument);
}

}  // namespace
}  // namespace cdhd::test
