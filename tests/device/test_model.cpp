// The checks of docs/model.md §8 on thousands of seeded random poses for both shipped designs.
// Every expectation comes from an independent computation (finite differences, body-by-body
// sums from the cable topology, invariants), never from the solver's own output.
#include <gtest/gtest.h>

#include "cdhd/device/paper_reference.hpp"
#include "model_fixtures.hpp"

using namespace cdhd::device;
using namespace cdhd::device::testing;

namespace {

constexpr int kPoses = 2000;

class Model : public ::testing::TestWithParam<std::string> {
 protected:
  Geometry g = load(GetParam());
};

// q at pose (x, R, ρ) through the public IPK.
Vec8 q_at(const Geometry& g, const Vec3& x, const Mat3& R, double rho) {
  Vec7 p;
  p << x, vector_from_rotation(R), rho;
  IpkResult k;
  EXPECT_EQ(ipk(g, p, k), Status::kOk);
  return k.q;
}

// Central-difference Jacobian dq/dp with the angular part as a world rotation increment.
Eigen::Matrix<double, 8, 7> fd_jacobian(const Geometry& g, const Vec7& p) {
  const Vec3 x = p.head<3>();
  const Mat3 R = rotation_from_vector(p.segment<3>(3));
  Eigen::Matrix<double, 8, 7> j;
  for (int k = 0; k < 7; ++k) {
    const double e = k < 3 ? 1e-4 : 1e-6;
    Vec3 dx = Vec3::Zero(), dw = Vec3::Zero();
    double dr = 0;
    if (k < 3)
      dx[k] = e;
    else if (k < 6)
      dw[k - 3] = e;
    else
      dr = e;
    const Vec8 qp = q_at(g, x + dx, rotation_from_vector(dw) * R, p[6] + dr);
    const Vec8 qm = q_at(g, x - dx, rotation_from_vector(-dw) * R, p[6] - dr);
    j.col(k) = (qp - qm) / (2 * e);
  }
  return j;
}

bool same_strict_sign(const Vec18& v) {
  return (v.array() > 0).all() || (v.array() < 0).all();
}

Vec7 random_wrench(std::mt19937& rng, double force, double moment, double grasp) {
  std::normal_distribution<double> n(0.0, 1.0);
  Vec7 f;
  for (int i = 0; i < 3; ++i) f[i] = force * n(rng);
  for (int i = 3; i < 6; ++i) f[i] = moment * n(rng);
  f[6] = grasp * n(rng);
  return f;
}

}  // namespace

TEST_P(Model, IpkClosesThePlatformWithThePassiveLengths) {
  PoseSampler sample(g, 1);
  for (int n = 0; n < kPoses; ++n) {
    const Vec7 p = sample();
    IpkResult k;
    ASSERT_EQ(ipk(g, p, k), Status::kOk);
    const Vec18 L = lengths_of(g, k.world);
    for (int i = 0; i < 10; ++i) ASSERT_NEAR(L[8 + i], g.passive_lengths()[i], 1e-9) << i + 9;
    for (int j = 0; j < 8; ++j) ASSERT_NEAR(L[j], k.q[j], 1e-9);
    // Handle centre, axis and finger radius.
    const Vec3 axis = (k.world.col(0) - k.world.col(1)).normalized();
    EXPECT_TRUE((0.5 * (k.world.col(0) + k.world.col(1))).isApprox(p.head<3>(), 1e-12));
    EXPECT_NEAR((k.world.col(0) - k.world.col(1)).norm(), 2 * g.h(), 1e-9);
    for (int f : {2, 3}) {
      const Vec3 r = k.world.col(f) - p.head<3>();
      EXPECT_NEAR((r - r.dot(axis) * axis).norm(), g.m(), 1e-9);
    }
    // Grasp half-angle between the fingers about the axis.
    const Vec3 r3 = k.R.transpose() * (k.world.col(2) - p.head<3>());
    const Vec3 r4 = k.R.transpose() * (k.world.col(3) - p.head<3>());
    EXPECT_NEAR(0.5 * std::acos(r3.head<2>().normalized().dot(r4.head<2>().normalized())), p[6],
                1e-9);
  }
}

