// The pose estimator of the haptic loop: tracking accuracy against the true pose, iteration
// counts, twist, jump and invalid readings, the bounded cold start, the statics by-product and
// the absence of heap allocation.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include "alloc_trap.hpp"
#include "cdhd/device/estimator.hpp"
#include "model_fixtures.hpp"

using namespace cdhd::device;
using namespace cdhd::device::testing;

namespace {

constexpr double kDt = 1e-3;  // 1 kHz readings

// A hand moving around the workspace centre (up to ~0.32 m/s and ~0.5 rad/s), sampled at
// 1 kHz; lengths exact or rounded to an encoder step.
struct Motion {
  std::vector<Vec7> p;
  std::vector<Vec8> q;
  std::vector<Vec3> v;   // analytic linear velocity (mm/s)
  double max_accel = 0;  // bound on |linear acceleration| (mm/s^2)
};

Motion motion(const Geometry& g, int n, double encoder_step = 0.0) {
  constexpr double w = 2.0 * std::numbers::pi;
  const Vec7 c = centre_pose(g);
  const Vec3 amp(40, 25, 20), freq(1.1, 0.6, 1.2), phase(0.0, 0.3, std::numbers::pi / 2);
  Motion m;
  for (int i = 0; i < n; ++i) {
    const double s = i * kDt;
    Vec7 p = c;
    Vec3 v;
    for (int k = 0; k < 3; ++k) {
      p[k] += amp[k] * std::sin(w * freq[k] * s + phase[k]);
      v[k] = amp[k] * w * freq[k] * std::cos(w * freq[k] * s + phase[k]);
    }
    p[3] = 5 * kDeg * std::sin(w * 0.7 * s);
    p[4] = 5 * kDeg * std::cos(w * 0.5 * s);
    p[5] = 7 * kDeg * std::sin(w * 1.0 * s);
    p[6] = 27.5 * kDeg + 6 * kDeg * std::sin(w * 1.1 * s);
    IpkResult k;
    if (ipk(g, p, k) != Status::kOk) ADD_FAILURE() << "trajectory pose without IPK " << i;
    Vec8 q = k.q;
    if (encoder_step > 0) q = (q / encoder_step).array().round().matrix() * encoder_step;
    m.p.push_back(p);
    m.q.push_back(q);
    m.v.push_back(v);
  }
  for (int k = 0; k < 3; ++k) m.max_accel += std::pow(amp[k] * (w * freq[k]) * (w * freq[k]), 2);
  m.max_accel = std::sqrt(m.max_accel);
  return m;
}

EncoderSample reading(const Vec8& q, std::int64_t cycle) {
  EncoderSample s;
  s.q = q;
  s.stamp_ns = cycle * 1'000'000;
  s.valid = true;
  return s;
}

double position_error(const Vec7& a, const Vec7& b) {
  return (a.head<3>() - b.head<3>()).norm();
}

// World-frame rotation from b to a (its norm is the angle between the orientations).
Vec3 rotation_error(const Vec7& a, const Vec7& b) {
  return vector_from_rotation(rotation_from_vector(a.segment<3>(3)) *
                              rotation_from_vector(b.segment<3>(3)).transpose());
}

// Runs readings from a cold start until the first kOk; returns the index of that reading.
int converge(PoseEstimator& est, const Motion& m, int from = 0) {
  for (int i = from; i < static_cast<int>(m.q.size()); ++i) {
    const EstimateStatus s = est.update(reading(m.q[i], i));
    if (s == EstimateStatus::kOk) return i;
    if (s != EstimateStatus::kColdStarting) {
      ADD_FAILURE() << "cold start ended with " << to_string(s) << " at " << i;
      return -1;
    }
  }
  ADD_FAILURE() << "cold start never converged";
  return -1;
}

}  // namespace

