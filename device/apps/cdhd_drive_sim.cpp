// `cdhd-drive-sim`: eight simulated CiA 402 motor drives on a CAN-over-UDP bus (docs/can.md),
// the hardware double `cdhd-master --device can:udp://HOST:PORT` drives. The plant is the
// simulated device's (scripted operator hand, IPK cable lengths, encoder counts, first-order
// torque). Faults switch on from the command line or a schedule file. It prints one JSON status
// line per --status-period and a final JSON summary (also to --summary-file).
#include <yaml-cpp/yaml.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "cdhd/common/app.hpp"
#include "cdhd/common/clock.hpp"
#include "cdhd/common/realtime.hpp"
#include "cdhd/common/signals.hpp"
#include "cdhd/common/version.hpp"
#include "cdhd/device/can_bus.hpp"
#include "cdhd/device/can_device.hpp"
#include "cdhd/device/can_drive_sim.hpp"

namespace {

using cdhd::common::ConfigError;
using cdhd::device::can::DriveSim;

/// "AT:KIND[:ARG[:ARG2]]": a fault switched at AT seconds after start.
struct FaultEvent {
  double at_s = 0.0;
  std::string kind;
  std::vector<std::string> args;
  std::string text;
};

FaultEvent parse_fault(const std::string& spec) {
  std::vector<std::string> parts;
  std::stringstream ss(spec);
  std::string p;
  while (std::getline(ss, p, ':')) parts.push_back(p);
  if (parts.size() < 2) throw ConfigError("--fault", "'" + spec + "': expected AT:KIND[:ARGS]");
  FaultEvent e;
  e.text = spec;
  try {
    e.at_s = std::stod(parts[0]);
  } catch (...) {
    throw ConfigError("--fault", "'" + spec + "': AT must be a number of seconds");
  }
  if (!(e.at_s >= 0.0 && e.at_s < 1e6))
    throw ConfigError("--fault", "'" + spec + "': AT out of range");
  e.kind = parts[1];
  e.args.assign(parts.begin() + 2, parts.end());
  static const char* kinds[] = {"drop_tpdo",    "delay_tpdo",  "bus_off",        "bus_restart",
                                "encoder_jump", "drive_fault", "heartbeat_stop", "sdo_abort",
                                "sdo_silent",   "clear"};
  bool ok = false;
  for (const char* k : kinds) ok = ok || e.kind == k;
  if (!ok) throw ConfigError("--fault", "'" + spec + "': unknown kind '" + e.kind + "'");
  return e;
}

long arg(const FaultEvent& e, std::size_t i, long def) {
  if (i >= e.args.size() || e.args[i].empty()) return def;
  try {
    return std::stol(e.args[i], nullptr, 0);
  } catch (...) {
    throw ConfigError("--fault", "'" + e.text + "': argument '" + e.args[i] + "' is not a number");
  }
}

void apply(DriveSim& sim, const FaultEvent& e) {
  if (e.kind == "drop_tpdo") sim.set_drop_tpdo(static_cast<std::uint8_t>(arg(e, 0, 0xFF)));
  if (e.kind == "delay_tpdo") sim.set_tpdo_delay(static_cast<int>(arg(e, 0, 1)));
  if (e.kind == "bus_off") sim.set_bus_off(true);
  if (e.kind == "bus_restart") sim.set_bus_off(false);
  if (e.kind == "encoder_jump")
    sim.add_encoder_jump(static_cast<int>(arg(e, 0, 1)) - 1,
                         static_cast<std::int32_t>(arg(e, 1, 10000)));
  if (e.kind == "drive_fault") {
    sim.inject_drive_fault(static_cast<int>(arg(e, 0, 1)) - 1,
                           static_cast<std::uint16_t>(arg(e, 1, 0x2310)), arg(e, 2, 0) != 0);
  }
  if (e.kind == "heartbeat_stop")
    sim.set_heartbeat_stopped(static_cast<std::uint8_t>(arg(e, 0, 0xFF)));
  if (e.kind == "sdo_abort") {
    sim.set_sdo_abort(static_cast<std::uint16_t>(arg(e, 0, 0)),
                      static_cast<std::uint32_t>(arg(e, 1, 0x08000000)));
  }
  if (e.kind == "sdo_silent") sim.set_sdo_silent(arg(e, 0, 1) != 0);
  if (e.kind == "clear") {
    sim.set_drop_tpdo(0);
    sim.set_tpdo_delay(0);
    sim.set_heartbeat_stopped(0);
    sim.set_sdo_abort(0, 0);
    sim.set_sdo_silent(false);
    sim.clear_fault_causes();
  }
}

/// The top-level keys of the master's config (master/src/config.cpp, master_schema): the drive
/// simulator reads device.can and device.geometry of that file; the master checks the others.
/// Any other top-level key is a ConfigError naming it (with the nearest valid key).
void check_top_level_keys(const YAML::Node& root, const std::string& path) {
  static const std::vector<std::string> kKeys = {"loop",    "realtime", "device",         "dds",
                                                 "sources", "budgets",  "enable_on_start"};
  if (!root.IsMap()) throw ConfigError(path, "not a YAML mapping (the master's config)");
  for (const auto& kv : root) {
    const std::string key = kv.first.as<std::string>();
    if (std::find(kKeys.begin(), kKeys.end(), key) != kKeys.end()) continue;
    const std::string near = cdhd::common::nearest_name(key, kKeys);
    throw ConfigError(key, "unknown key in " + path +
                               (near.empty() ? "" : " (did you mean '" + near + "'?)") +
                               "; the master's config has: loop, realtime, device, dds, sources, "
                               "budgets, enable_on_start");
  }
}

/// The command line.
struct Options {
  std::string listen = "127.0.0.1:47000";
  std::string config_path;
  std::string geometry = "default.yaml";
  double status_period_s = 0.5;
  std::string log_file;
  std::string schedule_file;
  std::vector<std::string> faults;
  bool exit_after_reaction = false;
  std::string motion = "hold";
  cdhd::common::RealtimeOptions realtime{
      .priority = 0, .lock_memory = false, .spin_us = 0, .cpu = -1, .isolate_cpu = false};
  double spin_us = 0.0;
};

void add_options(cdhd::common::App& startup, Options& o) {
  CLI::App& app = startup.cli();
  app.add_option("--listen", o.listen, "HOST:PORT of the UDP bus (the master: can:udp://HOST:PORT)")
      ->capture_default_str();
  app.add_option("--config", o.config_path,
                 "YAML with the master's device.can section (node ids, scaling, zero offsets); "
                 "default: the device.can defaults")
      ->check(CLI::ExistingFile);
  app.add_option("--geometry", o.geometry, "device geometry YAML or shipped config name")
      ->capture_default_str();
  app.add_option("--motion", o.motion, "the operator's hand: hold (docking pose) or lissajous")
      ->check(CLI::IsMember({"hold", "lissajous"}))
      ->capture_default_str();
  startup.add_duration();
  app.add_option("--status-period", o.status_period_s,
                 "seconds between JSON status lines (0: none)")
      ->check(CLI::Range(0.0, 3600.0))
      ->capture_default_str();
  startup.add_summary_file("also write the final JSON summary here");
  app.add_option("--log", o.log_file, "candump -l bus log of every frame the drives see and send");
  app.add_option("--fault", o.faults,
                 "AT:KIND[:ARGS] (repeatable): drop_tpdo[:MASK], delay_tpdo[:SYNCS], bus_off, "
                 "bus_restart, encoder_jump:CABLE:COUNTS, drive_fault:DRIVE[:CODE[:PERSISTENT]], "
                 "heartbeat_stop[:MASK], sdo_abort[:INDEX[:CODE]], sdo_silent[:0|1], clear");
  app.add_option("--fault-schedule", o.schedule_file,
                 "a file of --fault specs, one per line (#: comment)")
      ->check(CLI::ExistingFile);
  app.add_option("--priority", o.realtime.priority,
                 "SCHED_FIFO priority of the drives' thread (0: normal scheduling); on a loaded "
                 "machine the drives answer SYNC in time only when real-time like the master")
      ->check(CLI::Range(0, 99))
      ->capture_default_str();
  app.add_option("--cpu", o.realtime.cpu, "pin the drives' thread to this CPU (-1: not pinned)")
      ->check(CLI::Range(-1, 1023))
      ->capture_default_str();
  app.add_flag("--lock-memory", o.realtime.lock_memory, "mlockall the process (no page faults)");
  app.add_option("--spin-us", o.spin_us,
                 "busy-poll this long before and after each due SYNC (the master's period_s "
                 "after the last) instead of waking on the datagram (0: block only)")
      ->check(CLI::Range(0.0, 500.0))
      ->capture_default_str();
  app.add_flag("--exit-after-reaction", o.exit_after_reaction,
               "exit once every drive lost the master's heartbeat and powered off");
}

/// The --fault specs and the --fault-schedule file's, in time order.
std::vector<FaultEvent> load_schedule(const Options& o) {
  std::vector<FaultEvent> schedule;
  for (const std::string& f : o.faults) schedule.push_back(parse_fault(f));
  if (!o.schedule_file.empty()) {
    std::ifstream in(o.schedule_file);
    std::string line;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#') continue;
      schedule.push_back(parse_fault(line));
    }
  }
  std::stable_sort(schedule.begin(), schedule.end(),
                   [](const FaultEvent& a, const FaultEvent& b) { return a.at_s < b.at_s; });
  return schedule;
}