TEST_P(Model, EquilibriumColumnsAreMinusLengthGradients) {
  PoseSampler sample(g, 2);
  const double e = 1e-5;
  for (int n = 0; n < kPoses / 4; ++n) {
    const Vec7 p = sample();
    IpkResult k;
    ASSERT_EQ(ipk(g, p, k), Status::kOk);
    Mat18 a;
    equilibrium_matrix(g, k, a);
    const Vec3 x = p.head<3>();
    Mat18 fd;
    for (int d = 0; d < 3; ++d) {
      // Handle translation and rotation about the centre move C1 and C2 together.
      Mat3x6 cp = k.world, cm = k.world;
      for (int b : {0, 1}) {
        cp(d, b) += e;
        cm(d, b) -= e;
      }
      fd.row(d) = -(lengths_of(g, cp) - lengths_of(g, cm)).transpose() / (2 * e);
      const Vec3 w = Vec3::Unit(d) * e;
      for (int b : {0, 1}) {
        cp.col(b) = x + rotation_from_vector(w) * (k.world.col(b) - x);
        cm.col(b) = x + rotation_from_vector(-w) * (k.world.col(b) - x);
      }
      cp.col(2 + 0) = k.world.col(2);  // only the handle turns
      fd.row(3 + d) = -(lengths_of(g, cp) - lengths_of(g, cm)).transpose() / (2 * e);
      for (int b = 2; b < 6; ++b) {
        Mat3x6 bp = k.world, bm = k.world;
        bp(d, b) += e;
        bm(d, b) -= e;
        fd.row(6 + 3 * (b - 2) + d) =
            -(lengths_of(g, bp) - lengths_of(g, bm)).transpose() / (2 * e);
      }
    }
    ASSERT_LT((a - fd).cwiseAbs().maxCoeff(), 1e-6) << "pose " << p.transpose();
  }
}

TEST_P(Model, NullVectorIsUnitAndAnnihilatesAtWithASignInvariantTest) {
  PoseSampler sample(g, 3);
  int inside = 0;
  for (int n = 0; n < kPoses; ++n) {
    StaticsData d;
    const Status s = statics(g, sample(), WrenchDefinition::kWholeHand, d);
    ASSERT_EQ(s, Status::kOk);
    const Vec18& t0 = d.ns.t0;
    EXPECT_NEAR(t0.norm(), 1.0, 1e-12);
    EXPECT_LT((d.at * t0).norm(), 1e-12 * d.at.norm());
    EXPECT_GE(t0.sum(), 0.0);
    EXPECT_EQ(d.ns.inside, same_strict_sign(t0));
    EXPECT_EQ(same_strict_sign(t0), same_strict_sign(-t0));
    EXPECT_NEAR(d.ns.margin, t0.minCoeff() / t0.maxCoeff(), 1e-15);
    // Both wrench definitions have the same null space.
    Mat17x18 paper;
    wrench_matrix(g, d.kin, d.a_so, WrenchDefinition::kPaper, paper);
    EXPECT_LT((paper * t0).norm(), 1e-12 * paper.norm());
    inside += d.ns.inside;
  }
  if (GetParam() == "default.yaml") {
    EXPECT_GT(inside, kPoses / 5);
  }
}

