// Design optimiser: differential evolution and the two-stage device objective.
#include "cdhd/device/design.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <random>
#include <stdexcept>

namespace cdhd::device {

namespace {

void check_de(const std::vector<double>& lo, const std::vector<double>& hi, const DeOptions& o) {
  if (lo.empty() || lo.size() != hi.size())
    throw ConfigError("bounds", "lo and hi must have the same non-zero size");
  for (std::size_t i = 0; i < lo.size(); ++i) {
    if (!(std::isfinite(lo[i]) && std::isfinite(hi[i]) && lo[i] < hi[i])) {
      throw ConfigError("bounds", "parameter " + std::to_string(i + 1) + " needs finite lo < hi");
    }
  }
  if (o.population != 0 && o.population < 5)
    throw ConfigError("population", "must be 0 (auto) or >= 5");
  if (o.generations < 1) throw ConfigError("generations", "must be >= 1");
  if (!(o.mutation_min > 0.0 && o.mutation_min <= o.mutation_max && o.mutation_max <= 2.0)) {
    throw ConfigError("mutation", "must satisfy 0 < min <= max <= 2");
  }
  if (!(o.crossover >= 0.0 && o.crossover <= 1.0))
    throw ConfigError("crossover", "must be in [0, 1]");
  if (o.restarts < 0) throw ConfigError("restarts", "must be >= 0");
  if (o.stall_generations < 1) throw ConfigError("stall_generations", "must be >= 1");
}

using Vec = std::vector<double>;

std::size_t pick(std::mt19937_64& rng, std::size_t n) {
  return static_cast<std::size_t>(rng() % n);
}

/// Latin hypercube start: each parameter's range cut into pop.size() strata, one member per
/// stratum.
void latin_hypercube(const Vec& lo, const Vec& hi, std::mt19937_64& rng, std::vector<Vec>& pop) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const std::size_t np = pop.size();
  for (std::size_t j = 0; j < lo.size(); ++j) {
    std::vector<std::size_t> perm(np);
    std::iota(perm.begin(), perm.end(), 0);
    std::shuffle(perm.begin(), perm.end(), rng);
    for (std::size_t i = 0; i < np; ++i) {
      pop[i][j] = lo[j] + (hi[j] - lo[j]) * (static_cast<double>(perm[i]) + unit(rng)) /
                              static_cast<double>(np);
    }
  }
}

/// Member i's trial vector: mutation by the strategy (b the best member, F the scale), then
/// binomial crossover with pop[i] (not clipped).
void make_trial(const std::vector<Vec>& pop, std::size_t i, std::size_t b, double F,
                const DeOptions& opt, std::mt19937_64& rng, Vec& trial) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const std::size_t np = pop.size(), dim = trial.size();
  std::size_t r1, r2, r3;
  do r1 = pick(rng, np);
  while (r1 == i);
  do r2 = pick(rng, np);
  while (r2 == i || r2 == r1);
  do r3 = pick(rng, np);
  while (r3 == i || r3 == r1 || r3 == r2);
  const std::size_t jrand = pick(rng, dim);
  for (std::size_t j = 0; j < dim; ++j) {
    double v = 0.0;
    switch (opt.strategy) {
      case DeStrategy::kBest1Bin:
        v = pop[b][j] + F * (pop[r1][j] - pop[r2][j]);
        break;
      case DeStrategy::kRand1Bin:
        v = pop[r1][j] + F * (pop[r2][j] - pop[r3][j]);
        break;
      case DeStrategy::kCurrentToBest1Bin:
        v = pop[i][j] + F * (pop[b][j] - pop[i][j]) + F * (pop[r1][j] - pop[r2][j]);
        break;
    }
    trial[j] = (j == jrand || unit(rng) < opt.crossover) ? v : pop[i][j];
  }
}

void report_progress(const DeOptions& opt, const DeResult& res, const std::vector<double>& f,
                     int run, int gen, double seconds) {
  const std::size_t np = f.size();
  std::vector<double> sorted = f;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(np / 2),
                   sorted.end());
  DeProgress p;
  p.restart = run;
  p.generation = gen + 1;
  p.evaluations = res.evaluations;
  p.best_cost = res.best_cost;
  p.median_cost = sorted[np / 2];
  p.seconds = seconds;
  p.best = &res.best;
  opt.progress(p);
}

}  // namespace

