// Model benchmarks: the real-time solvers against the paper's way (dynamic-size matrices,
// SVD pseudo-inverses, halving force scaling) on the same inputs, in the same run.
//
//   taskset -c 1 build/tests/cdhd_bench_model --benchmark_repetitions=10
//       --benchmark_report_aggregates_only=true
//
// After the run it prints the ratio paper / ours for every pair (from the medians), the full
// cycle today / with the estimator, and the DPK error against the true pose along the
// trajectory for today's warm dpk() and for the estimator.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cdhd/common/version.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <iostream>
#include <limits>
#include <map>
#include <numbers>
#include <random>
#include <vector>

#include "cdhd/device/estimator.hpp"
#include "cdhd/device/model.hpp"
#include "cdhd/device/paper_reference.hpp"

using namespace cdhd::device;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

const Geometry& geometry() {
  static const Geometry g = load_geometry(shipped_config("default.yaml"));
  return g;
}

// A 1 kHz trajectory around the centre: a hand moving at up to ~0.25 m/s and ~1.5 rad/s.
struct Trajectory {
  std::vector<Vec7> p;
  std::vector<Vec8> q;
  std::vector<Vec7> f;
};

const Trajectory& trajectory() {
  static const Trajectory t = [] {
    Trajectory t;
    const Geometry& g = geometry();
    const Vec7 c = centre_pose(g);
    for (int i = 0; i < 4000; ++i) {
      const double s = i * 1e-3;  // seconds
      Vec7 p = c;
      p[0] += 40 * std::sin(2 * std::numbers::pi * 1.0 * s);
      p[1] += 25 * std::sin(2 * std::numbers::pi * 0.7 * s);
      p[2] += 20 * std::cos(2 * std::numbers::pi * 0.9 * s);
      p[3] = 6 * kDeg * std::sin(2 * std::numbers::pi * 0.8 * s);
      p[4] = 6 * kDeg * std::cos(2 * std::numbers::pi * 0.6 * s);
      p[5] = 8 * kDeg * std::sin(2 * std::numbers::pi * 1.1 * s);
      p[6] = 27.5 * kDeg + 7 * kDeg * std::sin(2 * std::numbers::pi * 1.3 * s);
      IpkResult k;
      if (ipk(g, p, k) != Status::kOk) std::abort();
      Vec7 f;
      f << 3 * std::sin(7 * s), 2 * std::cos(5 * s), -1.5, 80 * std::sin(3 * s), 60, -40,
          150 * std::sin(2 * s);
      if (i % 10 == 0) f *= 12.0;  // every tenth wrench is infeasible and must be scaled
      t.p.push_back(p);
      t.q.push_back(k.q);
      t.f.push_back(f);
    }
    return t;
  }();
  return t;
}

void BM_Ipk(benchmark::State& st) {
  const auto& t = trajectory();
  IpkResult k;
  std::size_t i = 0;
  for (auto _ : st) {
    benchmark::DoNotOptimize(ipk(geometry(), t.p[i], k));
    benchmark::DoNotOptimize(k.q);
    i = (i + 1) % t.p.size();
  }
}

// A^T and t0 at a pose (IPK included).
void BM_StaticsNullVector(benchmark::State& st) {
  const auto& t = trajectory();
  StaticsData d;
  std::size_t i = 0;
  for (auto _ : st) {
    benchmark::DoNotOptimize(statics(geometry(), t.p[i], WrenchDefinition::kWholeHand, d));
    benchmark::DoNotOptimize(d.ns.t0);
    i = (i + 1) % t.p.size();
  }
}

void BM_Paper_StaticsNullVector(benchmark::State& st) {
  const auto& t = trajectory();
  std::size_t i = 0;
  for (auto _ : st) {
    const Eigen::MatrixXd at =
        paper::wrench_matrix(geometry(), t.p[i], WrenchDefinition::kWholeHand);
    const Eigen::JacobiSVD<Eigen::MatrixXd> svd(at, Eigen::ComputeFullV);
    Eigen::VectorXd t0 = svd.matrixV().col(17);
    benchmark::DoNotOptimize(t0);
    i = (i + 1) % t.p.size();
  }
}