/// The device.can section of --config (null: the defaults); its device.geometry replaces the
/// default --geometry.
YAML::Node load_can_section(Options& o) {
  YAML::Node section;
  if (o.config_path.empty()) return section;
  YAML::Node root;
  try {
    root = YAML::LoadFile(o.config_path);
  } catch (const YAML::Exception& e) {
    throw ConfigError(o.config_path, std::string("not valid YAML: ") + e.what());
  }
  check_top_level_keys(root, o.config_path);
  if (root["device"] && root["device"]["can"]) section = root["device"]["can"];
  if (root["device"] && root["device"]["geometry"] && o.geometry == "default.yaml") {
    o.geometry = root["device"]["geometry"].as<std::string>();
  }
  return section;
}

/// Every drive lost the master's heartbeat and powered off (or is in Fault).
bool reacted(const DriveSim& sim) {
  for (int j = 0; j < 8; ++j) {
    const auto s = sim.status(j);
    if (!s.heartbeat_lost ||
        (s.power_off_ns == 0 && s.state != cdhd::device::canopen::cia402::State::kFault)) {
      return false;
    }
  }
  return true;
}

void go_realtime(const cdhd::common::RealtimeOptions& realtime) {
  const cdhd::common::RealtimeReport rt = cdhd::common::apply_realtime(realtime);
  if (const std::string why = cdhd::common::describe_refusals(realtime, rt); !why.empty()) {
    std::fprintf(stderr, "cdhd-drive-sim: %s\n", why.c_str());
  } else if (realtime.priority > 0 || realtime.cpu >= 0) {
    std::fprintf(stderr, "cdhd-drive-sim: SCHED_FIFO %d, CPU %d\n", realtime.priority,
                 realtime.cpu);
  }
}