DeResult differential_evolution(const CostFunction& cost, const std::vector<double>& lo,
                                const std::vector<double>& hi, const DeOptions& opt,
                                const std::vector<std::vector<double>>& initial) {
  check_de(lo, hi, opt);
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  const std::size_t dim = lo.size();
  const std::size_t np = opt.population > 0 ? static_cast<std::size_t>(opt.population) : 10 * dim;
  std::mt19937_64 rng(opt.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);

  std::vector<Vec> pop(np, Vec(dim)), trial(np, Vec(dim));
  std::vector<double> f(np), ft(np);
  DeResult res;

  auto evaluate_all = [&](std::vector<Vec>& xs, std::vector<double>& fs) {
    parallel_for(xs.size(), opt.threads, [&](std::size_t i) {
      const double c = cost(xs[i]);
      fs[i] = std::isnan(c) ? std::numeric_limits<double>::infinity() : c;
    });
    res.evaluations += xs.size();
  };
  auto clip = [&](Vec& x) {
    for (std::size_t j = 0; j < dim; ++j) x[j] = std::clamp(x[j], lo[j], hi[j]);
  };

  for (int run = 0; run <= opt.restarts; ++run) {
    latin_hypercube(lo, hi, rng, pop);
    std::size_t seeded = 0;
    if (run == 0) {
      for (const auto& x : initial) {
        if (seeded >= np) break;
        if (x.size() != dim) throw ConfigError("initial", "a start vector has the wrong size");
        pop[seeded] = x;
        clip(pop[seeded]);
        ++seeded;
      }
    } else if (!res.best.empty()) {
      pop[0] = res.best;  // elitist restart
    }
    evaluate_all(pop, f);
    auto best_index = [&] {
      return static_cast<std::size_t>(std::min_element(f.begin(), f.end()) - f.begin());
    };
    std::size_t b = best_index();
    if (f[b] < res.best_cost) {
      res.best_cost = f[b];
      res.best = pop[b];
    }
    ++res.runs;
    double run_best = f[b];
    int stall = 0;
    for (int gen = 0; gen < opt.generations; ++gen) {
      const double F = opt.mutation_min + (opt.mutation_max - opt.mutation_min) * unit(rng);
      for (std::size_t i = 0; i < np; ++i) {
        make_trial(pop, i, b, F, opt, rng, trial[i]);
        clip(trial[i]);
      }
      evaluate_all(trial, ft);
      for (std::size_t i = 0; i < np; ++i) {
        if (ft[i] <= f[i]) {
          pop[i].swap(trial[i]);
          f[i] = ft[i];
        }
      }
      b = best_index();
      ++res.generations;
      if (f[b] < res.best_cost) {
        res.best_cost = f[b];
        res.best = pop[b];
      }
      if (f[b] < run_best - opt.stall_tolerance * std::max(1.0, std::abs(run_best))) {
        run_best = f[b];
        stall = 0;
      } else {
        ++stall;
      }
      if (opt.progress) report_progress(opt, res, f, run, gen, elapsed());
      if (opt.time_limit > 0.0 && elapsed() > opt.time_limit) {
        res.stopped_by_time = true;
        break;
      }
      if (stall >= opt.stall_generations) break;
    }
    if (res.stopped_by_time) break;
  }
  res.seconds = elapsed();
  return res;
}

// ---------------------------------------------------------------------------------------------

DesignBounds DesignBounds::paper() {
  DesignBounds b;
  // Q1, Q3, Q5 (y, z) on the right panel; Q7, Q8 z on the back panel; passive lengths.
  b.lo = {-350, -320, -350, -320, -350, -320, -320, -320, 30, 30, 30, 30, 30, 30};
  b.hi = {350, 320, 350, 320, 350, 320, 320, 320, 200, 200, 200, 200, 200, 200};
  return b;
}

const std::array<const char*, kDesignParameters>& design_parameter_names() {
  static const std::array<const char*, kDesignParameters> names = {
      "P1 (Q1 y)", "P2 (Q1 z)", "P3 (Q3 y)", "P4 (Q3 z)", "P5 (Q5 y)", "P6 (Q5 z)", "P7 (Q7 z)",
      "P8 (Q8 z)", "P9 (l9)",   "P10 (l11)", "P11 (l13)", "P12 (l14)", "P13 (l16)", "P14 (l17)"};
  return names;
}

DesignObjectiveOptions DesignObjectiveOptions::coarse() {
  DesignObjectiveOptions o;
  o.volume.subdivisions = 6;
  o.volume.tolerance = 2.0;
  o.volume.ray_samples = 8;
  o.volume.threads = 1;
  return o;
}