// Tension distribution given A^T and its null space.
void BM_Distribute(benchmark::State& st) {
  const auto& t = trajectory();
  std::vector<StaticsData> d(200);
  for (std::size_t i = 0; i < d.size(); ++i)
    if (statics(geometry(), t.p[i], WrenchDefinition::kWholeHand, d[i]) != Status::kOk)
      std::abort();
  Tensions out;
  std::size_t i = 0;
  for (auto _ : st) {
    benchmark::DoNotOptimize(distribute(d[i].at, d[i].ns, t.f[i], 0.5, 50.0, out));
    benchmark::DoNotOptimize(out.t);
    i = (i + 1) % d.size();
  }
}

void BM_Paper_Distribute(benchmark::State& st) {
  const auto& t = trajectory();
  std::vector<Eigen::MatrixXd> at(200);
  for (std::size_t i = 0; i < at.size(); ++i)
    at[i] = paper::wrench_matrix(geometry(), t.p[i], WrenchDefinition::kWholeHand);
  std::size_t i = 0;
  for (auto _ : st) {
    auto r = paper::distribute(at[i], Eigen::VectorXd(t.f[i]), 0.5, 50.0);
    benchmark::DoNotOptimize(r.t);
    i = (i + 1) % at.size();
  }
}

// DPK warm-started from the previous cycle's pose along the 1 kHz trajectory.
void BM_DpkWarm(benchmark::State& st) {
  const auto& t = trajectory();
  DpkResult r;
  Vec7 prev = t.p[0];
  std::size_t i = 1, iters = 0, calls = 0, worst = 0;
  for (auto _ : st) {
    benchmark::DoNotOptimize(dpk(geometry(), t.q[i], prev, DpkOptions{}, r));
    prev = r.p;
    iters += r.iterations;
    worst = std::max<std::size_t>(worst, r.iterations);
    ++calls;
    if (++i == t.q.size()) {
      i = 1;
      prev = t.p[0];
    }
  }
  st.counters["iterations"] = double(iters) / double(calls);
  st.counters["worst_iterations"] = double(worst);
}

void BM_Paper_DpkWarm(benchmark::State& st) {
  const auto& t = trajectory();
  Vec7 prev = t.p[0];
  std::size_t i = 1, iters = 0, calls = 0;
  for (auto _ : st) {
    const DpkResult r = paper::dpk(geometry(), t.q[i], prev);
    prev = r.p;
    iters += r.iterations;
    ++calls;
    if (++i == t.q.size()) {
      i = 1;
      prev = t.p[0];
    }
  }
  st.counters["iterations"] = double(iters) / double(calls);
}

// One control cycle: DPK (warm) + statics at the solved pose + tension distribution.
void BM_FullCycle(benchmark::State& st) {
  const auto& t = trajectory();
  DpkResult r;
  StaticsData d;
  Tensions out;
  Vec7 prev = t.p[0];
  std::size_t i = 1;
  for (auto _ : st) {
    benchmark::DoNotOptimize(dpk(geometry(), t.q[i], prev, DpkOptions{}, r));
    benchmark::DoNotOptimize(statics(geometry(), r.p, WrenchDefinition::kWholeHand, d));
    benchmark::DoNotOptimize(distribute(d.at, d.ns, t.f[i], 0.5, 50.0, out));
    prev = r.p;
    if (++i == t.q.size()) {
      i = 1;
      prev = t.p[0];
    }
  }
}

void BM_Paper_FullCycle(benchmark::State& st) {
  const auto& t = trajectory();
  Vec7 prev = t.p[0];
  std::size_t i = 1;
  for (auto _ : st) {
    const DpkResult r = paper::dpk(geometry(), t.q[i], prev);
    const Eigen::MatrixXd at = paper::wrench_matrix(geometry(), r.p, WrenchDefinition::kWholeHand);
    auto tens = paper::distribute(at, Eigen::VectorXd(t.f[i]), 0.5, 50.0);
    benchmark::DoNotOptimize(tens.t);
    prev = r.p;
    if (++i == t.q.size()) {
      i = 1;
      prev = t.p[0];
    }
  }
}

