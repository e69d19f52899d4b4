// `cdhd-robot-sim`: the simulated surgical robot. A tool with a jaw follows <robot>/servo_cp
// with finite bandwidth and limits, touches a compliant tissue (planes, spheres, friction) and
// squeezes a deformable object; publishes <robot>/measured_cp, measured_cf and status at the
// loop rate. The simulator is the "sim" robot backend (robot_sim.hpp); docs/remote.md.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cdhd/common/cli_checks.hpp>
#include <cdhd/common/dds_cli.hpp>
#include <cdhd/common/loop_thread.hpp>
#include <cdhd/common/signals.hpp>
#include <cdhd/common/summary_file.hpp>
#include <cdhd/common/version.hpp>
#include <cdhd/remote/robot_sim_node.hpp>
#include <chrono>
#include <cmath>
#include <exception>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

namespace {

namespace common = cdhd::common;
namespace msg = cdhd::common::msg;
namespace remote = cdhd::remote;

double us(std::int64_t ns) {
  return 1e-3 * static_cast<double>(ns);
}

template <typename Histogram>
nlohmann::json percentiles_us(const Histogram& h) {
  return {{"p50", us(h.percentile(0.5))},
          {"p99", us(h.percentile(0.99))},
          {"max", us(h.max())},
          {"count", h.count()}};
}

void summarise(const remote::RobotNode& node, const common::LoopThread& thread, double elapsed_s,
               const std::string& path) {
  const common::LoopThreadStats& t = thread.stats();
  const remote::RobotNodeStats s = node.stats();
  const common::ReaderStats r = node.command_reader_stats();
  const common::WriterStats w = node.measured_cp_writer_stats();
  const remote::RobotMeasurement& m = node.last_measurement();
  nlohmann::json js = {
      {"node", node.config().robot},
      {"kind", msg::to_string(msg::NodeKind::kRobotSim)},
      {"backend", node.config().backend},
      {"elapsed_s", elapsed_s},
      {"cycles", t.cycles},
      {"overruns", t.overruns},
      {"jitter_us", percentiles_us(t.jitter)},
      {"compute_us", percentiles_us(t.compute)},
      {"state", msg::to_string(s.state)},
      {"reason", std::string(node.reason())},
      {"flags", s.flags},
      {"commands", s.commands},
      {"published", s.published},
      {"foreign", s.foreign},
      {"rejected", s.rejected},
      {"command_losses", s.command_losses},
      {"holding_cycles", s.holding_cycles},
      {"contact_cycles", s.contact_cycles},
      {"grasp_cycles", s.grasp_cycles},
      {"lost", r.lost},
      {"deadline_missed", r.deadline_missed},
      {"servo_cp_age_us", percentiles_us(node.command_age())},
      {"servo_cp_reader", {{"received", r.received}, {"lost", r.lost}, {"matched", r.matched}}},
      {"measured_cp_writer", {{"posted", w.posted}, {"sent", w.sent}, {"failed", w.failed}}},
      {"final_position_m", m.position},
      {"final_jaw_rad", m.jaw},
      {"final_force_n", m.force},
  };
  spdlog::info("cdhd-robot-sim: {} cycles in {:.2f} s, {} overruns; final state {} ({})", t.cycles,
               elapsed_s, t.overruns, msg::to_string(s.state), node.reason());
  spdlog::info(
      "cdhd-robot-sim: servo_cp applied {}, lost {}, rejected {}, foreign {}, silences {}; "
      "contact cycles {}, grasp cycles {}; servo_cp age p50 {:.1f} us p99 {:.1f} us",
      s.commands, r.lost, s.rejected, s.foreign, s.command_losses, s.contact_cycles, s.grasp_cycles,
      us(node.command_age().percentile(0.5)), us(node.command_age().percentile(0.99)));
  if (!path.empty()) {
    if (!common::write_summary_file(path, js)) {
      spdlog::error("cdhd-robot-sim: cannot write the summary to {}", path);
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  const sigset_t signals = common::block_termination_signals();

  CLI::App app{
      "cdhd-robot-sim: simulated surgical robot (tool, jaw, tissue contact, graspable object) "
      "following <robot>/servo_cp"};
  cdhd::common::add_version_flag(app, "cdhd-robot-sim");
  common::DdsCli dds;
  common::add_dds_options(app, dds);
  std::string config_path;
  std::optional<std::string> robot;
  bool light_qos = false;
  double duration_s = 0.0;
  std::string summary_file;
  app.add_option("--config", config_path,
                 "robot YAML (shipped defaults: deploy/remote/robot_sim.yaml; without it the "
                 "built-in defaults)")
      ->check(CLI::ExistingFile);
  app.add_option("--robot,--name", robot,
                 "robot name: topic prefix and node name (overrides the config's robot)");
  app.add_flag("--light-qos", light_qos,
               "1 kHz streams without DDS deadline/liveliness (cdhd.stream.light profiles; "
               "every peer must use them)");
  app.add_option("--duration", duration_s, "stop after this many seconds (0: until a signal)")
      ->check(common::finite_in(0.0, 1e9));
  app.add_option("--summary-file", summary_file, "write the final summary as JSON here");
  app.footer("\nConfig keys (--config; docs/remote.md):\n\n" + remote::RobotNodeConfig::describe());
  CLI11_PARSE(app, argc, argv);

  try {
    remote::RobotNodeConfig cfg = config_path.empty() ? remote::RobotNodeConfig{}
                                                      : remote::RobotNodeConfig::load(config_path);
    if (robot) cfg.robot = *robot;
    if (light_qos) cfg.light_qos = true;
    cfg.validate();

    common::Participant participant(common::participant_options(dds, "cdhd-robot-" + cfg.robot));
    remote::RobotNode node(participant, cfg, remote::make_robot_backend(cfg));
    common::LoopThread thread(node, cfg.rate_hz, cfg.realtime);
    spdlog::info(
        "cdhd-robot-sim: {} ({} backend) follows {}/servo_cp, publishes measured_cp / "
        "measured_cf at {} Hz on domain {} ({}{}); {} tissue primitive(s), grasp object {}",
        cfg.robot, cfg.backend, cfg.robot, cfg.rate_hz, participant.domain_id(), dds.profile,
        cfg.light_qos ? ", light QoS" : "", cfg.sim.tissues.size(),
        cfg.sim.grasp_object.enabled ? "on" : "off");
    const auto start = std::chrono::steady_clock::now();
    thread.start();
    if (const std::string refused = common::describe_refusals(cfg.realtime, thread.realtime());
        !refused.empty()) {
      spdlog::warn("cdhd-robot-sim: loop thread: {}", refused);
    }
    int sig = 0;
    msg::NodeState last_state = msg::NodeState::kStarting;
    while (sig == 0) {
      sig = common::wait_termination_signal(signals, std::chrono::milliseconds(100));
      const remote::RobotNodeStats s = node.stats();
      if (s.state != last_state) {
        spdlog::info("cdhd-robot-sim: state {}, servo_cp applied {}", msg::to_string(s.state),
                     s.commands);
        last_state = s.state;
      }
      if (duration_s > 0.0 &&
          std::chrono::steady_clock::now() - start >= std::chrono::duration<double>(duration_s)) {
        break;
      }
    }
    thread.request_stop();
    thread.join();
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    spdlog::info("cdhd-robot-sim: {}", sig != 0 ? "signal received" : "duration reached");
    summarise(node, thread, elapsed, summary_file);
  } catch (const std::exception& e) {
    std::cerr << "cdhd-robot-sim: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
