// Model benchmarks: the real-time solvers against the paper's way (dynamic-size matrices,
// SVD pseudo-inverses, halving force scaling) on the same inputs, in the same run.
//
//   taskset -c 1 build/tests/cdhd_bench_model --benchmark_repetitions=10
//       --benchmark_report_aggregates_only=true
//
// After the run it prints the ratio paper / ours for every pair (from the medians).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <map>
#include <numbers>
#include <vector>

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
    const Eigen::MatrixXd at = paper::wrench_matrix(geometry(), t.p[i], WrenchDefinition::kWholeHand);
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
    if (statics(geometry(), t.p[i], WrenchDefinition::kWholeHand, d[i]) != Status::kOk) std::abort();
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

double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * double(v.size())))];
}

#define CDHD_BENCH(fn)                                                                         \
  BENCHMARK(fn)->Unit(benchmark::kMicrosecond)->ComputeStatistics("p90", [](const std::vector<double>& v) { \
    return percentile(v, 0.9);                                                                 \
  })

CDHD_BENCH(BM_Ipk);
CDHD_BENCH(BM_StaticsNullVector);
CDHD_BENCH(BM_Paper_StaticsNullVector);
CDHD_BENCH(BM_Distribute);
CDHD_BENCH(BM_Paper_Distribute);
CDHD_BENCH(BM_DpkWarm);
CDHD_BENCH(BM_Paper_DpkWarm);
CDHD_BENCH(BM_FullCycle);
CDHD_BENCH(BM_Paper_FullCycle);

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
      if (times_.count(ours)) std::cout << "  " << ours.substr(3) << ": " << t / times_[ours] << "x\n";
    }
  }

 private:
  std::map<std::string, double> times_;
};

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  RatioReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  return 0;
}