// The estimator runs the trajectory forth and back (a ping-pong, so the lengths stay
// continuous and no cycle is a jump; the two reversals per 8000 cycles are instant velocity
// reversals the prediction does not expect).
std::size_t ping_pong(std::size_t n, std::size_t size) {
  const std::size_t period = 2 * (size - 1);
  const std::size_t k = n % period;
  return k < size ? k : period - k;
}

EncoderSample reading(const Vec8& q, std::size_t n) {
  EncoderSample s;
  s.q = q;
  s.stamp_ns = static_cast<std::int64_t>(n) * 1'000'000;
  s.valid = true;
  return s;
}

// The estimator tracking the trajectory after a cold start outside the timed loop.
struct Tracking {
  PoseEstimator est{geometry(), EstimatorConfig{}};
  std::size_t n = 0;
  Tracking() {
    while (est.update(reading(trajectory().q[0], n)) != EstimateStatus::kOk) ++n;
    ++n;
  }
  EstimateStatus next() {
    const auto& t = trajectory();
    const EstimateStatus s = est.update(reading(t.q[ping_pong(n, t.q.size())], n));
    ++n;
    return s;
  }
};

// Estimator update only (prediction + chord Gauss-Newton + statics at the final iterate).
void BM_EstimatorUpdate(benchmark::State& st) {
  Tracking tr;
  std::size_t iters = 0, calls = 0, bad = 0;
  int worst = 0;
  for (auto _ : st) {
    bad += tr.next() != EstimateStatus::kOk;
    iters += static_cast<std::size_t>(tr.est.dpk().iterations);
    worst = std::max(worst, tr.est.dpk().iterations);
    ++calls;
  }
  st.counters["iterations"] = double(iters) / double(calls);
  st.counters["worst_iterations"] = double(worst);
  st.counters["not_ok"] = double(bad);
}

// One control cycle with the estimator: update + distribute on the statics it computed (no
// second statics()); same wrenches as BM_FullCycle.
void BM_EstimatorFullCycle(benchmark::State& st) {
  const auto& t = trajectory();
  Tracking tr;
  StaticsData d;
  Tensions out;
  std::size_t recomputed = 0;
  for (auto _ : st) {
    const std::size_t i = ping_pong(tr.n, t.q.size());
    benchmark::DoNotOptimize(tr.next());
    const StaticsData* sd = &tr.est.statics();
    if (!tr.est.statics_valid()) {  // never on this trajectory (counted)
      ++recomputed;
      benchmark::DoNotOptimize(statics(geometry(), tr.est.pose(), WrenchDefinition::kWholeHand, d));
      sd = &d;
    }
    benchmark::DoNotOptimize(distribute(sd->at, sd->ns, t.f[i], 0.5, 50.0, out));
    benchmark::DoNotOptimize(out.t);
  }
  st.counters["statics_recomputed"] = double(recomputed);
}

double thread_cpu_us() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e6 * static_cast<double>(ts.tv_sec) + 1e-3 * static_cast<double>(ts.tv_nsec);
}