TEST(Estimator, TracksTheHandFromAColdStartInOneOrTwoIterations) {
  const Geometry g = load("default.yaml");
  const Motion m = motion(g, 3000);
  const EstimatorConfig cfg;
  PoseEstimator est(g, cfg);
  const int first = converge(est, m);
  ASSERT_GE(first, 0);
  EXPECT_LE(first, cfg.cold_max_cycles);
  int at_most_two = 0, cycles = 0;
  double worst_pos = 0, worst_rot = 0;
  for (int i = first + 1; i < static_cast<int>(m.q.size()); ++i) {
    ASSERT_EQ(est.update(reading(m.q[i], i)), EstimateStatus::kOk) << i;
    ASSERT_TRUE(est.valid());
    ASSERT_TRUE(est.dpk().converged);
    EXPECT_LE(est.dpk().iterations, cfg.dpk.max_iterations);
    ++cycles;
    at_most_two += est.dpk().iterations <= 2;
    worst_pos = std::max(worst_pos, position_error(est.pose(), m.p[i]));
    worst_rot = std::max(worst_rot, rotation_error(est.pose(), m.p[i]).norm());
    EXPECT_NEAR(est.pose()[6], m.p[i][6], 1e-6);
  }
  // All but the first warm cycles, which have no twist yet (a cold start leaves it at zero).
  EXPECT_GE(at_most_two, cycles - 10);
  // Exact lengths: the pose is the true one to within the solver's step tolerance (1e-7).
  EXPECT_LT(worst_pos, 1e-6);
  EXPECT_LT(worst_rot, 1e-6);
  EXPECT_EQ(est.counters().cold_starts, 1u);
  EXPECT_EQ(est.counters().failures, 0u);
}

TEST(Estimator, QuantisedLengthsGiveTheLeastSquaresErrorBound) {
  // With lengths rounded to 1 µm, the least-squares pose errs by at most |A_p^+| times the
  // half-step, per coordinate (first order): an a priori bound from the true pose's Jacobian.
  const Geometry g = load("default.yaml");
  constexpr double kStep = 1e-3;
  const Motion m = motion(g, 2000, kStep);
  PoseEstimator est(g, EstimatorConfig{});
  const int first = converge(est, m);
  ASSERT_GE(first, 0);
  int checked = 0;
  for (int i = first + 1; i < static_cast<int>(m.q.size()); ++i) {
    ASSERT_EQ(est.update(reading(m.q[i], i)), EstimateStatus::kOk) << i;
    StaticsData d;
    ASSERT_EQ(statics(g, m.p[i], WrenchDefinition::kWholeHand, d), Status::kOk);
    const Eigen::JacobiSVD<Eigen::MatrixXd> svd(Eigen::MatrixXd(d.ns.a_p),
                                                Eigen::ComputeThinU | Eigen::ComputeThinV);
    const Eigen::MatrixXd pinv = svd.matrixV() * svd.singularValues().cwiseInverse().asDiagonal() *
                                 svd.matrixU().transpose();
    const Eigen::VectorXd bound = pinv.cwiseAbs().rowwise().sum() * (0.5 * kStep) * 1.05;
    Vec7 err;
    err.head<3>() = est.pose().head<3>() - m.p[i].head<3>();
    err.segment<3>(3) = rotation_error(est.pose(), m.p[i]);
    err[6] = est.pose()[6] - m.p[i][6];
    for (int k = 0; k < 7; ++k) ASSERT_LE(std::abs(err[k]), bound[k] + 1e-7) << i << " coord " << k;
    ++checked;
  }
  EXPECT_GT(checked, 1900);
}

