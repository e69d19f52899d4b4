// One rendering step of the virtual environment (three god-object proxies and the wrench
// map): against primitives, against a 10,000-triangle mesh, and against the shipped scene.
// The hand moves on a closed path that keeps all three points in contact (sliding, with
// friction). Every step is timed on its own: counters p50_us, p99_us, max_us.
//   build/tests/cdhd_bench_virtual_env
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cdhd/common/version.hpp>
#include <cdhd/device/geometry.hpp>
#include <cdhd/remote/virtual_env.hpp>
#include <chrono>
#include <cmath>
#include <numbers>
#include <vector>

namespace {

using cdhd::remote::HandPose;
using cdhd::remote::HandRenderer;
using cdhd::remote::Material;
using cdhd::remote::Scene;
using cdhd::remote::SceneObject;
using cdhd::remote::ShapeKind;
using cdhd::remote::TriangleMesh;
using cdhd::remote::Vec3;

constexpr double kPi = std::numbers::pi;

cdhd::device::Geometry geometry() {
  return cdhd::device::load_geometry(CDHD_SOURCE_DIR "/deploy/configs/default.yaml");
}

// A wavy sheet of nx x ny cells (2 triangles each) over `size`, in the xy plane.
std::shared_ptr<const TriangleMesh> sheet(int nx, int ny, double size) {
  std::vector<Vec3> v;
  std::vector<TriangleMesh::Triangle> t;
  for (int j = 0; j <= ny; ++j) {
    for (int i = 0; i <= nx; ++i) {
      const double x = -size / 2 + size * i / nx;
      const double y = -size / 2 + size * j / ny;
      v.emplace_back(x, y, 0.001 * std::sin(2 * kPi * x / 0.04) * std::cos(2 * kPi * y / 0.04));
    }
  }
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const auto a = static_cast<std::uint32_t>(j * (nx + 1) + i);
      const auto row = static_cast<std::uint32_t>(nx + 1);
      t.push_back({a, a + 1, a + row + 1});
      t.push_back({a, a + row + 1, a + row});
    }
  }
  return TriangleMesh::make(std::move(v), t, "sheet");
}

Material material() {
  return Material{.name = "bench",
                  .stiffness = 800.0,
                  .damping = 1.5,
                  .static_friction = 0.4,
                  .dynamic_friction = 0.3};
}

// The hand presses 2 mm into the surface z = z0 (the fingertips at about the same height)
// and circles 10 mm around the workspace centre while the grasp opens and closes.
HandPose pose_at(int k, double z0) {
  const double a = 2 * kPi * k / 2000.0;
  HandPose h;
  h.x = Vec3(0.010 * std::cos(a), -0.040 + 0.010 * std::sin(a), z0 - 0.002);
  h.rho = (27.5 + 3.0 * std::sin(3 * a)) * kPi / 180.0;
  h.v = Vec3(-0.010 * std::sin(a), 0.010 * std::cos(a), 0.0) * (2 * kPi / 2.0);
  return h;
}

void run(benchmark::State& state, const Scene& scene, double z0) {
  const cdhd::device::Geometry g = geometry();
  HandRenderer renderer(scene, g);
  std::vector<double> us;
  us.reserve(1 << 20);
  int k = 0;
  std::uint64_t contacts = 0, steps = 0;
  // Come down into contact from 10 mm above first (a proxy that starts inside feels nothing).
  for (int i = 0; i <= 200; ++i) {
    HandPose h = pose_at(0, z0);
    h.x.z() += 0.012 * (1.0 - i / 200.0);
    renderer.render(h);
  }
  for (auto _ : state) {
    const HandPose h = pose_at(k++, z0);
    const auto t0 = std::chrono::steady_clock::now();
    const auto& c = renderer.render(h);
    const auto t1 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(c.wrench);
    contacts += static_cast<std::uint64_t>(c.contacts);
    ++steps;
    if (us.size() < us.capacity()) {
      us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    }
  }
  std::sort(us.begin(), us.end());
  if (!us.empty()) {
    state.counters["p50_us"] = us[us.size() / 2];
    state.counters["p99_us"] =
        us[static_cast<std::size_t>(0.99 * static_cast<double>(us.size() - 1))];
    state.counters["max_us"] = us.back();
  }
  state.counters["contacts_per_step"] =
      static_cast<double>(contacts) / static_cast<double>(std::max<std::uint64_t>(1, steps));
  state.counters["triangles"] = static_cast<double>(scene.triangle_count());
}

void BM_RenderStepPrimitives(benchmark::State& state) {
  Scene s;
  s.materials.push_back(material());
  auto add = [&](SceneObject o) {
    o.id = static_cast<std::uint32_t>(s.objects.size() + 1);
    o.update_bounds();
    s.objects.push_back(std::move(o));
  };
  SceneObject plane;
  plane.shape = ShapeKind::kPlane;
  plane.position = Vec3(0, 0, -0.010);
  add(plane);
  SceneObject sphere;
  sphere.shape = ShapeKind::kSphere;
  sphere.radius = 0.01;
  sphere.position = Vec3(0.0, 0.03, 0.005);
  add(sphere);
  SceneObject box;
  box.shape = ShapeKind::kBox;
  box.half_extents = Vec3(0.01, 0.01, 0.01);
  box.position = Vec3(-0.06, 0.02, 0.0);
  add(box);
  SceneObject capsule;
  capsule.shape = ShapeKind::kCapsule;
  capsule.radius = 0.006;
  capsule.half_length = 0.03;
  capsule.position = Vec3(0.0, -0.04, 0.02);
  add(capsule);
  run(state, s, -0.010);
}
BENCHMARK(BM_RenderStepPrimitives)->Unit(benchmark::kMicrosecond);

void BM_RenderStepMesh10k(benchmark::State& state) {
  Scene s;
  s.materials.push_back(material());
  SceneObject o;
  o.shape = ShapeKind::kMesh;
  o.mesh = sheet(100, 50, 0.2);  // 10,000 triangles, 2 x 4 mm cells
  o.position = Vec3(0.0, -0.01, -0.010);
  o.id = 1;
  o.update_bounds();
  s.objects.push_back(o);
  run(state, s, -0.010);
}
BENCHMARK(BM_RenderStepMesh10k)->Unit(benchmark::kMicrosecond);

void BM_RenderStepShippedScene(benchmark::State& state) {
  const Scene s = cdhd::remote::load_scene(CDHD_SOURCE_DIR "/deploy/scenes/default.yaml");
  run(state, s, -0.0175);
}
BENCHMARK(BM_RenderStepShippedScene)->Unit(benchmark::kMicrosecond);

}  // namespace

int main(int argc, char** argv) {
  if (cdhd::common::print_version_if_asked(argc, argv, "cdhd_bench_virtual_env")) return 0;
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
