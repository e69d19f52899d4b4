// Useful-workspace volume (16 corners per point) against resolution, and the design
// objective, on the shipped best design.
#include <benchmark/benchmark.h>

#include <cdhd/common/version.hpp>
#include <numbers>
#include <string>

#include "cdhd/device/design.hpp"
#include "cdhd/device/workspace_model.hpp"

namespace dev = cdhd::device;

namespace {
const dev::Geometry& best() {
  static const dev::Geometry g =
      dev::load_geometry(std::string(CDHD_SOURCE_DIR) + "/deploy/configs/best_design.yaml");
  return g;
}

// Args: subdivisions, tolerance (0.1 mm units), threads.
void BM_UsefulVolume(benchmark::State& state) {
  auto opt = dev::frame_volume_options(best());
  opt.subdivisions = static_cast<int>(state.range(0));
  opt.tolerance = 0.1 * static_cast<double>(state.range(1));
  opt.threads = static_cast<int>(state.range(2));
  for (auto _ : state) {
    const auto r = dev::useful_volume(best(), dev::OrientationRanges{}, opt);
    state.SetLabel("volume " + std::to_string(r.volume) + " mm3, " + std::to_string(r.evaluations) +
                   " point tests");
  }
}
BENCHMARK(BM_UsefulVolume)
    ->Args({4, 20, 2})
    ->Args({6, 20, 2})
    ->Args({8, 5, 2})
    ->Args({12, 5, 1})
    ->Args({12, 5, 2})
    ->Args({16, 5, 2})
    ->Args({24, 5, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_FullWorkspaceTest(benchmark::State& state) {
  dev::Vec7 p = dev::centre_pose(best());
  for (auto _ : state) {
    p[0] += 1e-9;
    benchmark::DoNotOptimize(dev::in_full_workspace(best(), p, dev::WrenchDefinition::kWholeHand));
  }
}
BENCHMARK(BM_FullWorkspaceTest);

void BM_DesignObjective(benchmark::State& state) {
  const auto p = dev::parameters_from_spec(best().spec());
  const auto opt = dev::DesignObjectiveOptions::coarse();
  for (auto _ : state) benchmark::DoNotOptimize(dev::evaluate_design(p, opt).cost);
}
BENCHMARK(BM_DesignObjective)->Unit(benchmark::kMillisecond);
}  // namespace

int main(int argc, char** argv) {
  if (cdhd::common::print_version_if_asked(argc, argv, "cdhd_bench_workspace")) return 0;
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