TEST(Estimator, NoLessAccurateThanTodaysWarmDpk) {
  const Geometry g = load("default.yaml");
  for (const double step : {0.0, 1e-3}) {
    const Motion m = motion(g, 2000, step);
    PoseEstimator est(g, EstimatorConfig{});
    const int first = converge(est, m);
    ASSERT_GE(first, 0);
    Vec7 prev = m.p[first];  // today's loop: dpk() from the previous solution
    double est_pos = 0, est_rot = 0, dpk_pos = 0, dpk_rot = 0;
    for (int i = first + 1; i < static_cast<int>(m.q.size()); ++i) {
      ASSERT_EQ(est.update(reading(m.q[i], i)), EstimateStatus::kOk);
      DpkResult r;
      ASSERT_EQ(dpk(g, m.q[i], prev, DpkOptions{}, r), Status::kOk);
      prev = r.p;
      est_pos = std::max(est_pos, position_error(est.pose(), m.p[i]));
      est_rot = std::max(est_rot, rotation_error(est.pose(), m.p[i]).norm());
      dpk_pos = std::max(dpk_pos, position_error(r.p, m.p[i]));
      dpk_rot = std::max(dpk_rot, rotation_error(r.p, m.p[i]).norm());
    }
    // Both stop once a step is below the same tolerance (1e-7 mm, rad); with quantised
    // lengths both reach the same least-squares pose.
    const double tol = DpkOptions{}.step_tolerance;
    EXPECT_LE(est_pos, dpk_pos * 1.001 + tol) << "encoder step " << step;
    EXPECT_LE(est_rot, dpk_rot * 1.001 + tol) << "encoder step " << step;
    if (step > 0) {
      EXPECT_GT(dpk_pos, 1e-4);  // the comparison is not between two zeros
    }
  }
}

TEST(Estimator, TwistIsTheLowPassedFiniteDifferenceOfTheTruth) {
  const Geometry g = load("default.yaml");
  const Motion m = motion(g, 1500);
  const EstimatorConfig cfg;
  PoseEstimator est(g, cfg);
  const int first = converge(est, m);
  ASSERT_GE(first, 0);
  EXPECT_EQ(est.twist(), Vec7::Zero());  // no previous pose at the end of a cold start
  const double tau = 1.0 / (2.0 * std::numbers::pi * cfg.velocity_cutoff_hz);
  const double alpha = kDt / (kDt + tau);
  Vec7 filtered = Vec7::Zero();
  for (int i = first + 1; i < static_cast<int>(m.q.size()); ++i) {
    ASSERT_EQ(est.update(reading(m.q[i], i)), EstimateStatus::kOk);
    Vec7 raw;
    raw.head<3>() = (m.p[i].head<3>() - m.p[i - 1].head<3>()) / kDt;
    raw.segment<3>(3) = rotation_error(m.p[i], m.p[i - 1]) / kDt;
    raw[6] = (m.p[i][6] - m.p[i - 1][6]) / kDt;
    filtered += alpha * (raw - filtered);
    // Pose errors of ~1e-8 (mm, rad) make ~1e-5 per second of difference.
    ASSERT_LT((est.twist() - filtered).lpNorm<Eigen::Infinity>(), 1e-3) << i;
    // Against the analytic velocity, once settled: the first-order lag (τ times the
    // acceleration) plus the half-period offset of the finite difference.
    if (i > first + 50) {
      const double lag = m.max_accel * (tau + kDt);
      EXPECT_LT((est.twist().head<3>() - m.v[i]).norm(), 1.1 * lag) << i;
    }
  }
}

TEST(Estimator, JumpIsReportedAndTheNextSolveStartsCold) {
  const Geometry g = load("default.yaml");
  const Motion m = motion(g, 400);
  EstimatorConfig cfg;
  PoseEstimator est(g, cfg);
  int i = converge(est, m);
  ASSERT_GE(i, 0);
  for (++i; i < 100; ++i) ASSERT_EQ(est.update(reading(m.q[i], i)), EstimateStatus::kOk);
  // 3 mm in one period is 3000 mm/s > 2000 mm/s.
  Vec8 q = m.q[i];
  q[4] += 3.0;
  EXPECT_EQ(est.update(reading(q, i)), EstimateStatus::kEncoderJump);
  EXPECT_FALSE(est.valid());
  EXPECT_FALSE(est.statics_valid());
  EXPECT_EQ(est.counters().jumps, 1u);
  // Back to the true lengths one period later: again a 3 mm change, again a jump.
  ++i;
  EXPECT_EQ(est.update(reading(m.q[i], i)), EstimateStatus::kEncoderJump);
  // The next consistent reading starts cold (a second cold start) and converges.
  const int found = converge(est, m, i + 1);
  ASSERT_GT(found, i);
  EXPECT_EQ(est.counters().cold_starts, 2u);
  EXPECT_LT(position_error(est.pose(), m.p[found]), 1e-6);

  // dt comes from the stamps: the same 3 mm over 10 ms (300 mm/s) is not a jump...
  i = found + 1;
  ASSERT_EQ(est.update(reading(m.q[i], i)), EstimateStatus::kOk);
  q = m.q[i];
  q[4] += 3.0;
  EXPECT_NE(est.update(reading(q, i + 10)), EstimateStatus::kEncoderJump);
  // ...and a repeated stamp counts as one period: 1.5 mm is allowed, 2.5 mm is not.
  PoseEstimator fresh(g, cfg);
  ASSERT_GE(converge(fresh, m), 0);
  const std::int64_t stamp = 1000;
  EXPECT_NE(fresh.update(reading(m.q[200], stamp)), EstimateStatus::kEncoderJump);
  q = m.q[200];
  q[0] += 1.5;
  EXPECT_NE(fresh.update(reading(q, stamp)), EstimateStatus::kEncoderJump);
  q[0] += 2.5;
  EXPECT_EQ(fresh.update(reading(q, stamp)), EstimateStatus::kEncoderJump);
}