double sorted_at(const std::vector<double>& v, double q) {
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

// Worst case of the bounded cold start, per single update: wall time (steady_clock) and this
// thread's CPU time, each as max and p99. On a shared VM a single sample can include a
// preemption or a stolen vCPU (milliseconds, in both clocks), so `best_of_3_*` also runs each
// update on two copies of the estimator first and keeps the least CPU time of the three:
// the work of the update itself.
template <typename NextLengths>
void cold_start_updates(benchmark::State& st, NextLengths next_lengths) {
  PoseEstimator est(geometry(), EstimatorConfig{});
  std::vector<double> wall, cpu, best;
  wall.reserve(1 << 20);
  cpu.reserve(1 << 20);
  best.reserve(1 << 20);
  std::size_t n = 0, episodes = 0, converged = 0;
  Vec8 q = next_lengths(true);
  for (auto _ : st) {
    double least = std::numeric_limits<double>::infinity();
    for (int copy = 0; copy < 2; ++copy) {
      st.PauseTiming();
      PoseEstimator twin = est;
      st.ResumeTiming();
      const double b0 = thread_cpu_us();
      benchmark::DoNotOptimize(twin.update(reading(q, n)));
      least = std::min(least, thread_cpu_us() - b0);
    }
    const double c0 = thread_cpu_us();
    const auto t0 = std::chrono::steady_clock::now();
    const EstimateStatus s = est.update(reading(q, n++));
    const auto t1 = std::chrono::steady_clock::now();
    const double c1 = thread_cpu_us();
    if (wall.size() < wall.capacity()) {
      wall.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
      cpu.push_back(c1 - c0);
      best.push_back(std::min(least, c1 - c0));
    }
    if (s != EstimateStatus::kColdStarting) {
      ++episodes;
      converged += s == EstimateStatus::kOk;
      est.reset();
      q = next_lengths(true);
    } else {
      q = next_lengths(false);
    }
  }
  std::sort(wall.begin(), wall.end());
  std::sort(cpu.begin(), cpu.end());
  std::sort(best.begin(), best.end());
  st.counters["wall_max_us"] = wall.back();
  st.counters["wall_p99_us"] = sorted_at(wall, 0.99);
  st.counters["cpu_max_us"] = cpu.back();
  st.counters["cpu_p99_us"] = sorted_at(cpu, 0.99);
  st.counters["best_of_3_max_us"] = best.back();
  st.counters["best_of_3_p99_us"] = sorted_at(best, 0.99);
  st.counters["updates_per_start"] =
      double(wall.size()) / double(std::max<std::size_t>(episodes, 1));
  st.counters["converged"] = double(converged) / double(std::max<std::size_t>(episodes, 1));
  st.counters["worst_iterations"] = double(est.counters().max_iterations);
}

// Random lengths in the range the trajectory uses (±30 mm): inconsistent, the cold start
// runs through every start or its budget and fails.
void BM_ColdStartInconsistentWorstUpdate(benchmark::State& st) {
  const auto& t = trajectory();
  Vec8 lo = t.q[0], hi = t.q[0];
  for (const Vec8& q : t.q) {
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
  }
  std::mt19937 rng(7);
  Vec8 q;
  cold_start_updates(st, [&](bool fresh) {
    if (fresh) {
      for (int j = 0; j < 8; ++j) {
        q[j] = std::uniform_real_distribution<double>(lo[j] - 30, hi[j] + 30)(rng);
      }
    }
    return q;
  });
}

// A lost pose on a normal pose: cold start from a random point of the moving trajectory.
void BM_ColdStartLostPoseWorstUpdate(benchmark::State& st) {
  const auto& t = trajectory();
  std::mt19937 rng(8);
  std::size_t i = 0;
  cold_start_updates(st, [&](bool fresh) {
    i = fresh ? std::uniform_int_distribution<std::size_t>(0, t.q.size() - 200)(rng) : i + 1;
    return t.q[i];
  });
}

// DPK error against the true pose along the trajectory (not timed): today's warm dpk() from
// the previous pose and the estimator, with exact lengths and with 1 µm quantisation.
void print_accuracy() {
  const auto& t = trajectory();
  const Geometry& g = geometry();
  std::printf("\nDPK error against the true pose along the trajectory (%zu cycles):\n", t.q.size());
  std::printf("  %-10s %-12s %14s %14s %14s %14s\n", "lengths", "solver", "pos max (um)",
              "pos rms (um)", "rot max (urad)", "rot rms (urad)");
  for (const double step : {0.0, 1e-3}) {
    const auto quantise = [&](Vec8 q) {
      if (step > 0) q = (q / step).array().round().matrix() * step;
      return q;
    };
    for (int solver = 0; solver < 2; ++solver) {
      PoseEstimator est(g, EstimatorConfig{});
      Vec7 prev = t.p[0];
      double pmax = 0, prms = 0, rmax = 0, rrms = 0;
      std::size_t n = 0, bad = 0;
      for (std::size_t i = 0; i < t.q.size(); ++i) {
        const Vec8 q = quantise(t.q[i]);
        Vec7 p;
        if (solver == 0) {
          DpkResult r;
          bad += dpk(g, q, prev, DpkOptions{}, r) != Status::kOk;
          p = prev = r.p;
        } else {
          EstimateStatus s;
          while ((s = est.update(reading(q, n))) == EstimateStatus::kColdStarting) ++n;
          ++n;
          bad += s != EstimateStatus::kOk;
          p = est.pose();
        }
        const double pe = (p.head<3>() - t.p[i].head<3>()).norm() * 1e3;
        const Mat3 dr = rotation_from_vector(p.segment<3>(3)) *
                        rotation_from_vector(t.p[i].segment<3>(3)).transpose();
        const double re = vector_from_rotation(dr).norm() * 1e6;
        pmax = std::max(pmax, pe);
        rmax = std::max(rmax, re);
        prms += pe * pe;
        rrms += re * re;
      }
      const double cnt = double(t.q.size());
      std::printf("  %-10s %-12s %14.3g %14.3g %14.3g %14.3g%s\n",
                  step > 0 ? "1 um quant" : "exact", solver == 0 ? "dpk() warm" : "estimator", pmax,
                  std::sqrt(prms / cnt), rmax, std::sqrt(rrms / cnt), bad ? "  (failures!)" : "");
    }
  }
}

double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * double(v.size())))];
}