DesignScore evaluate_design(const DesignVector& p, const DesignObjectiveOptions& opt) {
  DesignScore s;
  const GeometrySpec spec = spec_from_parameters(p, "candidate");
  const double m = spec.finger_radius;
  // Finger cables must be longer than the finger radius (eq. 30): graded penalty.
  const double short_by = std::max(0.0, m - std::min(spec.passive.l14, spec.passive.l17));
  if (short_by > 0.0) {
    s.reason = "finger cable l14 or l17 not longer than the finger radius";
    s.cost = 10.0 + short_by / m;
    return s;
  }
  Geometry g;
  try {
    g = Geometry::make(spec);
  } catch (const std::exception& e) {
    s.reason = e.what();
    s.cost = 20.0;
    return s;
  }
  s.handle_length = 2.0 * g.h();
  if (s.handle_length > opt.max_handle_length) {
    s.reason = "handle longer than the bound";
    s.cost = 5.0 + (s.handle_length - opt.max_handle_length) / 100.0;
    return s;
  }
  s.valid = true;
  const CornerMargins cm = corner_margins(g, spec.centre, opt.ranges, opt.wrench);
  s.centre_margin = cm.worst();
  s.centre_inside = s.centre_margin > opt.min_corner_margin;
  s.conditioning = statics_conditioning(g, centre_pose(g), opt.wrench);
  const double degeneracy = std::max(0.0, 1.0 - s.conditioning / opt.min_conditioning);
  if (!s.centre_inside) {
    if (opt.first_stage == FirstStage::kMargin) {
      s.cost = 2.0 + opt.min_corner_margin - s.centre_margin + degeneracy;
      return s;
    }
    if (s.centre_margin > 0.0) {  // inside the whole target box, short of the required margin
      s.box_scale = 1.0;
      s.cost = 1.0 - s.centre_margin / opt.min_corner_margin + degeneracy;
      return s;
    }
    const OrientationRanges& r = opt.ranges;
    const double tilt = std::max(r.theta_hi.x(), r.theta_hi.y());
    const double roll = r.theta_hi.z();
    const OrientationBox box = largest_orientation_box(g, spec.centre, tilt, roll, r.rho_lo,
                                                       r.rho_hi, 2e-3, 1.0, 4, opt.wrench);
    if (box.scale <= 0.0) {
      s.cost = 3.0 - box.limiting.worst() + degeneracy;
    } else {
      s.box_scale = box.scale;
      s.cost = 2.0 - box.scale + degeneracy;
    }
    return s;
  }
  s.box_scale = 1.0;
  VolumeOptions vo = frame_volume_options(g, opt.volume);
  vo.threads = 1;
  const VolumeResult v = useful_volume(g, opt.ranges, vo, opt.wrench);
  s.volume = v.volume;
  s.cost = -s.volume / 1e6 + degeneracy;
  return s;
}

DesignOptimiserResult optimise_design(const DesignObjectiveOptions& objective, const DeOptions& de,
                                      const DesignBounds& bounds,
                                      const std::vector<DesignVector>& initial) {
  auto to_design = [](const std::vector<double>& x) {
    DesignVector p{};
    std::copy(x.begin(), x.end(), p.begin());
    return p;
  };
  const std::vector<double> lo(bounds.lo.begin(), bounds.lo.end());
  const std::vector<double> hi(bounds.hi.begin(), bounds.hi.end());
  std::vector<std::vector<double>> starts;
  for (const auto& d : initial) starts.emplace_back(d.begin(), d.end());
  DesignOptimiserResult r;
  r.search = differential_evolution(
      [&](const std::vector<double>& x) { return evaluate_design(to_design(x), objective).cost; },
      lo, hi, de, starts);
  r.best = to_design(r.search.best);
  r.score = evaluate_design(r.best, objective);
  return r;
}

DesignVector parameters_from_spec(const GeometrySpec& s) {
  auto expect = [&](int j, double x, double y, bool check_y) {
    const Vec3& q = s.anchors[static_cast<std::size_t>(j)];
    if (std::abs(q.x() - x) > 1e-6 || (check_y && std::abs(q.y() - y) > 1e-6)) {
      throw ConfigError("anchors.Q" + std::to_string(j + 1),
                        "does not follow the 14-parameter reading (docs/model.md §7)");
    }
  };
  for (int j : {0, 2, 4}) {
    expect(j, 350.0, 0.0, false);
    const Vec3& q = s.anchors[static_cast<std::size_t>(j)];
    const Vec3& m = s.anchors[static_cast<std::size_t>(j + 1)];
    if ((m - Vec3(-q.x(), q.y(), q.z())).norm() > 1e-6) {
      throw ConfigError("anchors.Q" + std::to_string(j + 2),
                        "is not the mirror image of Q" + std::to_string(j + 1));
    }
  }
  expect(6, 0.0, 350.0, true);
  expect(7, 0.0, 350.0, true);
  const auto& a = s.anchors;
  const auto& l = s.passive;
  return {a[0].y(), a[0].z(), a[2].y(), a[2].z(), a[4].y(), a[4].z(), a[6].z(),
          a[7].z(), l.l9,     l.l11,    l.l13,    l.l14,    l.l16,    l.l17};
}

}  // namespace cdhd::device