TEST(Estimator, InvalidReadingInvalidatesThePose) {
  const Geometry g = load("default.yaml");
  const Motion m = motion(g, 400);
  PoseEstimator est(g, EstimatorConfig{});
  int i = converge(est, m);
  ASSERT_GE(i, 0);
  EncoderSample s = reading(m.q[i + 1], i + 1);
  s.valid = false;
  EXPECT_EQ(est.update(s), EstimateStatus::kEncoderInvalid);
  EXPECT_FALSE(est.valid());
  EXPECT_FALSE(est.statics_valid());
  s = reading(m.q[i + 2], i + 2);
  s.q[3] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(est.update(s), EstimateStatus::kEncoderInvalid);
  EXPECT_EQ(est.counters().invalid, 2u);
  // The previous reading is forgotten (no jump against it), the solve starts cold.
  const int found = converge(est, m, i + 150);
  ASSERT_GT(found, 0);
  EXPECT_EQ(est.counters().jumps, 0u);
  EXPECT_EQ(est.counters().cold_starts, 2u);
  EXPECT_LT(position_error(est.pose(), m.p[found]), 1e-6);
}

TEST(Estimator, ColdStartOnInconsistentLengthsIsBoundedThenFails) {
  const Geometry g = load("default.yaml");
  const Motion m = motion(g, 2000);
  Vec8 lo = m.q[0], hi = m.q[0];
  for (const Vec8& q : m.q) {
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
  }
  const EstimatorConfig cfg;
  PoseEstimator est(g, cfg);
  std::mt19937 rng(3);
  std::int64_t cycle = 0;
  for (int trial = 0; trial < 10; ++trial) {
    Vec8 q;
    for (int j = 0; j < 8; ++j) {
      q[j] = std::uniform_real_distribution<double>(lo[j] - 30, hi[j] + 30)(rng);
    }
    est.reset();
    int updates = 0;
    EstimateStatus s = EstimateStatus::kColdStarting;
    while (s == EstimateStatus::kColdStarting && updates <= cfg.cold_max_cycles) {
      s = est.update(reading(q, cycle++));
      ++updates;
      EXPECT_LE(est.dpk().iterations, cfg.cold_iterations_per_cycle);
      EXPECT_FALSE(est.valid());
    }
    EXPECT_EQ(s, EstimateStatus::kNotConverged) << "trial " << trial << " " << q.transpose();
    EXPECT_LE(updates, cfg.cold_max_cycles);
    EXPECT_GT(updates, 1);  // spread over updates, not done in one
  }
  EXPECT_LE(est.counters().max_iterations, cfg.cold_iterations_per_cycle);
  EXPECT_EQ(est.counters().cold_starts, 10u);
  EXPECT_EQ(est.counters().failures, 10u);
  EXPECT_LE(est.counters().iterations,
            est.counters().cold_cycles * static_cast<std::uint64_t>(cfg.cold_iterations_per_cycle));
}

