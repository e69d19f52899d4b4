// The comparison criterion `paper-active-only` (signs of the 8 active entries of t0) against
// the physical one (all 18 entries): weaker, strictly so, and computed from the active entries
// only, checked against a null vector built here independently of the product's elimination.
#include <gtest/gtest.h>

#include <Eigen/SVD>
#include <numbers>
#include <random>

#include "cdhd/device/design.hpp"
#include "cdhd/device/model.hpp"
#include "cdhd/device/workspace_model.hpp"
#include "error_subject.hpp"

namespace dev = cdhd::device;
using dev::Vec7;
using dev::WorkspaceCriterion;

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;
constexpr auto kWhole = dev::WrenchDefinition::kWholeHand;

// docs/reference-designs.md.
const dev::DesignVector kTable1{-350, 320, -350, -320, 0,   -60, 320,
                                -320, 54,  69,   108,  145, 91,  148};
const dev::DesignVector kD16x10{-284.2, -204.8, -345.2, 259.4, 77.0,  -8.6,  20.2,
                                -54.0,  51.0,   58.2,   171.1, 199.9, 158.1, 198.7};

dev::Geometry make(const dev::DesignVector& p) {
  return dev::Geometry::make(dev::spec_from_parameters(p, "test"));
}

// Poses around the centre: x ±150, y ±120, z ±60 mm, θ ±30°, ρ 12°…50°.
std::vector<Vec7> random_poses(const dev::Geometry& g, int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Vec7> out;
  const Vec7 c = dev::centre_pose(g);
  for (int i = 0; i < n; ++i) {
    Vec7 p = c;
    p[0] += 150.0 * u(rng);
    p[1] += 120.0 * u(rng);
    p[2] += 60.0 * u(rng);
    for (int k = 3; k < 6; ++k) p[k] = 30.0 * kDeg * u(rng);
    p[6] = (31.0 + 19.0 * u(rng)) * kDeg;
    out.push_back(p);
  }
  return out;
}

// t0 from A^T by a full SVD (not the product's passive-cable elimination).
struct IndependentT0 {
  bool ok = false;
  dev::Vec18 t0 = dev::Vec18::Zero();
};
IndependentT0 independent_t0(const dev::Geometry& g, const Vec7& p) {
  IndependentT0 r;
  dev::IpkResult k;
  if (dev::ipk(g, p, k) != dev::Status::kOk) return r;
  dev::Mat18 a_so;
  dev::Mat17x18 at;
  dev::equilibrium_matrix(g, k, a_so);
  dev::wrench_matrix(g, k, a_so, kWhole, at);
  if (!at.allFinite()) return r;
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(at, Eigen::ComputeFullV);
  const auto& sv = svd.singularValues();
  if (!(sv[16] > 1e-9 * sv[0])) return r;  // rank-deficient: no unique null vector
  r.t0 = svd.matrixV().col(17);
  r.ok = true;
  return r;
}

// Strict common sign of entries [0, n), with a relative dead band so that poses on the
// boundary (an entry ≈ 0) are skipped rather than decided by rounding.
enum class Sign { kCommon, kMixed, kUndecided };
Sign common_sign(const dev::Vec18& t0, int n) {
  const auto e = t0.head(n);
  const double scale = e.cwiseAbs().maxCoeff();
  if (e.cwiseAbs().minCoeff() < 1e-7 * scale) return Sign::kUndecided;
  return (e.array() > 0).all() || (e.array() < 0).all() ? Sign::kCommon : Sign::kMixed;
}
}  // namespace

TEST(WorkspaceCriterion, Spellings) {
  EXPECT_STREQ(dev::to_string(WorkspaceCriterion::kPhysical), "physical");
  EXPECT_STREQ(dev::to_string(WorkspaceCriterion::kPaperActiveOnly), "paper-active-only");
  EXPECT_EQ(dev::workspace_criterion_from_string("physical"), WorkspaceCriterion::kPhysical);
  EXPECT_EQ(dev::workspace_criterion_from_string("paper-active-only"),
            WorkspaceCriterion::kPaperActiveOnly);
  EXPECT_EQ(cdhd::test_support::thrown_subject<dev::ConfigError>(
                [] { (void)dev::workspace_criterion_from_string("active-only"); }),
            "workspace criterion");
}

