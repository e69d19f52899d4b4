// `cdhd-robot-sim`: the simulated surgical robot. A tool with a jaw follows <robot>/servo_cp
// with finite bandwidth and limits, touches a compliant tissue (planes, spheres, friction) and
// squeezes a deformable object; publishes <robot>/measured_cp, measured_cf and status at the
// loop rate. The simulator is the "sim" robot backend (robot_sim.hpp); docs/remote.md.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cdhd/common/cli_checks.hpp>
#include <cdhd/common/config_file.hpp>
#include <cdhd/common/loop_thread.hpp>
#include <cdhd/remote/node_app.hpp>
#include <cdhd/remote/robot_sim_node.hpp>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

namespace {

namespace common = cdhd::common;
namespace msg = cdhd::common::msg;
namespace remote = cdhd::remote;

using remote::ns_to_us;
using remote::percentiles_us;

/// Logs the final lines; returns the summary (--summary-file).
nlohmann::json summarise(const remote::RobotNode& node, const common::LoopThread& thread,
                         double elapsed_s) {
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
      {"cycles_woken", t.woken},
      {"cycles_on_receipt", t.here},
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
  spdlog::info(
      "cdhd-robot-sim: {} cycles in {:.2f} s ({} woken, {} on receipt), {} overruns; final state "
      "{} "
      "({})",
      t.cycles, elapsed_s, t.woken, t.here, t.overruns, msg::to_string(s.state), node.reason());
  spdlog::info(
      "cdhd-robot-sim: servo_cp applied {}, lost {}, rejected {}, foreign {}, silences {}; "
      "contact cycles {}, grasp cycles {}; servo_cp age p50 {:.1f} us p99 {:.1f} us",
      s.commands, r.lost, s.rejected, s.foreign, s.command_losses, s.contact_cycles, s.grasp_cycles,
      ns_to_us(node.command_age().percentile(0.5)), ns_to_us(node.command_age().percentile(0.99)));
  return js;
}

}  // namespace

int main(int argc, char** argv) {
  remote::NodeApp node_app(
      "cdhd-robot-sim",
      "cdhd-robot-sim: simulated surgical robot (tool, jaw, tissue contact, graspable object) "
      "following <robot>/servo_cp");
  CLI::App& app = node_app.cli();
  common::DdsCli dds;
  node_app.add_standard_options(dds);
  std::string config_path;
  std::optional<std::string> robot;
  remote::LoopOverrides overrides;
  node_app.add_config_option(config_path, "robot", "robot_sim.yaml");
  app.add_option("--robot,--name", robot,
                 "robot name: topic prefix and node name (overrides the config's robot)");
  node_app.add_loop_overrides(overrides);
  node_app.add_run_options();
  app.footer("\nConfig keys (--config; docs/remote.md):\n\n" + remote::RobotNodeConfig::describe());
  if (const int rc = node_app.parse(argc, argv); rc >= 0) return rc;

  return node_app.run([&] {
    auto cfg = remote::NodeApp::load_config<remote::RobotNodeConfig>(config_path);
    if (robot) cfg.robot = *robot;
    overrides.apply(cfg);

    // The simulated robot starts again from its initial pose after a re-join, as after a
    // restart (a new backend per session).
    using Session = remote::LoopSession<remote::RobotNode>;
    const common::ParticipantOptions popt =
        common::participant_options(dds, "cdhd-robot-" + cfg.robot);
    common::FifoReport dds_scheduling{};
    msg::NodeState last_state = msg::NodeState::kStarting;
    const std::unique_ptr<Session> session = node_app.run_loop_node<Session>(
        cfg, dds_scheduling,
        [&] { return std::make_unique<Session>(popt, cfg, remote::make_robot_backend(cfg)); },
        [&](const Session& first) {
          spdlog::info(
              "cdhd-robot-sim: {} ({} backend) follows {}/servo_cp, publishes measured_cp / "
              "measured_cf at {} Hz on domain {} ({}{}); {} tissue primitive(s), grasp object {}",
              cfg.robot, cfg.backend, cfg.robot, cfg.rate_hz, first.participant.domain_id(),
              dds.profile, cfg.light_qos ? ", light QoS" : "", cfg.sim.tissues.size(),
              cfg.sim.grasp_object.enabled ? "on" : "off");
        },
        [&](const Session& now) {
          const remote::RobotNodeStats s = now.node.stats();
          if (s.state != last_state) {
            spdlog::info("cdhd-robot-sim: state {}, servo_cp applied {}", msg::to_string(s.state),
                         s.commands);
            last_state = s.state;
          }
        });
    node_app.write_node_summary(summarise(session->node, session->thread, node_app.elapsed_s()),
                                dds_scheduling);
    return 0;
  });
}