TEST(Estimator, ColdStartBudgetIsEnforced) {
  // One iteration per update, three updates: a pose 50 mm and 20° from the centre (cold
  // steps are at most 20 mm) cannot be fitted to 1e-7 in three steps, so the third update
  // fails and the next one begins a new cold start.
  const Geometry g = load("default.yaml");
  Vec7 far = centre_pose(g);
  far[0] += 50;
  far[5] = 20 * kDeg;
  IpkResult k;
  ASSERT_EQ(ipk(g, far, k), Status::kOk);
  EstimatorConfig cfg;
  cfg.cold_iterations_per_cycle = 1;
  cfg.cold_max_cycles = 3;
  PoseEstimator est(g, cfg);
  EXPECT_EQ(est.update(reading(k.q, 0)), EstimateStatus::kColdStarting);
  EXPECT_EQ(est.dpk().iterations, 1);
  EXPECT_EQ(est.update(reading(k.q, 1)), EstimateStatus::kColdStarting);
  EXPECT_EQ(est.update(reading(k.q, 2)), EstimateStatus::kNotConverged);
  EXPECT_EQ(est.counters().cold_cycles, 3u);
  EXPECT_EQ(est.counters().iterations, 3u);
  EXPECT_EQ(est.update(reading(k.q, 3)), EstimateStatus::kColdStarting);
  EXPECT_EQ(est.counters().cold_starts, 2u);

  // With the default budget the same pose is found, a few iterations per update.
  PoseEstimator ok(g, EstimatorConfig{});
  int updates = 0;
  EstimateStatus s = EstimateStatus::kColdStarting;
  while (s == EstimateStatus::kColdStarting && updates < 100) {
    s = ok.update(reading(k.q, updates++));
    EXPECT_LE(ok.dpk().iterations, EstimatorConfig{}.cold_iterations_per_cycle);
  }
  ASSERT_EQ(s, EstimateStatus::kOk);
  EXPECT_LT(position_error(ok.pose(), far), 1e-6);
  EXPECT_LT(rotation_error(ok.pose(), far).norm(), 1e-6);
}

TEST(Estimator, LostPoseIsFoundAgainWhileTheHandMoves) {
  const Geometry g = load("default.yaml");
  const Motion m = motion(g, 3000);
  const EstimatorConfig cfg;
  PoseEstimator est(g, cfg);
  ASSERT_GE(converge(est, m), 0);
  for (const int at : {700, 1400, 2100}) {
    est.reset();
    EXPECT_FALSE(est.valid());
    const int found = converge(est, m, at);
    ASSERT_GE(found, at);
    EXPECT_LE(found - at + 1, cfg.cold_max_cycles);
    EXPECT_LT(position_error(est.pose(), m.p[found]), 1e-6);
    EXPECT_LT(rotation_error(est.pose(), m.p[found]).norm(), 1e-6);
    // and tracks on
    for (int i = found + 1; i < found + 50; ++i) {
      ASSERT_EQ(est.update(reading(m.q[i], i)), EstimateStatus::kOk);
    }
  }
  EXPECT_LE(est.counters().max_iterations, std::max(cfg.cold_iterations_per_cycle, 4));
}