#define CDHD_BENCH(fn)                \
  BENCHMARK(fn)                       \
      ->Unit(benchmark::kMicrosecond) \
      ->ComputeStatistics("p90", [](const std::vector<double>& v) { return percentile(v, 0.9); })

CDHD_BENCH(BM_Ipk);
CDHD_BENCH(BM_StaticsNullVector);
CDHD_BENCH(BM_Paper_StaticsNullVector);
CDHD_BENCH(BM_Distribute);
CDHD_BENCH(BM_Paper_Distribute);
CDHD_BENCH(BM_DpkWarm);
CDHD_BENCH(BM_Paper_DpkWarm);
CDHD_BENCH(BM_FullCycle);
CDHD_BENCH(BM_Paper_FullCycle);
CDHD_BENCH(BM_EstimatorUpdate);
CDHD_BENCH(BM_EstimatorFullCycle);
CDHD_BENCH(BM_ColdStartInconsistentWorstUpdate);
CDHD_BENCH(BM_ColdStartLostPoseWorstUpdate);

// Console output plus, at the end, paper / ours for each pair, from the medians (or the
// single run when there are no repetitions).
class RatioReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const auto& r : runs) {
      const bool median = r.run_type == Run::RT_Aggregate && r.aggregate_name == "median";
      if (!median && r.run_type == Run::RT_Aggregate) continue;
      const std::string name = r.run_name.function_name;
      if (median || !times_.count(name)) times_[name] = r.GetAdjustedRealTime();
    }
  }
  void Finalize() override {
    ConsoleReporter::Finalize();
    std::cout << "\nratio paper's way / ours (median real time):\n";
    for (const auto& [name, t] : times_) {
      if (name.rfind("BM_Paper_", 0) != 0) continue;
      const std::string ours = "BM_" + name.substr(9);
      if (times_.count(ours))
        std::cout << "  " << ours.substr(3) << ": " << t / times_[ours] << "x\n";
    }
    if (times_.count("BM_EstimatorFullCycle")) {
      const double est = times_["BM_EstimatorFullCycle"];
      std::cout << "full cycle with the estimator (median " << est << " us):\n"
                << "  paper's way / estimator: " << times_["BM_Paper_FullCycle"] / est << "x\n"
                << "  today's way (dpk + statics) / estimator: " << times_["BM_FullCycle"] / est
                << "x\n";
    }
  }

 private:
  std::map<std::string, double> times_;
};

}  // namespace

int main(int argc, char** argv) {
  if (cdhd::common::print_version_if_asked(argc, argv, "cdhd_bench_model")) return 0;
  benchmark::Initialize(&argc, argv);
  RatioReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  print_accuracy();
  return 0;
}
