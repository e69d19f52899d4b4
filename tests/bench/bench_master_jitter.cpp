// Loop period jitter of the master's loop thread on this machine, and the cost of one
// haptic cycle.
//
//   cdhd_bench_master_jitter [--seconds S] [--rate HZ] [--priority P] [--spin-us U] [benchmark
//   flags]
// Without --spin-us it runs sleep-only and a 100 µs spin tail one after the other.
//
// First runs the real loop thread (SCHED_FIFO when permitted, mlockall, absolute-time
// sleeps) on the simulated device with a moving operator and an in-process force source for
// S seconds (default 10) at HZ (default 1000), and prints period jitter p50/p99/p99.9/max,
// wake-up latency and cycle time. Then runs the Google Benchmark of one full cycle.
#include <benchmark/benchmark.h>

#include <atomic>
#include <cdhd/common/version.hpp>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "cdhd/common/clock.hpp"
#include "cdhd/common/loop_thread.hpp"
#include "cdhd/device/sim_device.hpp"
#include "cdhd/master/haptic_loop.hpp"

namespace {

using namespace cdhd;

device::SimDeviceConfig moving_operator() {
  device::SimDeviceConfig sim;
  sim.motion = device::SimMotion::kLissajous;
  sim.amplitude << 20, 15, 10, 0.05, 0.05, 0.05, 0.05;
  sim.frequency_hz << 0.5, 0.4, 0.3, 0.2, 0.25, 0.3, 0.35;
  sim.noise_mm = 0.0005;
  return sim;
}

master::LoopConfig one_source() {
  master::LoopConfig cfg;
  master::SourceConfig s;
  s.name = "bench";
  s.id = 1;
  cfg.sources.push_back(s);
  return cfg;
}

common::msg::ForceCommand command(std::uint64_t seq, std::uint64_t echo) {
  common::msg::ForceCommand c;
  c.header.seq = seq;
  c.pose_seq = echo;
  c.force = {2.0, -1.0, 1.5};
  c.torque = {0.02, 0.01, 0.0};
  c.grasp_moment = 0.01;
  return c;
}

double us(std::int64_t ns) {
  return 1e-3 * static_cast<double>(ns);
}

/// A loop with one force source and an enable command queued for its first cycle.
std::unique_ptr<master::HapticLoop> enabled_loop(device::SimDevice& sim, master::LocalIo& io) {
  auto loop = std::make_unique<master::HapticLoop>(one_source(), sim, io);
  common::msg::OperatingStateCommand enable;
  enable.command = common::msg::OperatingCommandKind::kEnable;
  (void)loop->commands().push(enable);
  return loop;
}

/// False when the loop never rendered (no cycle ENABLED with the distribution run, or no force
/// accepted): the run then timed a loop that did not do its work.
bool run_jitter(double seconds, double rate, int priority, int spin_us) {
  const device::Geometry g = device::load_geometry(device::shipped_config("default.yaml"));
  device::SimDevice sim(g, moving_operator());
  sim.configure();
  master::LocalIo io;
  auto loop = enabled_loop(sim, io);
  common::RealtimeOptions rt;
  rt.priority = priority;
  rt.spin_us = spin_us;
  const auto cycles = static_cast<std::uint64_t>(seconds * rate);
  common::LoopThread thread(*loop, rate, rt, cycles);

  // A force source thread answering each new pose, as a DDS thread would.
  std::atomic<bool> stop{false};
  std::thread source([&] {
    std::uint64_t seq = 0;
    common::msg::PoseGrasp p;
    while (!stop.load()) {
      if (io.pose.read(p)) io.send_force(0, command(++seq, p.header.seq), common::monotonic_ns());
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
  });
  thread.start();
  const common::RealtimeReport r = thread.realtime();
  thread.join();
  stop = true;
  source.join();

  const common::LoopThreadStats& t = thread.stats();
  std::printf("loop jitter: %.0f Hz for %.1f s, SCHED_FIFO %s (priority %d), mlockall %s\n", rate,
              seconds, r.fifo ? "on" : "REFUSED", priority, r.memory_locked ? "on" : "REFUSED");
  std::printf("  cycles %llu, overruns %llu, skipped periods %llu, final state %s\n",
              static_cast<unsigned long long>(t.cycles),
              static_cast<unsigned long long>(t.overruns),
              static_cast<unsigned long long>(t.skipped_periods),
              std::string(common::msg::to_string(loop->state())).c_str());
  std::printf("  period jitter |T - T0|: p50 %.1f us, p99 %.1f us, p99.9 %.1f us, max %.1f us\n",
              us(t.jitter.percentile(0.5)), us(t.jitter.percentile(0.99)),
              us(t.jitter.percentile(0.999)), us(t.jitter.max()));
  std::printf("  wake-up latency:      p50 %.1f us, p99 %.1f us, max %.1f us\n",
              us(t.latency.percentile(0.5)), us(t.latency.percentile(0.99)), us(t.latency.max()));
  std::printf("  cycle time:           p50 %.1f us, p99 %.1f us, max %.1f us\n",
              us(t.compute.percentile(0.5)), us(t.compute.percentile(0.99)), us(t.compute.max()));
  std::printf("  source: accepted %llu, round trip p50 %.1f us (in-process, thread hand-off)\n",
              static_cast<unsigned long long>(loop->sources().state(0).accepted),
              us(loop->sources().rtt(0).percentile(0.5)));
  // The loop ends DISABLED (the run's duration elapsed): it must have rendered before.
  const std::uint64_t rendered = loop->extremes().rendered_cycles;
  std::printf("  rendered cycles %llu of %llu\n", static_cast<unsigned long long>(rendered),
              static_cast<unsigned long long>(t.cycles));
  if (rendered == 0 || loop->sources().state(0).accepted == 0)
    std::printf("  error: the loop did not render (never ENABLED or no force accepted)\n");
  return rendered > 0 && loop->sources().state(0).accepted > 0;
}

/// One full haptic cycle (read, DPK warm, validate/blend, distribution, motor command) of a
/// loop that renders: configured and activated, the drives powered, ENABLED and the source
/// accepted before the timing starts (else the benchmark stops with an error: a faulted or
/// disabled loop skips most of the cycle and would time the wrong thing). The counter
/// `rendered` is the fraction of timed cycles that ran the distribution in ENABLED.
void BM_HapticCycle(benchmark::State& state) {
  const device::Geometry g = device::load_geometry(device::shipped_config("default.yaml"));
  device::SimDevice sim(g, moving_operator());
  sim.configure();
  master::LocalIo io;
  auto loop = enabled_loop(sim, io);
  std::int64_t now = 1000000000;
  std::uint64_t seq = 0;
  auto cycle = [&] {
    io.send_force(0, command(++seq, loop->pose_seq()), now);
    now += 1000000;
    return loop->step(now);
  };
  loop->activate(now);
  for (int i = 0; i < 1000 && !(loop->state() == common::msg::OperatingStateKind::kEnabled &&
                                loop->sources().state(0).accepted > 0);
       ++i)
    (void)cycle();
  if (loop->state() != common::msg::OperatingStateKind::kEnabled) {
    state.SkipWithError("the loop did not reach ENABLED with the source accepted");
    return;
  }
  const std::uint64_t rendered_before = loop->extremes().rendered_cycles;
  for (auto _ : state) benchmark::DoNotOptimize(cycle());
  state.counters["rendered"] =
      static_cast<double>(loop->extremes().rendered_cycles - rendered_before) /
      static_cast<double>(state.iterations());
}
BENCHMARK(BM_HapticCycle)->Unit(benchmark::kMicrosecond);

}  // namespace

namespace {
// A number option's value: finite and within [lo, hi], or an error naming the option.
bool parse_value(const char* option, const char* text, double lo, double hi, double& out) {
  char* end = nullptr;
  const double v = std::strtod(text, &end);
  if (end == text || *end != '\0' || !std::isfinite(v) || v < lo || v > hi) {
    std::fprintf(stderr, "error: %s: '%s' is not a number in [%g, %g]\n", option, text, lo, hi);
    return false;
  }
  out = v;
  return true;
}
}  // namespace

int main(int argc, char** argv) {
  if (cdhd::common::print_version_if_asked(argc, argv, "cdhd_bench_master_jitter")) return 0;
  double seconds = 10.0;
  double rate = 1000.0;
  double priority = 80;
  double spin_us = -1;  // -1: both, sleep only then 100 µs spin, in the same run
  std::vector<char*> rest{argv[0]};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has_value = i + 1 < argc;
    if (a == "--help" || a == "-h") {
      // Answer without running anything; Google Benchmark then lists its own flags and exits.
      std::printf(
          "usage: %s [--seconds S] [--rate HZ] [--priority P] [--spin-us U] [benchmark flags]\n"
          "  --seconds S   jitter run length per mode (default 10, 0 = benchmark only)\n"
          "  --rate HZ     loop rate (default 1000)\n"
          "  --priority P  SCHED_FIFO priority when permitted (default 80)\n"
          "  --spin-us U   spin tail (µs); default: sleep-only, then a 100 µs tail\n\n",
          argv[0]);
      rest.push_back(argv[i]);
      int n = static_cast<int>(rest.size());
      benchmark::Initialize(&n, rest.data());
      return 0;
    }
    bool ok = true;
    if (a == "--seconds" && has_value) {
      ok = parse_value("--seconds", argv[++i], 0.0, 86400.0, seconds);
    } else if (a == "--rate" && has_value) {
      ok = parse_value("--rate", argv[++i], 1.0, 100000.0, rate);
    } else if (a == "--priority" && has_value) {
      ok = parse_value("--priority", argv[++i], 0.0, 99.0, priority);
    } else if (a == "--spin-us" && has_value) {
      ok = parse_value("--spin-us", argv[++i], 0.0, 1e6, spin_us);
    } else if (a == "--seconds" || a == "--rate" || a == "--priority" || a == "--spin-us") {
      std::fprintf(stderr, "error: %s needs a value\n", a.c_str());
      ok = false;
    } else {
      rest.push_back(argv[i]);
    }
    if (!ok) return 1;
  }
  bool failed = false;
  if (seconds > 0.0) {
    const int spin_tail = static_cast<int>(spin_us);
    for (int spin : spin_us < 0 ? std::vector<int>{0, 100} : std::vector<int>{spin_tail}) {
      if (spin) {
        std::printf("-- sleep, then spin the last %d us\n", spin);
      } else {
        std::printf("-- sleep only\n");
      }
      if (!run_jitter(seconds, rate, static_cast<int>(priority), spin)) failed = true;
    }
  }
  int n = static_cast<int>(rest.size());
  benchmark::Initialize(&n, rest.data());
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return failed ? 1 : 0;
}
