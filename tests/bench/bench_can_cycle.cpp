// The 1 kHz CAN cycle over CAN-over-UDP on loopback against the simulated drives, beside the
// same cycle on SimDevice in the same run:
//
//   cdhd_bench_can_cycle [--seconds S] [--priority P] [benchmark flags]
//
// Each cycle (absolute-time sleeps at 1 kHz): read() = SYNC, wait for the eight TPDOs; compute =
// a warm DPK of the lengths; write() = the eight RPDOs. Prints p50/p99/max of the cycle time and
// of SYNC-to-last-RPDO, and the missed cycles (a TPDO not there within the sync window), for
// both devices. cdhd-drive-sim's drives run on their own thread (poll() wake-ups). Then the
// Google Benchmark of one CAN cycle (no sleeping).
#include <benchmark/benchmark.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "cdhd/common/clock.hpp"
#include "cdhd/common/realtime.hpp"
#include "cdhd/common/sample_stats.hpp"
#include "cdhd/device/can_device.hpp"
#include "cdhd/device/model.hpp"
#include "cdhd/device/sim_device.hpp"

namespace {

using namespace cdhd;

struct Drives {
  std::unique_ptr<device::can::CanBus> bus;
  std::unique_ptr<device::can::DriveSim> sim;
  std::thread thread;
  std::atomic<bool> stop{false};
  Drives(const device::Geometry& g, const device::CanDeviceConfig& c) {
    bus = device::can::open_can_bus("udp-listen://127.0.0.1:0");
    device::can::DriveSimConfig s = device::drive_sim_config(c);
    s.plant.motion = device::SimMotion::kLissajous;
    s.plant.amplitude << 20, 15, 10, 0.05, 0.05, 0.05, 0.05;
    s.plant.frequency_hz << 0.5, 0.4, 0.3, 0.2, 0.25, 0.3, 0.35;
    sim = std::make_unique<device::can::DriveSim>(g, s, *bus);
    thread = std::thread([this] {
      while (!stop.load()) {
        sim->process(common::monotonic_ns());
        bus->wait(1'000'000);
      }
    });
  }
  ~Drives() {
    stop.store(true);
    thread.join();
  }
};

device::CanDeviceConfig can_config() {
  device::CanDeviceConfig c;
  for (int j = 0; j < 8; ++j) {
    c.cables[j].node_id = j + 1;
    c.cables[j].zero_offset_counts = 1000.0 * j;
    c.cables[j].max_torque_mnm = 2000.0;
  }
  c.homing_required = false;
  c.sync_window_s = 0.0005;
  // This shared machine stalls threads for 100+ ms at times: the bench measures the cycle, so the
  // drives' watchdog on the master heartbeat is relaxed from 0.1 s to 2 s here.
  c.drive_heartbeat_timeout_s = 2.0;
  c.drive_consumer_timeout_s = 2.0;
  c.encoder_jump_mm = 0.0;  // stalls of the drive thread here move the plant in bursts
  return c;
}

struct Result {
  std::vector<double> cycle_us;
  std::vector<double> sync_to_rpdo_us;
  std::size_t missed = 0;
  std::size_t cycles = 0;
};

Result run_loop(device::Device& dev, double seconds, device::CanDevice* can) {
  Result r;
  const device::Geometry& g = dev.geometry();
  device::EncoderSample s;
  device::MotorCommand cmd;
  cmd.tension.setConstant(0.5 * (g.t_min() + g.t_max()));
  const std::int64_t period = 1'000'000;
  std::int64_t next = common::monotonic_ns() + period;
  // Power the drives.
  (void)dev.request_activate(next);
  for (int i = 0; i < 2000 && !dev.enabled(); ++i) {
    const std::int64_t now = common::monotonic_ns();
    (void)dev.read(now, s);
    (void)dev.poll(now);
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  device::DpkResult dpk;
  device::DpkOptions opt;
  device::Vec7 guess = device::centre_pose(g);
  const auto n = static_cast<std::size_t>(seconds * 1000.0);
  r.cycle_us.reserve(n);
  r.sync_to_rpdo_us.reserve(n);
  next = common::monotonic_ns() + period;
  for (std::size_t k = 0; k < n; ++k) {
    const timespec ts = common::to_timespec(next);
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
    const std::int64_t t0 = common::monotonic_ns();
    const device::DeviceResult rr = dev.read(t0, s);
    if (rr != device::DeviceResult::kOk || !s.valid) {
      ++r.missed;
      if (r.missed == 1 && can != nullptr) {
        std::printf("first missed cycle %zu: faults 0x%x %s\n", k, can->faults(),
                    can->fault_text().c_str());
      }
    }
    if (s.valid && device::dpk(g, s.q, guess, opt, dpk) == device::Status::kOk && dpk.converged) {
      guess = dpk.p;
    }
    (void)dev.write(cmd);
    (void)dev.poll(t0);
    const std::int64_t t1 = common::monotonic_ns();
    r.cycle_us.push_back(1e-3 * static_cast<double>(t1 - t0));
    if (can != nullptr) {
      r.sync_to_rpdo_us.push_back(1e-3 *
                                  static_cast<double>(can->last_rpdo_ns() - can->last_sync_ns()));
    }
    ++r.cycles;
    next += period;
    const std::int64_t now = common::monotonic_ns();
    if (next < now) next = now + period;  // overrun: skip, not catch up
  }
  if (can != nullptr && can->faults() != 0) {
    std::printf("CAN device faults at the end: %s\n", can->fault_text().c_str());
  }
  if (!dev.enabled())
    std::printf("%s: the drives were not enabled at the end\n", dev.backend_name());
  (void)dev.request_deactivate(common::monotonic_ns());
  return r;
}

void print(const char* name, const Result& r) {
  const common::SampleSummary c = common::summarise_samples(r.cycle_us);
  std::printf("%-22s cycles %zu, missed %zu | cycle time p50 %.1f us, p99 %.1f us, max %.1f us",
              name, r.cycles, r.missed, c.p50, c.p99, c.max);
  if (!r.sync_to_rpdo_us.empty()) {
    const common::SampleSummary l = common::summarise_samples(r.sync_to_rpdo_us);
    std::printf(" | SYNC->last RPDO p50 %.1f us, p99 %.1f us, max %.1f us", l.p50, l.p99, l.max);
  }
  std::printf("\n");
}

void BM_CanCycleUdp(benchmark::State& state) {
  const device::Geometry g = device::load_geometry(device::shipped_config("default.yaml"));
  device::CanDeviceConfig c = can_config();
  Drives drives(g, c);
  c.bus = "udp://127.0.0.1:" + std::to_string(drives.bus->local_port());
  device::CanDevice dev(g, c);
  dev.configure();
  device::EncoderSample s;
  device::MotorCommand cmd;
  cmd.tension.setConstant(10.0);
  for (auto _ : state) {
    const std::int64_t now = common::monotonic_ns();
    benchmark::DoNotOptimize(dev.read(now, s));
    benchmark::DoNotOptimize(dev.write(cmd));
    (void)dev.poll(now);
  }
}
BENCHMARK(BM_CanCycleUdp)->Unit(benchmark::kMicrosecond);

}  // namespace

int main(int argc, char** argv) {
  double seconds = 10.0;
  int priority = 0;
  std::vector<char*> rest;
  for (int i = 0; i < argc; ++i) {
    if (std::strcmp(argv[i], "--seconds") == 0 && i + 1 < argc) {
      seconds = std::atof(argv[++i]);
    } else if (std::strcmp(argv[i], "--priority") == 0 && i + 1 < argc) {
      priority = std::atoi(argv[++i]);
    } else if (std::strcmp(argv[i], "--help") == 0) {
      std::printf("cdhd_bench_can_cycle [--seconds S (10)] [--priority P (0)] [benchmark flags]\n");
      return 0;
    } else {
      rest.push_back(argv[i]);
    }
  }
  if (priority > 0 && common::set_fifo_priority(priority) != 0) {
    std::printf("SCHED_FIFO %d refused: normal scheduling\n", priority);
  }
  const device::Geometry g = device::load_geometry(device::shipped_config("default.yaml"));
  {
    device::CanDeviceConfig c = can_config();
    Drives drives(g, c);
    c.bus = "udp://127.0.0.1:" + std::to_string(drives.bus->local_port());
    device::CanDevice dev(g, c);
    dev.configure();
    std::printf("1 kHz for %.0f s each (loopback UDP, drives on their own thread):\n", seconds);
    const Result can = run_loop(dev, seconds, &dev);
    print("CanDevice (UDP)", can);
  }
  {
    device::SimDeviceConfig sc;
    sc.motion = device::SimMotion::kLissajous;
    sc.amplitude << 20, 15, 10, 0.05, 0.05, 0.05, 0.05;
    sc.frequency_hz << 0.5, 0.4, 0.3, 0.2, 0.25, 0.3, 0.35;
    device::SimDevice sim(g, sc);
    sim.configure();
    const Result r = run_loop(sim, seconds, nullptr);
    print("SimDevice", r);
  }
  int n = static_cast<int>(rest.size());
  benchmark::Initialize(&n, rest.data());
  benchmark::RunSpecifiedBenchmarks();
  return 0;
}