TEST_P(Model, PowerWholeHandVelocityMapIsTheExactJacobian) {
  PoseSampler sample(g, 4);
  double paper_worst = 0.0;
  for (int n = 0; n < kPoses / 4; ++n) {
    const Vec7 p = sample();
    StaticsData d;
    ASSERT_EQ(statics(g, p, WrenchDefinition::kWholeHand, d), Status::kOk);
    Mat8x7 a_p;
    ASSERT_EQ(velocity_map(d.at, a_p), Status::kOk);
    const Eigen::Matrix<double, 8, 7> j = fd_jacobian(g, p);
    const double scale = std::max(1.0, j.cwiseAbs().maxCoeff());
    ASSERT_LT((j + a_p).cwiseAbs().maxCoeff(), 1e-6 * scale) << "pose " << p.transpose();
    // A small pose change: δq ≈ -A_p δp to second order.
    Mat17x18 paper;
    wrench_matrix(g, d.kin, d.a_so, WrenchDefinition::kPaper, paper);
    Mat8x7 a_p_paper;
    ASSERT_EQ(velocity_map(paper, a_p_paper), Status::kOk);
    paper_worst = std::max(paper_worst, (j + a_p_paper).cwiseAbs().maxCoeff() / scale);
  }
  // The paper's wrench is not dual to the velocity (docs/model.md §3): its A_p is only approximate.
  EXPECT_GT(paper_worst, 1e-3);
}

TEST_P(Model, TensionsBalanceEveryBodyStayInBoundsAndScaleTheWrench) {
  PoseSampler sample(g, 5);
  std::mt19937 rng(55);
  int tested = 0, scaled = 0;
  for (int n = 0; n < kPoses; ++n) {
    const Vec7 p = sample();
    StaticsData d;
    ASSERT_EQ(statics(g, p, WrenchDefinition::kWholeHand, d), Status::kOk);
    if (!d.ns.inside) continue;
    const Vec7 f = random_wrench(rng, n % 2 ? 3.0 : 30.0, n % 2 ? 100.0 : 2000.0, 200.0);
    Tensions t;
    const Status s = distribute(d.at, d.ns, f, g.t_min(), g.t_max(), t);
    if (s == Status::kPretensionInfeasible) continue;
    ASSERT_EQ(s, Status::kOk);
    ++tested;
    scaled += t.scale < 1.0;
    ASSERT_GE(t.scale, 0.0);
    ASSERT_LE(t.scale, 1.0);
    EXPECT_GE(t.t.minCoeff(), g.t_min());
    EXPECT_LE(t.t.maxCoeff(), g.t_max());
    EXPECT_NEAR(t.t.minCoeff(), g.t_min(), 1e-9);  // one cable exactly at t_min
    if (t.scale < 1.0) {
      EXPECT_NEAR(t.t.maxCoeff(), g.t_max(), 1e-6);  // scale limited by t_max
    }

    // Body by body, from the topology: C5 and C6 free, fingers only tangential, and the
    // whole-hand wrench is the scaled command.
    std::array<Vec3, 6> force;
    force.fill(Vec3::Zero());
    for (int i = 0; i < 18; ++i) {
      const auto [a, b] = kTopology[i];
      const Vec3 other = b < 0 ? g.anchor(-1 - b) : Vec3(d.kin.world.col(b));
      const Vec3 u = (other - d.kin.world.col(a)).normalized() * t.t[i];
      force[a] += u;
      if (b >= 0) force[b] -= u;
    }
    const double tol = 1e-9 * g.t_max();
    EXPECT_LT(force[4].norm(), tol);
    EXPECT_LT(force[5].norm(), tol);
    const Vec3 x = p.head<3>(), axis = d.kin.R.col(2);
    Vec3 F = Vec3::Zero(), M = Vec3::Zero();
    double grasp = 0;
    for (int b = 0; b < 4; ++b) {
      F += force[b];
      M += (d.kin.world.col(b) - x).cross(force[b]);
    }
    for (int b : {2, 3}) {
      const Vec3 r = d.kin.world.col(b) - x;
      const Vec3 radial = (r - r.dot(axis) * axis).normalized();
      EXPECT_LT(std::abs(force[b].dot(axis)), tol);
      EXPECT_LT(std::abs(force[b].dot(radial)), tol);
      // Grasp power: τρ ρ̇ = Σ f_finger · d(finger)/dρ, with d/dρ = ± axis × radial * m.
      grasp += force[b].dot(axis.cross(radial)) * g.m() * (b == 2 ? -1.0 : 1.0);
    }
    EXPECT_LT((F - t.scale * f.head<3>()).norm(), 1e-7 * (1 + f.head<3>().norm()));
    EXPECT_LT((M - t.scale * f.segment<3>(3)).norm(), 1e-7 * (1 + f.segment<3>(3).norm()));
    EXPECT_NEAR(grasp, t.scale * f[6], 1e-7 * (1 + std::abs(f[6])));
  }
  EXPECT_GT(tested, GetParam() == "default.yaml" ? kPoses / 5 : 0);
  if (GetParam() == "default.yaml") {
    EXPECT_GT(scaled, 0);
  }
}