TEST(WorkspaceCriterion, PhysicalIsTheDefault) {
  const auto g = make(kD16x10);
  for (const Vec7& p : random_poses(g, 200, 7)) {
    EXPECT_EQ(dev::in_full_workspace(g, p, kWhole),
              dev::in_full_workspace(g, p, kWhole, WorkspaceCriterion::kPhysical));
    EXPECT_EQ(dev::pose_margin(g, p).margin,
              dev::pose_margin(g, p, kWhole, WorkspaceCriterion::kPhysical).margin);
  }
}

TEST(WorkspaceCriterion, ActiveOnlyAcceptsEveryPoseThePhysicalAcceptsAndMore) {
  for (const auto& params : {kD16x10, kTable1}) {
    const auto g = make(params);
    int physical = 0, active_only = 0, only_active = 0;
    for (const Vec7& p : random_poses(g, 3000, 11)) {
      const bool ph = dev::in_full_workspace(g, p, kWhole, WorkspaceCriterion::kPhysical);
      const bool ao = dev::in_full_workspace(g, p, kWhole, WorkspaceCriterion::kPaperActiveOnly);
      if (ph) {
        EXPECT_TRUE(ao) << p.transpose();
      }
      physical += ph;
      active_only += ao;
      only_active += ao && !ph;
    }
    // Both sets are sampled (the check is not vacuous) and the active-only one is larger.
    if (params == kD16x10) {
      EXPECT_GT(physical, 100);
    }
    EXPECT_GT(only_active, 100) << "physical " << physical << ", active-only " << active_only;
  }
}

TEST(WorkspaceCriterion, TableOneCentreIsInsideOnlyUnderTheActiveOnlyCriterion) {
  const auto g = make(kTable1);
  const Vec7 c = dev::centre_pose(g);
  EXPECT_FALSE(dev::in_full_workspace(g, c, kWhole, WorkspaceCriterion::kPhysical));
  EXPECT_TRUE(dev::in_full_workspace(g, c, kWhole, WorkspaceCriterion::kPaperActiveOnly));
}

TEST(WorkspaceCriterion, ComputedFromTheEightActiveEntriesOnly) {
  for (const auto& params : {kD16x10, kTable1}) {
    const auto g = make(params);
    int checked = 0, passive_mixed = 0;
    for (const Vec7& p : random_poses(g, 1500, 23)) {
      const IndependentT0 ref = independent_t0(g, p);
      if (!ref.ok) continue;
      const Sign active = common_sign(ref.t0, 8);
      const Sign all = common_sign(ref.t0, 18);
      if (active == Sign::kUndecided || all == Sign::kUndecided) continue;
      ++checked;
      EXPECT_EQ(dev::in_full_workspace(g, p, kWhole, WorkspaceCriterion::kPaperActiveOnly),
                active == Sign::kCommon)
          << p.transpose();
      EXPECT_EQ(dev::in_full_workspace(g, p, kWhole, WorkspaceCriterion::kPhysical),
                all == Sign::kCommon)
          << p.transpose();
      // Accepted with passive entries of the other sign: those cables would have to push.
      if (active == Sign::kCommon && all == Sign::kMixed) ++passive_mixed;

      // The margin is min/max over the 8 active entries (sign chosen so their sum is > 0),
      // and the weakest cable is an active one.
      dev::Vec8 a = ref.t0.head<8>();
      if (a.sum() < 0) a = -a;
      const auto m = dev::pose_margin(g, p, kWhole, WorkspaceCriterion::kPaperActiveOnly);
      ASSERT_EQ(m.status, dev::Status::kOk);
      EXPECT_NEAR(m.margin, std::max(a.minCoeff() / a.maxCoeff(), dev::kFailedMargin), 1e-7);
      EXPECT_GE(m.weakest_cable, 1);
      EXPECT_LE(m.weakest_cable, 8);
    }
    EXPECT_GT(checked, 1000);
    EXPECT_GT(passive_mixed, 50);
  }
}
