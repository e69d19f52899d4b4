// The 1 kHz CAN cycle over CAN-over-UDP on loopback against the simulated drives, beside the
// same cycle on SimDevice in the same run:
//
//   cdhd_bench_can_cycle [--seconds S] [--priority P] [--cpu N] [--sim-priority P]
//                        [--sim-cpu N] [--spin-us U] [--sim-spin-us U] [benchmark flags]
//
// Each cycle (absolute-time sleeps at 1 kHz): read() = SYNC, wait for the eight TPDOs; compute =
// a warm DPK of the lengths; write() = the eight RPDOs. Prints p50/p99/max of the cycle time and
// of SYNC-to-last-RPDO, and the missed cycles (a TPDO not there within the sync window), for
// both devices, and where the CAN cycle's time goes. The simulated drives run on their own
// thread (DriveSimThread: blocking waits woken by each datagram), real-time like the loop with
// --priority. A stall witness (common/stall_witness.hpp: a SCHED_FIFO 99 thread per CPU
// waking every 1 ms, --witness-priority) records every wake-up more than 1.5 ms late: a missed
// cycle inside such a gap is the machine's stall (a virtual CPU descheduled), not the cycle's.
// Then the Google Benchmark of one CAN cycle (no sleeping).
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <algorithm>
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
#include "cdhd/common/stall_witness.hpp"
#include "cdhd/common/version.hpp"
#include "cdhd/device/can_device.hpp"
#include "cdhd/device/can_drive_sim.hpp"
#include "cdhd/device/model.hpp"
#include "cdhd/device/sim_device.hpp"

namespace {

using namespace cdhd;

struct Options {
  double seconds = 10.0;
  int priority = 0;  // the loop's SCHED_FIFO priority (0: normal)
  // -2: automatic. With --priority > 0 on two or more CPUs the loop runs on the last CPU and
  // the drive simulator on CPU 0, busy-polling 150 us around each due SYNC; else no pinning
  // and no busy-poll.
  int cpu = -2;               // the loop's CPU (-1: not pinned)
  int sim_priority = -1;      // the drive simulator thread's (-1: the loop's)
  int sim_cpu = -2;           // the drive simulator thread's CPU (-1: not pinned)
  double spin_us = -1.0;      // sync_spin_s of the device (-1: its default)
  double sim_spin_us = -2.0;  // the drive simulator's busy-poll around each SYNC (0: none)
  int witness_priority = -1;  // the stall witness's SCHED_FIFO priority (0: none; -1: 99 with rt)