TEST_P(Model, ExactDistributionAgreesWithThePapersRule) {
  PoseSampler sample(g, 6);
  std::mt19937 rng(66);
  int unscaled = 0, scaled = 0;
  for (int n = 0; n < kPoses / 4; ++n) {
    StaticsData d;
    ASSERT_EQ(statics(g, sample(), WrenchDefinition::kWholeHand, d), Status::kOk);
    if (!d.ns.inside) continue;
    const Vec7 f = random_wrench(rng, n % 2 ? 2.0 : 40.0, n % 2 ? 50.0 : 3000.0, 100.0);
    Tensions t;
    if (distribute(d.at, d.ns, f, g.t_min(), g.t_max(), t) != Status::kOk) continue;
    const paper::Tensions ref =
        paper::distribute(Eigen::MatrixXd(d.at), Eigen::VectorXd(f), g.t_min(), g.t_max());
    ASSERT_TRUE(ref.feasible);
    EXPECT_LT((ref.t0 - d.ns.t0).norm(), 1e-9);
    if (ref.scale == 1.0) {
      ++unscaled;
      EXPECT_DOUBLE_EQ(t.scale, 1.0);
      EXPECT_LT((ref.t - t.t).cwiseAbs().maxCoeff(), 1e-9 * g.t_max());
    } else {
      ++scaled;
      EXPECT_NEAR(t.scale, ref.scale, 1e-7);
      EXPECT_LT((ref.t - t.t).cwiseAbs().maxCoeff(), 1e-4 * g.t_max());
    }
  }
  if (GetParam() == "default.yaml") {
    EXPECT_GT(unscaled, 10);
    EXPECT_GT(scaled, 10);
  }
}

TEST_P(Model, DirectKinematicsRoundTripWarmAndCold) {
  PoseSampler sample(g, 7);
  std::mt19937 rng(77);
  std::normal_distribution<double> noise(0.0, 1.0);
  DpkOptions opt;
  int worst_warm_iterations = 0;
  for (int n = 0; n < kPoses; ++n) {
    const Vec7 p = sample();
    IpkResult k;
    ASSERT_EQ(ipk(g, p, k), Status::kOk);
    // Warm: the previous pose one 1 kHz cycle earlier (hand speed ~0.3 m/s, 3 rad/s).
    Vec7 prev = p;
    for (int i = 0; i < 3; ++i) prev[i] += 0.3 * noise(rng);
    for (int i = 3; i < 7; ++i) prev[i] += 3e-3 * noise(rng);
    DpkResult r;
    ASSERT_EQ(dpk(g, k.q, prev, opt, r), Status::kOk) << p.transpose();
    EXPECT_TRUE(r.converged);
    EXPECT_LT((r.p.head<3>() - p.head<3>()).norm(), 1e-6);
    EXPECT_LT(
        (rotation_from_vector(r.p.segment<3>(3)) - rotation_from_vector(p.segment<3>(3))).norm(),
        1e-8);
    EXPECT_NEAR(r.p[6], p[6], 1e-8);
    EXPECT_LT(r.residual, 1e-6);
    worst_warm_iterations = std::max(worst_warm_iterations, r.iterations);
    if (n % 8 == 0) {
      DpkResult c;
      ASSERT_EQ(dpk_cold(g, k.q, opt, c), Status::kOk) << p.transpose();
      EXPECT_LT((c.p.head<3>() - p.head<3>()).norm(), 1e-6) << p.transpose();
      EXPECT_NEAR(c.p[6], p[6], 1e-8);
    }
  }
  EXPECT_LE(worst_warm_iterations, 4);
}