TEST(Estimator, StaticsByProductEqualsAFreshStaticsCall) {
  const Geometry g = load("default.yaml");
  const Motion m = motion(g, 600, 1e-3);
  Vec7 f;
  f << 3.0, -2.0, 1.0, 100.0, -50.0, 20.0, 30.0;
  for (const WrenchDefinition def : {WrenchDefinition::kWholeHand, WrenchDefinition::kPaper}) {
    EstimatorConfig cfg;
    cfg.wrench = def;
    PoseEstimator est(g, cfg);
    int oks = 0;
    for (int i = 0; i < static_cast<int>(m.q.size()); ++i) {
      const EstimateStatus s = est.update(reading(m.q[i], i));
      if (s != EstimateStatus::kOk) {
        EXPECT_FALSE(est.statics_valid());
        continue;
      }
      ++oks;
      ASSERT_TRUE(est.statics_valid());
      StaticsData d;
      ASSERT_EQ(statics(g, est.pose(), def, d), Status::kOk);
      const StaticsData& e = est.statics();
      constexpr double kTol = 1e-9;
      ASSERT_LT((e.kin.q - d.kin.q).lpNorm<Eigen::Infinity>(), kTol);
      ASSERT_LT((e.kin.world - d.kin.world).lpNorm<Eigen::Infinity>(), kTol);
      ASSERT_LT((e.a_so - d.a_so).lpNorm<Eigen::Infinity>(), kTol);
      ASSERT_LT((e.at - d.at).lpNorm<Eigen::Infinity>(), kTol);
      ASSERT_LT((e.ns.t0 - d.ns.t0).lpNorm<Eigen::Infinity>(), kTol);
      ASSERT_LT((e.ns.a_p - d.ns.a_p).lpNorm<Eigen::Infinity>(), kTol);
      ASSERT_LT((e.ns.x - d.ns.x).lpNorm<Eigen::Infinity>(), kTol);
      ASSERT_NEAR(e.ns.margin, d.ns.margin, kTol);
      ASSERT_EQ(e.ns.inside, d.ns.inside);
      Tensions te, td;
      const Status se = distribute(e.at, e.ns, f, g.t_min(), g.t_max(), te);
      ASSERT_EQ(se, distribute(d.at, d.ns, f, g.t_min(), g.t_max(), td));
      if (se == Status::kOk) {
        ASSERT_LT((te.t - td.t).lpNorm<Eigen::Infinity>(), 1e-7);
      }
    }
    EXPECT_GT(oks, 550);
    // The solve uses the exact (whole-hand) Jacobian whatever the rendered wrench.
    EXPECT_LE(static_cast<double>(est.counters().iterations) / static_cast<double>(oks), 2.5);
  }
}

TEST(Estimator, StaticsFromIpkMatchesStaticsAcrossTheWorkspace) {
  for (const auto& file : shipped_designs()) {
    const Geometry g = load(file);
    PoseSampler sample(g, 5);
    for (int n = 0; n < 200; ++n) {
      const Vec7 p = sample();
      StaticsData a, b;
      const Status sa = statics(g, p, WrenchDefinition::kWholeHand, a);
      ASSERT_EQ(ipk(g, p, b.kin), Status::kOk);
      ASSERT_EQ(statics_from_ipk(g, WrenchDefinition::kWholeHand, b), sa) << file;
      if (sa != Status::kOk) continue;
      const double scale = std::max(1.0, a.ns.x.lpNorm<Eigen::Infinity>());
      ASSERT_LT((a.ns.x - b.ns.x).lpNorm<Eigen::Infinity>(), 1e-9 * scale) << file << " " << n;
      ASSERT_LT((a.ns.a_p - b.ns.a_p).lpNorm<Eigen::Infinity>(), 1e-9 * scale);
      ASSERT_LT((a.ns.t0 - b.ns.t0).lpNorm<Eigen::Infinity>(), 1e-9);
      ASSERT_EQ(a.ns.inside, b.ns.inside);
      // and the null vector annihilates A^T on its own terms
      ASSERT_LT((b.at * b.ns.t0).norm(), 1e-9);
    }
  }
}

TEST(Estimator, UpdatesNeverAllocate) {
  const Geometry g = load("default.yaml");
  const Motion m = motion(g, 1200, 1e-3);
  PoseEstimator est(g, EstimatorConfig{});  // configuring may allocate
  Vec8 nonsense = m.q[0];
  nonsense[2] += 40.0;
  nonsense[5] -= 35.0;
  int oks = 0;
  Tensions t;
  Vec7 f = Vec7::Zero();
  f[6] = 50.0;
  cdhd::test::AllocationTrap trap;
  for (int i = 0; i < static_cast<int>(m.q.size()); ++i) {
    EncoderSample s = reading(m.q[i], i);
    if (i == 300) s.valid = false;
    if (i == 500) s.q[1] += 5.0;              // a jump
    if (i >= 700 && i < 800) s.q = nonsense;  // a cold start that fails
    const EstimateStatus st = est.update(s);
    if (i == 1000) est.reset();
    if (st == EstimateStatus::kOk && est.statics_valid()) {
      ++oks;
      (void)distribute(est.statics().at, est.statics().ns, f, g.t_min(), g.t_max(), t);
    }
  }
  EXPECT_EQ(trap.count(), 0u);
  EXPECT_GT(oks, 900);
  EXPECT_GE(est.counters().failures, 1u);
  EXPECT_EQ(est.counters().jumps, 4u);  // into and out of the 5 mm offset and the nonsense
}