/// Runs the drives until --duration, --exit-after-reaction or a termination signal: the
/// scheduled faults at their time, a status line per --status-period.
void run_drives(DriveSim& sim, cdhd::device::can::CanBus& bus, const Options& o,
                const std::vector<FaultEvent>& schedule, std::int64_t period_ns, double duration_s,
                const sigset_t& signals) {
  const std::int64_t start = cdhd::common::monotonic_ns();
  std::int64_t next_status = start;
  std::size_t next_fault = 0;
  for (;;) {
    const std::int64_t now = cdhd::common::monotonic_ns();
    const double t = 1e-9 * static_cast<double>(now - start);
    while (next_fault < schedule.size() && schedule[next_fault].at_s <= t) {
      std::fprintf(stderr, "cdhd-drive-sim: %.3f s: fault %s\n", t,
                   schedule[next_fault].text.c_str());
      apply(sim, schedule[next_fault++]);
    }
    sim.process(now);
    if (o.status_period_s > 0 && now >= next_status) {
      std::printf("{\"t\":%.3f,\"status\":%s}\n", t, sim.status_json().c_str());
      std::fflush(stdout);
      next_status = now + static_cast<std::int64_t>(o.status_period_s * 1e9);
    }
    if (duration_s > 0 && t >= duration_s) break;
    if (o.exit_after_reaction && reacted(sim)) break;
    if (cdhd::common::wait_termination_signal(signals, std::chrono::milliseconds(0)) != 0) break;
    cdhd::device::can::drive_sim_wait(sim, bus, period_ns,
                                      static_cast<std::int64_t>(o.spin_us * 1e3), 200'000);
  }
}

}  // namespace