TEST_P(Model, DirectKinematicsReturnsTheLeastSquaresPoseForInconsistentLengths) {
  PoseSampler sample(g, 8);
  std::mt19937 rng(88);
  std::normal_distribution<double> noise(0.0, 0.01);  // 10 µm calibration error per cable
  for (int n = 0; n < 200; ++n) {
    const Vec7 p = sample();
    IpkResult k;
    ASSERT_EQ(ipk(g, p, k), Status::kOk);
    Vec8 q = k.q;
    for (int j = 0; j < 8; ++j) q[j] += noise(rng);
    DpkResult r;
    ASSERT_EQ(dpk(g, q, p, DpkOptions{}, r), Status::kOk);
    // Least squares: the residual is orthogonal to the Jacobian's range.
    StaticsData d;
    ASSERT_EQ(statics(g, r.p, WrenchDefinition::kWholeHand, d), Status::kOk);
    Mat8x7 a_p;
    ASSERT_EQ(velocity_map(d.at, a_p), Status::kOk);
    const Vec8 res = q - d.kin.q;
    EXPECT_NEAR(res.norm(), r.residual, 1e-9);
    EXPECT_LT((a_p.transpose() * res).norm(), 1e-6 * a_p.norm() * res.norm() + 1e-9);
    EXPECT_GT(r.residual, 0.0);
  }
}

TEST_P(Model, MirroredPoseGivesMirroredLengthsAndTensions) {
  constexpr std::array<int, 18> kMirror{1, 0,  3,  2,  5,  4,  6,  7,  9,
                                        8, 11, 10, 12, 14, 13, 15, 17, 16};
  PoseSampler sample(g, 9);
  std::mt19937 rng(99);
  int compared = 0;
  for (int n = 0; n < kPoses; ++n) {
    const Vec7 p = sample();
    Vec7 pm = p;
    pm[0] = -p[0];
    pm[4] = -p[4];
    pm[5] = -p[5];
    StaticsData a, b;
    ASSERT_EQ(statics(g, p, WrenchDefinition::kWholeHand, a), Status::kOk);
    ASSERT_EQ(statics(g, pm, WrenchDefinition::kWholeHand, b), Status::kOk);
    for (int j = 0; j < 8; ++j) ASSERT_NEAR(b.kin.q[j], a.kin.q[kMirror[j]], 1e-9);
    for (int i = 0; i < 18; ++i) ASSERT_NEAR(b.ns.t0[i], a.ns.t0[kMirror[i]], 1e-9);
    if (!a.ns.inside) continue;
    const Vec7 f = random_wrench(rng, 5.0, 200.0, 50.0);
    Vec7 fm = f;
    fm[0] = -f[0];
    fm[4] = -f[4];
    fm[5] = -f[5];
    Tensions ta, tb;
    if (distribute(a.at, a.ns, f, g.t_min(), g.t_max(), ta) != Status::kOk) continue;
    ASSERT_EQ(distribute(b.at, b.ns, fm, g.t_min(), g.t_max(), tb), Status::kOk);
    EXPECT_NEAR(ta.scale, tb.scale, 1e-9);
    for (int i = 0; i < 18; ++i) EXPECT_NEAR(tb.t[i], ta.t[kMirror[i]], 1e-7);
    ++compared;
  }
  if (GetParam() == "default.yaml") {
    EXPECT_GT(compared, kPoses / 4);
  }
}

