// Differential evolution and the device design objective.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "cdhd/device/design.hpp"
#include "error_subject.hpp"

namespace dev = cdhd::device;

namespace {
double rosenbrock(const std::vector<double>& x) {
  double s = 0.0;
  for (std::size_t i = 0; i + 1 < x.size(); ++i) {
    s += 100.0 * std::pow(x[i + 1] - x[i] * x[i], 2) + std::pow(1.0 - x[i], 2);
  }
  return s;
}
double rastrigin(const std::vector<double>& x) {
  double s = 10.0 * static_cast<double>(x.size());
  for (double v : x) s += v * v - 10.0 * std::cos(2.0 * std::numbers::pi * v);
  return s;
}
}  // namespace

TEST(DifferentialEvolution, FindsTheRosenbrockMinimum) {
  dev::DeOptions o;
  o.generations = 400;
  o.seed = 3;
  o.stall_generations = 400;
  const auto r = dev::differential_evolution(rosenbrock, {-5, -5, -5, -5}, {5, 5, 5, 5}, o);
  for (double v : r.best) EXPECT_NEAR(v, 1.0, 1e-3);
  EXPECT_LT(r.best_cost, 1e-6);
}

TEST(DifferentialEvolution, RestartsEscapeLocalMinimaOfRastrigin) {
  dev::DeOptions o;
  o.generations = 400;
  o.stall_generations = 60;
  o.restarts = 3;
  o.crossover = 0.1;  // separable function
  o.strategy = dev::DeStrategy::kRand1Bin;
  o.seed = 11;
  const auto r = dev::differential_evolution(rastrigin, std::vector<double>(5, -5.12),
                                             std::vector<double>(5, 5.12), o);
  EXPECT_LT(r.best_cost, 1e-6);
  EXPECT_GE(r.runs, 1);
}

TEST(DifferentialEvolution, SameSeedSameResultWhateverTheThreads) {
  dev::DeOptions o;
  o.generations = 40;
  o.seed = 42;
  o.threads = 1;
  const std::vector<double> lo(6, -3.0), hi(6, 3.0);
  const auto a = dev::differential_evolution(rosenbrock, lo, hi, o);
  o.threads = 2;
  const auto b = dev::differential_evolution(rosenbrock, lo, hi, o);
  EXPECT_EQ(a.best, b.best);
  EXPECT_EQ(a.evaluations, b.evaluations);
  o.seed = 43;
  const auto c = dev::differential_evolution(rosenbrock, lo, hi, o);
  EXPECT_NE(a.best, c.best);
}

TEST(DifferentialEvolution, StaysInsideTheBoundsAndRejectsBadOptions) {
  dev::DeOptions o;
  o.generations = 30;
  // Minimum outside the box: the best is on the bound.
  const auto r = dev::differential_evolution(
      [](const std::vector<double>& x) { return (x[0] - 10) * (x[0] - 10); }, {-1.0}, {2.0}, o);
  EXPECT_DOUBLE_EQ(r.best[0], 2.0);
  o.crossover = 1.5;
  using cdhd::test_support::thrown_subject;
  EXPECT_EQ(thrown_subject<dev::ConfigError>(
                [&] { (void)dev::differential_evolution(rosenbrock, {0.0}, {1.0}, o); }),
            "crossover");
  o = dev::DeOptions{};
  EXPECT_EQ(thrown_subject<dev::ConfigError>(
                [&] { (void)dev::differential_evolution(rosenbrock, {1.0}, {0.0}, o); }),
            "bounds");
}

TEST(DesignObjective, StagesAreOrdered) {
  const auto opt = dev::DesignObjectiveOptions::coarse();
  const dev::DesignVector table1{-350, 320, -350, -320, 0,   -60, 320,
                                 -320, 54,  69,   108,  145, 91,  148};
  const dev::DesignVector d16{-284.2, -204.8, -345.2, 259.4, 77.0,  -8.6,  20.2,
                              -54.0,  51.0,   58.2,   171.1, 199.9, 158.1, 198.7};
  const auto a = dev::evaluate_design(table1, opt);  // centre outside even at θ = 0
  const auto b = dev::evaluate_design(d16, opt);     // inside up to about ±13°
  EXPECT_TRUE(a.valid);
  EXPECT_GE(a.cost, 3.0);
  EXPECT_GT(b.cost, 1.0);
  EXPECT_LT(b.cost, 2.0);
  EXPECT_NEAR(b.box_scale, 2.0 - b.cost, 1e-12);
  auto ten = opt;
  ten.ranges =
      dev::OrientationRanges::symmetric(10 * std::numbers::pi / 180, 10 * std::numbers::pi / 180,
                                        20 * std::numbers::pi / 180, 35 * std::numbers::pi / 180);
  const auto c = dev::evaluate_design(d16, ten);  // inside at ±10°: stage 2
  EXPECT_TRUE(c.centre_inside);
  EXPECT_GT(c.volume, 0.0);
  EXPECT_LT(c.cost, 0.0);
  auto robust = ten;
  robust.min_corner_margin = 0.5;  // more than D16x10 has at ±10° (0.115)
  const auto e = dev::evaluate_design(d16, robust);
  EXPECT_FALSE(e.centre_inside);
  EXPECT_GT(e.cost, 0.0);
  EXPECT_LT(e.cost, 1.0);
  EXPECT_NEAR(e.cost, 1.0 - e.centre_margin / 0.5, 1e-12);
  auto bounded = opt;
  bounded.max_handle_length = 300.0;
  const auto d = dev::evaluate_design(d16, bounded);  // 2h = 373 mm
  EXPECT_FALSE(d.valid);
  EXPECT_GT(d.cost, a.cost);
  dev::DesignVector short_finger = d16;
  short_finger[11] = 50.0;  // l14 < m
  EXPECT_GT(dev::evaluate_design(short_finger, opt).cost, d.cost);
}

TEST(DesignOptimiser, ImprovesARandomStart) {
  std::mt19937_64 rng(7);
  const auto bounds = dev::DesignBounds::paper();
  dev::DesignVector start{};
  for (int i = 0; i < dev::kDesignParameters; ++i) {
    start[i] = std::uniform_real_distribution<double>(bounds.lo[i], bounds.hi[i])(rng);
  }
  start[11] = start[13] = 150.0;  // a buildable handle
  auto obj = dev::DesignObjectiveOptions::coarse();
  const double c0 = dev::evaluate_design(start, obj).cost;
  dev::DeOptions de;
  de.population = 30;
  de.generations = 15;
  de.seed = 5;
  const auto r = dev::optimise_design(obj, de, bounds, {start});
  EXPECT_LT(r.score.cost, c0 - 0.05);
  for (int i = 0; i < dev::kDesignParameters; ++i) {
    EXPECT_GE(r.best[i], bounds.lo[i]);
    EXPECT_LE(r.best[i], bounds.hi[i]);
  }
}

TEST(DesignParameters, RoundTripThroughASpec) {
  const dev::DesignVector p{-284.2, -204.8, -345.2, 259.4, 77.0,  -8.6,  20.2,
                            -54.0,  51.0,   58.2,   171.1, 199.9, 158.1, 198.7};
  EXPECT_EQ(dev::parameters_from_spec(dev::spec_from_parameters(p, "x")), p);
  auto s = dev::spec_from_parameters(p, "x");
  s.anchors[1].z() += 5.0;
  EXPECT_THROW((void)dev::parameters_from_spec(s), dev::ConfigError);
}