  void resolve() {
    const long cpus = sysconf(_SC_NPROCESSORS_ONLN);
    const bool rt = priority > 0 && cpus >= 2;
    if (cpu == -2) cpu = rt ? static_cast<int>(cpus - 1) : -1;
    if (sim_cpu == -2) sim_cpu = rt ? 0 : -1;
    if (sim_spin_us < -1.0) sim_spin_us = rt ? 150.0 : 0.0;
    if (witness_priority < 0) witness_priority = priority > 0 ? 99 : 0;
  }
};

struct Drives {
  std::unique_ptr<device::can::CanBus> bus;
  std::unique_ptr<device::can::DriveSim> sim;
  std::unique_ptr<device::can::DriveSimThread> thread;
  Drives(const device::Geometry& g, const device::CanDeviceConfig& c, const Options& o) {
    bus = device::can::open_can_bus("udp-listen://127.0.0.1:0");
    device::can::DriveSimConfig s = device::drive_sim_config(c);
    s.plant.motion = device::SimMotion::kLissajous;
    s.plant.amplitude << 20, 15, 10, 0.05, 0.05, 0.05, 0.05;
    s.plant.frequency_hz << 0.5, 0.4, 0.3, 0.2, 0.25, 0.3, 0.35;
    sim = std::make_unique<device::can::DriveSim>(g, s, *bus);
    device::can::DriveSimThreadOptions t;
    t.realtime.priority = o.sim_priority >= 0 ? o.sim_priority : o.priority;
    t.realtime.lock_memory = t.realtime.priority > 0;
    t.realtime.cpu = o.sim_cpu;
    t.spin_ns = static_cast<std::int64_t>(o.sim_spin_us * 1e3);
    thread = std::make_unique<device::can::DriveSimThread>(*sim, *bus, t);
    const std::string why = thread->refusals();
    std::printf("drive simulator thread: busy-poll +-%.0f us around each SYNC, CPU %d, %s%s\n",
                o.sim_spin_us, o.sim_cpu,
                t.realtime.priority > 0
                    ? ("SCHED_FIFO " + std::to_string(t.realtime.priority)).c_str()
                    : "SCHED_OTHER",
                why.empty() ? "" : (" (" + why + ")").c_str());
  }
};

device::CanDeviceConfig can_config(const Options& o) {
  device::CanDeviceConfig c;
  if (o.spin_us >= 0.0) c.sync_spin_s = 1e-6 * o.spin_us;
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
  // Where a CAN cycle's time goes (cycles with all eight TPDOs): SYNC send -> the simulator
  // received it (sendto, loopback, wake-up), -> its TPDO datagram sent (decode, plant, encode),
  // -> the master had all eight (loopback, receive), -> the last RPDO sent (DPK, RPDOs).
  std::vector<double> up_us, sim_us, down_us, rest_us;
  std::size_t missed = 0;
  std::size_t cycles = 0;
  std::vector<std::int64_t> missed_at;  // monotonic_ns() of each missed cycle's start
};

Result run_loop(device::Device& dev, double seconds, device::CanDevice* can,
                const device::can::DriveSim* sim) {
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
  r.missed_at.reserve(n);
  next = common::monotonic_ns() + period;
  for (std::size_t k = 0; k < n; ++k) {
    const timespec ts = common::to_timespec(next);
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
    const std::int64_t t0 = common::monotonic_ns();
    const device::DeviceResult rr = dev.read(t0, s);
    if (rr != device::DeviceResult::kOk || !s.valid) {
      ++r.missed;
      r.missed_at.push_back(t0);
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
      const std::int64_t sync = can->last_sync_ns();
      r.sync_to_rpdo_us.push_back(1e-3 * static_cast<double>(can->last_rpdo_ns() - sync));
      const std::int64_t rx = sim != nullptr ? sim->last_sync_rx_ns() : 0;
      const std::int64_t answer = sim != nullptr ? sim->last_answer_ns() : 0;
      const std::int64_t tpdos = can->last_tpdos_ns();
      if (rx >= sync && answer >= rx && tpdos >= answer) {
        r.up_us.push_back(1e-3 * static_cast<double>(rx - sync));
        r.sim_us.push_back(1e-3 * static_cast<double>(answer - rx));
        r.down_us.push_back(1e-3 * static_cast<double>(tpdos - answer));
        r.rest_us.push_back(1e-3 * static_cast<double>(can->last_rpdo_ns() - tpdos));
      }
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

void print(const char* name, const Result& r, const common::StallWitness* witness) {
  const common::SampleSummary c = common::summarise_samples(r.cycle_us);
  std::printf("%-22s cycles %zu, missed %zu | cycle time p50 %.1f us, p99 %.1f us, max %.1f us",
              name, r.cycles, r.missed, c.p50, c.p99, c.max);
  if (!r.sync_to_rpdo_us.empty()) {
    const common::SampleSummary l = common::summarise_samples(r.sync_to_rpdo_us);
    std::printf(" | SYNC->last RPDO p50 %.1f us, p99 %.1f us, max %.1f us", l.p50, l.p99, l.max);
  }
  std::printf("\n");
  const auto part = [](const char* what, const std::vector<double>& v) {
    if (v.empty()) return;
    const common::SampleSummary x = common::summarise_samples(v);
    std::printf("  %-44s p50 %6.1f us, p99 %6.1f us, max %7.1f us\n", what, x.p50, x.p99, x.max);
  };
  part("SYNC sent -> simulator received it", r.up_us);
  part("simulator: SYNC -> TPDO datagram sent", r.sim_us);
  part("TPDO datagram sent -> master had all 8", r.down_us);
  part("all TPDOs -> last RPDO sent (DPK, RPDOs)", r.rest_us);
  if (witness != nullptr && r.missed > 0) {
    // A missed cycle is the machine's when a witness thread was stalled around it (from the
    // SYNC window before it to just after it).
    const std::vector<common::StallWitness::Gap> gaps = witness->gaps();
    std::size_t in_gap = 0;
    for (const std::int64_t t : r.missed_at) {
      in_gap += std::any_of(gaps.begin(), gaps.end(), [&](const common::StallWitness::Gap& g) {
        return g.to_ns >= t - 1'500'000 && g.from_ns <= t + 500'000;
      });
    }
    std::printf("  missed cycles inside a machine stall (the witness stalled too): %zu of %zu\n",
                in_gap, r.missed);
  }
}

/// The stall witness's gaps so far, in one line.
void print_witness(const common::StallWitness& w, std::size_t already) {
  const std::vector<common::StallWitness::Gap> gaps = w.gaps();
  double largest = 0.0;
  for (std::size_t i = already; i < gaps.size(); ++i)
    largest = std::max(largest, 1e-3 * static_cast<double>(gaps[i].to_ns - gaps[i].from_ns));
  std::printf(
      "  stall witness (%s, %d CPUs): %zu wake-up(s) more than 1.5 ms late, largest %.0f us\n",
      w.fifo() ? "SCHED_FIFO" : "not SCHED_FIFO: starved by load, not a witness", w.threads(),
      gaps.size() - already, largest);
}

void BM_CanCycleUdp(benchmark::State& state) {
  const device::Geometry g = device::load_geometry(device::shipped_config("default.yaml"));
  Options o;
  o.resolve();  // normal scheduling: not pinned, no busy-poll
  device::CanDeviceConfig c = can_config(o);
  Drives drives(g, c, o);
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
  if (cdhd::common::print_version_if_asked(argc, argv, "cdhd_bench_can_cycle")) return 0;
  Options o;
  std::vector<char*> rest;
  for (int i = 0; i < argc; ++i) {
    const auto next = [&] { return i + 1 < argc ? argv[++i] : argv[i]; };
    if (std::strcmp(argv[i], "--seconds") == 0 && i + 1 < argc) {
      o.seconds = std::atof(next());
    } else if (std::strcmp(argv[i], "--priority") == 0 && i + 1 < argc) {
      o.priority = std::atoi(next());
    } else if (std::strcmp(argv[i], "--cpu") == 0 && i + 1 < argc) {
      o.cpu = std::atoi(next());
    } else if (std::strcmp(argv[i], "--sim-priority") == 0 && i + 1 < argc) {
      o.sim_priority = std::atoi(next());
    } else if (std::strcmp(argv[i], "--sim-cpu") == 0 && i + 1 < argc) {
      o.sim_cpu = std::atoi(next());
    } else if (std::strcmp(argv[i], "--spin-us") == 0 && i + 1 < argc) {
      o.spin_us = std::atof(next());
    } else if (std::strcmp(argv[i], "--sim-spin-us") == 0 && i + 1 < argc) {
      o.sim_spin_us = std::atof(next());
    } else if (std::strcmp(argv[i], "--witness-priority") == 0 && i + 1 < argc) {
      o.witness_priority = std::atoi(next());
    } else if (std::strcmp(argv[i], "--help") == 0) {
      std::printf(
          "cdhd_bench_can_cycle [--seconds S (10)] [--priority P (0: SCHED_OTHER)] [--cpu N]\n"
          "                     [--sim-priority P (the loop's)] [--sim-cpu N] [--spin-us U]\n"
          "                     [--sim-spin-us U] [--witness-priority P] [benchmark flags]\n"
          "The 1 kHz CAN cycle over UDP loopback against the drive simulator's thread, then the\n"
          "same loop on SimDevice; --priority/--cpu: the loop thread's SCHED_FIFO priority and\n"
          "CPU, --sim-priority/--sim-cpu: the drive simulator thread's; --spin-us: busy-poll\n"
          "this long for the TPDOs, then block until the window ends (default: the device's);\n"
          "--sim-spin-us: the simulator busy-polls this long before and after each due SYNC.\n"
          "Defaults with --priority > 0 on 2+ CPUs: --cpu LAST --sim-cpu 0 --sim-spin-us 150\n"
          "(else not pinned, no busy-poll); -1 / 0 turn them off. --witness-priority: the stall\n"
          "witness's SCHED_FIFO priority (default 99 with --priority > 0, else 0: none).\n");
      return 0;
    } else {
      rest.push_back(argv[i]);
    }
  }
  o.resolve();
  common::RealtimeOptions rt;
  rt.priority = o.priority;
  rt.lock_memory = o.priority > 0;
  rt.cpu = o.cpu;
  const common::RealtimeReport rep = common::apply_realtime(rt);
  const std::string why = common::describe_refusals(rt, rep);
  std::printf("loop thread: %s%s%s\n",
              o.priority > 0 ? ("SCHED_FIFO " + std::to_string(o.priority)).c_str() : "SCHED_OTHER",
              o.cpu >= 0 ? (", CPU " + std::to_string(o.cpu)).c_str() : "",
              why.empty() ? "" : (" (" + why + ")").c_str());
  double load[3] = {0, 0, 0};
  if (getloadavg(load, 3) == 3)
    std::printf("load average %.2f %.2f %.2f\n", load[0], load[1], load[2]);
  const device::Geometry g = device::load_geometry(device::shipped_config("default.yaml"));
  std::unique_ptr<common::StallWitness> witness;
  if (o.witness_priority > 0) {
    common::StallWitness::Options wo;
    wo.threshold_ns = 1'500'000;
    wo.priority = o.witness_priority;
    witness = std::make_unique<common::StallWitness>(wo);
  }
  std::size_t gaps_before = 0;
  {
    device::CanDeviceConfig c = can_config(o);
    Drives drives(g, c, o);
    std::printf("sync window %.0f us, busy-polled for the first %.0f us, then ppoll\n",
                1e6 * c.sync_window_s, 1e6 * std::min(c.sync_spin_s, c.sync_window_s));
    c.bus = "udp://127.0.0.1:" + std::to_string(drives.bus->local_port());
    device::CanDevice dev(g, c);
    dev.configure();
    std::printf("1 kHz for %.0f s each (loopback UDP, drives on their own thread):\n", o.seconds);
    const Result can = run_loop(dev, o.seconds, &dev, drives.sim.get());
    print("CanDevice (UDP)", can, witness.get());
    if (witness) {
      print_witness(*witness, 0);
      gaps_before = witness->gaps().size();
    }
  }
  {
    device::SimDeviceConfig sc;
    sc.motion = device::SimMotion::kLissajous;
    sc.amplitude << 20, 15, 10, 0.05, 0.05, 0.05, 0.05;
    sc.frequency_hz << 0.5, 0.4, 0.3, 0.2, 0.25, 0.3, 0.35;
    device::SimDevice sim(g, sc);
    sim.configure();
    const Result r = run_loop(sim, o.seconds, nullptr, nullptr);
    print("SimDevice", r, witness.get());
    if (witness) {
      print_witness(*witness, gaps_before);
      witness->stop();
    }
  }
  if (getloadavg(load, 3) == 3)
    std::printf("load average %.2f %.2f %.2f\n", load[0], load[1], load[2]);
  int n = static_cast<int>(rest.size());
  benchmark::Initialize(&n, rest.data());
  benchmark::RunSpecifiedBenchmarks();
  return 0;
}
