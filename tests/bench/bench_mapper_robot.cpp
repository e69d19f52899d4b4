// One mapper step and one simulated robot step (the 1 kHz work of cdhd-mapper and
// cdhd-robot-sim without DDS), median of many repetitions.
//
//   build/tests/cdhd_bench_mapper_robot --benchmark_repetitions=5
#include <benchmark/benchmark.h>

#include <cdhd/common/version.hpp>
#include <cdhd/remote/mapper.hpp>
#include <cdhd/remote/robot_sim.hpp>
#include <cmath>

namespace {

namespace msg = cdhd::common::msg;

void BM_MapperStepFollowing(benchmark::State& state) {
  cdhd::remote::MapperConfig c;
  c.align = false;
  cdhd::remote::Mapper mapper(c);
  msg::PoseGrasp master;
  master.buttons = msg::kButtonPresence;
  msg::RobotPose robot;
  msg::RobotWrench wrench;
  wrench.force = {0.5, -0.2, 1.5};
  wrench.jaw_effort = 0.02;
  cdhd::remote::MapperOutput out;
  std::int64_t t = 1000000000;
  int i = 0;
  for (auto _ : state) {
    t += 1000000;
    master.position = {0.01 * std::sin(0.001 * i), 0.0, 0.0};
    master.grasp = 0.3;
    mapper.set_master(master, t);
    mapper.set_robot_pose(robot, t);
    mapper.set_robot_wrench(wrench, t);
    mapper.step(t, out);
    benchmark::DoNotOptimize(out);
    ++i;
  }
}
BENCHMARK(BM_MapperStepFollowing);

void BM_SimRobotUpdateInContact(benchmark::State& state) {
  cdhd::remote::SimRobot robot(cdhd::remote::SimRobotConfig::with_default_scene());
  cdhd::remote::RobotCommand cmd;
  cmd.position = {0.0, 0.0, -0.11};  // pressing into the plane
  cmd.jaw = 0.3;
  cdhd::remote::RobotMeasurement m;
  for (int k = 0; k < 2000; ++k) robot.update(1e-3, &cmd, m);
  int i = 0;
  for (auto _ : state) {
    cmd.position[0] = 0.02 * std::sin(0.002 * i);  // sliding with friction
    robot.update(1e-3, &cmd, m);
    benchmark::DoNotOptimize(m);
    ++i;
  }
}
BENCHMARK(BM_SimRobotUpdateInContact);

}  // namespace

int main(int argc, char** argv) {
  if (cdhd::common::print_version_if_asked(argc, argv, "cdhd_bench_mapper_robot")) return 0;
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
