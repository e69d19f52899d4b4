// The control-cycle mathematics never touches the heap once configured.
#include <gtest/gtest.h>

#include "alloc_trap.hpp"
#include "model_fixtures.hpp"

using namespace cdhd::device;
using namespace cdhd::device::testing;

TEST(RealTime, FullCycleNeverAllocates) {
  const Geometry g = load("default.yaml");
  PoseSampler sample(g, 11, 20.0, 5 * kDeg);
  std::vector<Vec7> poses;
  std::vector<Vec8> lengths;
  for (int n = 0; n < 500; ++n) {
    poses.push_back(sample());
    IpkResult k;
    ASSERT_EQ(ipk(g, poses.back(), k), Status::kOk);
    lengths.push_back(k.q);
  }
  StaticsData d;
  DpkResult r;
  Tensions t;
  Mat8x7 a_p;
  Vec7 f;
  f << 3.0, -2.0, 1.0, 100.0, -50.0, 20.0, 30.0;
  int ok = 0;
  cdhd::test::AllocationTrap trap;
  for (std::size_t n = 0; n < poses.size(); ++n) {
    const Vec7 prev = n ? poses[n - 1] : centre_pose(g);
    const Status sd = n % 50 ? dpk(g, lengths[n], prev, DpkOptions{}, r)
                             : dpk_cold(g, lengths[n], DpkOptions{}, r);
    const Status ss = statics(g, r.p, WrenchDefinition::kWholeHand, d);
    const Status sv = velocity_map(d.at, a_p);
    const Status st = distribute(d.at, d.ns, f, g.t_min(), g.t_max(), t);
    ok += sd == Status::kOk && ss == Status::kOk && sv == Status::kOk && st == Status::kOk;
  }
  EXPECT_EQ(trap.count(), 0u);
  EXPECT_GT(ok, 400);
}