TEST(Estimator, ConfigErrorsNameTheField) {
  const Geometry g = load("default.yaml");
  const auto field_of = [&](auto change) -> std::string {
    EstimatorConfig c;
    change(c);
    try {
      PoseEstimator est(g, c);
    } catch (const ConfigError& e) {
      return e.field();
    }
    return "";
  };
  EXPECT_EQ(field_of([](EstimatorConfig& c) { c.rate_hz = 50; }), "loop.rate_hz");
  EXPECT_EQ(field_of([](EstimatorConfig& c) { c.max_cable_speed_mm_s = 0; }),
            "loop.max_cable_speed_mm_s");
  EXPECT_EQ(field_of([](EstimatorConfig& c) { c.max_dpk_residual_mm = -1; }),
            "loop.max_dpk_residual_mm");
  EXPECT_EQ(field_of([](EstimatorConfig& c) {
              c.velocity_cutoff_hz = std::numeric_limits<double>::infinity();
            }),
            "loop.velocity_cutoff_hz");
  EXPECT_EQ(field_of([](EstimatorConfig& c) { c.dpk.max_iterations = 0; }),
            "loop.dpk_max_iterations");
  EXPECT_EQ(field_of([](EstimatorConfig& c) { c.dpk.step_tolerance = 0; }),
            "loop.dpk_step_tolerance");
  EXPECT_EQ(field_of([](EstimatorConfig& c) { c.cold_iterations_per_cycle = 0; }),
            "loop.cold_iterations_per_cycle");
  EXPECT_EQ(field_of([](EstimatorConfig& c) { c.cold_max_cycles = 0; }), "loop.cold_max_cycles");
  EXPECT_EQ(field_of([](EstimatorConfig&) {}), "");
  EXPECT_NO_THROW(validate(EstimatorConfig{}));
}

TEST(Estimator, StatusNames) {
  const std::vector<EstimateStatus> all{EstimateStatus::kOk, EstimateStatus::kEncoderInvalid,
                                        EstimateStatus::kEncoderJump, EstimateStatus::kColdStarting,
                                        EstimateStatus::kNotConverged};
  std::vector<std::string> names;
  for (const EstimateStatus s : all) names.emplace_back(to_string(s));
  for (const auto& n : names) EXPECT_NE(n, "unknown");
  std::sort(names.begin(), names.end());
  EXPECT_EQ(std::unique(names.begin(), names.end()), names.end());
}

TEST(Estimator, IpkFromARotationMatrixEqualsIpkFromTheRotationVector) {
  const Geometry g = load("default.yaml");
  PoseSampler sample(g, 9);
  for (int n = 0; n < 100; ++n) {
    const Vec7 p = sample();
    IpkResult a, b;
    ASSERT_EQ(ipk(g, p, a), Status::kOk);
    const Mat3 R =
        Eigen::AngleAxisd(p.segment<3>(3).norm(), p.segment<3>(3).normalized()).toRotationMatrix();
    ASSERT_EQ(ipk(g, Vec3(p.head<3>()), R, p[6], b), Status::kOk);
    EXPECT_LT((a.q - b.q).lpNorm<Eigen::Infinity>(), 1e-9);
    EXPECT_LT((a.world - b.world).lpNorm<Eigen::Infinity>(), 1e-9);
  }
  Mat3 bad = Mat3::Identity();
  bad(0, 1) = std::numeric_limits<double>::quiet_NaN();
  IpkResult k;
  EXPECT_EQ(ipk(g, Vec3(centre_pose(g).head<3>()), bad, 0.4, k), Status::kNonFinite);
}