TEST_P(Model, BadInputIsReportedNotPropagated) {
  const Vec7 c = centre_pose(g);
  IpkResult k;
  Vec7 bad = c;
  bad[2] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(ipk(g, bad, k), Status::kNonFinite);
  bad = c;
  bad[6] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(ipk(g, bad, k), Status::kNonFinite);
  // A grasp the passive cables cannot close around.
  bad = c;
  bad[6] = 89 * kDeg;
  EXPECT_EQ(ipk(g, bad, k), Status::kNoClosure);
  StaticsData d;
  ASSERT_EQ(statics(g, c, WrenchDefinition::kWholeHand, d), Status::kOk);
  Tensions t;
  Vec7 f = Vec7::Zero();
  f[1] = std::numeric_limits<double>::quiet_NaN();
  if (d.ns.inside) {
    EXPECT_EQ(distribute(d.at, d.ns, f, g.t_min(), g.t_max(), t), Status::kNonFinite);
  } else {
    EXPECT_EQ(distribute(d.at, d.ns, Vec7::Zero(), g.t_min(), g.t_max(), t),
              Status::kOutsideWorkspace);
  }
  Vec8 q = Vec8::Constant(300.0);
  q[3] = std::numeric_limits<double>::quiet_NaN();
  DpkResult r;
  EXPECT_EQ(dpk(g, q, c, DpkOptions{}, r), Status::kNonFinite);
  EXPECT_FALSE(r.converged);
  // Lengths no pose can produce: the solver says so rather than claiming convergence.
  const Vec8 impossible = Vec8::Constant(1.0);
  EXPECT_NE(dpk_cold(g, impossible, DpkOptions{}, r), Status::kOk);
}

TEST(Model, CentreMarginsMatchTheIndependentReferenceDesigns) {
  // docs/reference-designs.md, computed by a separate implementation of docs/model.md.
  const auto margin = [](const Geometry& g, double a_deg, bool roll_only) {
    double worst = 1e9;
    for (int c = 0; c < 16; ++c) {
      Vec7 p = centre_pose(g);
      const double a = a_deg * kDeg;
      if (!roll_only) {
        p[3] = c & 1 ? a : -a;
        p[4] = c & 2 ? a : -a;
      }
      p[5] = c & 4 ? a : -a;
      p[6] = (c & 8 ? 35 : 20) * kDeg;
      StaticsData d;
      EXPECT_EQ(statics(g, p, WrenchDefinition::kWholeHand, d), Status::kOk);
      worst = std::min(worst, d.ns.margin);
    }
    return worst;
  };
  const Geometry t1 = load("table1.yaml");
  EXPECT_NEAR(margin(t1, 0, false), -0.158, 1e-3);
  EXPECT_NEAR(margin(t1, 5, false), -0.326, 1e-3);
  EXPECT_NEAR(margin(t1, 15, false), -0.625, 1e-3);
  EXPECT_NEAR(margin(t1, 15, true), -0.302, 1e-3);
  const std::array<double, 14> d16{-284.2, -204.8, -345.2, 259.4, 77.0,  -8.6,  20.2,
                                   -54.0,  51.0,   58.2,   171.1, 199.9, 158.1, 198.7};
  const Geometry d = Geometry::make(spec_from_parameters(d16, "d16x10"));
  EXPECT_NEAR(2 * d.h(), 373.2, 0.1);
  EXPECT_NEAR(margin(d, 0, false), 0.397, 1e-3);
  EXPECT_NEAR(margin(d, 10, false), 0.115, 1e-3);
  EXPECT_NEAR(margin(d, 15, false), -0.080, 1e-3);
  EXPECT_NEAR(margin(d, 15, true), 0.055, 1e-3);
}

INSTANTIATE_TEST_SUITE_P(ShippedDesigns, Model, ::testing::ValuesIn(shipped_designs()),
                         [](const auto& info) {
                           return info.param.substr(0, info.param.find('.'));
                         });