int main(int argc, char** argv) {
  const sigset_t signals = cdhd::common::block_termination_signals();
  cdhd::common::App startup(
      "cdhd-drive-sim",
      "cdhd-drive-sim: eight simulated CiA 402 drives on a CAN-over-UDP bus (docs/can.md)");
  Options o;
  add_options(startup, o);
  if (const int rc = startup.parse(argc, argv); rc >= 0) return rc;
  const double duration_s = startup.duration_s();

  return startup.run([&] {
    const std::vector<FaultEvent> schedule = load_schedule(o);
    const cdhd::device::CanDeviceConfig cfg = cdhd::device::parse_can_config(load_can_section(o));
    cdhd::device::can::DriveSimConfig simcfg = cdhd::device::drive_sim_config(cfg);
    if (o.motion == "lissajous") {
      simcfg.plant.motion = cdhd::device::SimMotion::kLissajous;
      simcfg.plant.amplitude << 20, 15, 10, 0.05, 0.05, 0.05, 0.05;
      simcfg.plant.frequency_hz << 0.5, 0.4, 0.3, 0.2, 0.25, 0.3, 0.35;
    }
    const std::string gpath =
        std::ifstream(o.geometry).good() ? o.geometry : cdhd::device::shipped_config(o.geometry);
    const cdhd::device::Geometry g = cdhd::device::load_geometry(gpath);

    std::unique_ptr<cdhd::device::can::CanBus> bus =
        cdhd::device::can::open_can_bus("udp-listen://" + o.listen);
    std::unique_ptr<cdhd::device::can::CanLog> log;
    if (!o.log_file.empty()) {
      log = std::make_unique<cdhd::device::can::CanLog>(o.log_file, "udp0");
      bus->set_log(log.get());
    }
    DriveSim sim(g, simcfg, *bus);
    std::fprintf(stderr, "cdhd-drive-sim: 8 CiA 402 drives (nodes %d..%d) on udp %s (port %u)\n",
                 cfg.cables[0].node_id, cfg.cables[7].node_id, o.listen.c_str(), bus->local_port());
    go_realtime(o.realtime);
    run_drives(sim, *bus, o, schedule, static_cast<std::int64_t>(cfg.period_s * 1e9), duration_s,
               signals);
    const std::string summary =
        "{\"version\":\"" + std::string(cdhd::common::version()) +
        "\",\"summary\":" + sim.status_json() +
        ",\"reacted\":" + (reacted(sim) ? "true" : "false") +
        ",\"rx_bad_datagrams\":" + std::to_string(bus->counters().rx_bad_datagrams) +
        ",\"rx_frames\":" + std::to_string(bus->counters().rx_frames) + "}";
    std::printf("%s\n", summary.c_str());
    std::fflush(stdout);
    startup.write_summary(nlohmann::json::parse(summary), cdhd::common::App::OnWriteError::kFail);
    return 0;
  });
}
