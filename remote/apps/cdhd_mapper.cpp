// `cdhd-mapper`: the slave-robot mapper. Maps <device>/measured_cp onto <robot>/servo_cp
// (scaling, registration, clutch, alignment, jaw, limits) and the robot's measured wrench
// back onto <device>/servo_cf; <name>/status says what it does. docs/remote.md.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cdhd/common/cli_checks.hpp>
#include <cdhd/common/config_file.hpp>
#include <cdhd/common/loop_thread.hpp>
#include <cdhd/remote/mapper_node.hpp>
#include <cdhd/remote/node_app.hpp>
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

nlohmann::json reader_json(const common::ReaderStats& r) {
  return {{"received", r.received},
          {"lost", r.lost},
          {"deadline_missed", r.deadline_missed},
          {"matched", r.matched}};
}

nlohmann::json writer_json(const common::WriterStats& w) {
  return {{"posted", w.posted}, {"sent", w.sent}, {"failed", w.failed}, {"matched", w.matched}};
}

/// Logs the final lines; returns the summary (--summary-file).
nlohmann::json summarise(const remote::MapperNode& node, const common::LoopThread& thread,
                         double elapsed_s) {
  const common::LoopThreadStats& t = thread.stats();
  const remote::MapperNodeStats s = node.stats();
  const remote::MapperCounters& c = node.mapper().counters();
  const remote::MapperOutput& o = node.last_output();
  nlohmann::json js = {
      {"node", node.config().name},
      {"kind", msg::to_string(msg::NodeKind::kMapper)},
      {"device", node.config().device},
      {"robot", node.config().robot},
      {"source_id", node.config().source_id},
      {"elapsed_s", elapsed_s},
      {"cycles", t.cycles},
      {"overruns", t.overruns},
      {"cycles_woken", t.woken},
      {"cycles_on_receipt", t.here},
      {"jitter_us", percentiles_us(t.jitter)},
      {"compute_us", percentiles_us(t.compute)},
      {"state", msg::to_string(o.state)},
      {"reason", std::string(o.reason)},
      {"flags", o.flags},
      {"master_poses", s.master_poses},
      {"robot_poses", s.robot_poses},
      {"robot_wrenches", s.robot_wrenches},
      {"answers", s.answers},
      {"commands", s.commands},
      {"foreign", s.foreign},
      {"rejected", c.rejected},
      {"engagements", c.engagements},
      {"clutches", c.clutches},
      {"alignments", c.alignments},
      {"presence_losses", c.presence_losses},
      {"master_losses", c.master_losses},
      {"robot_losses", c.robot_losses},
      {"holding_cycles", s.holding_cycles},
      {"clamped_cycles", c.clamped_cycles},
      {"limited_force_cycles", c.limited_force_cycles},
      {"master_pose_age_us", percentiles_us(node.master_pose_age())},
      {"pose_to_answer_us", percentiles_us(node.answer_latency())},
      {"robot_sample_age_us", percentiles_us(node.robot_sample_age())},
      {"readers",
       {{"master_measured_cp", reader_json(node.master_reader_stats())},
        {"robot_measured_cp", reader_json(node.robot_pose_reader_stats())},
        {"robot_measured_cf", reader_json(node.robot_wrench_reader_stats())}}},
      {"writers",
       {{"servo_cp", writer_json(node.servo_cp_writer_stats())},
        {"servo_cf", writer_json(node.servo_cf_writer_stats())}}},
  };
  const common::ReaderStats m = node.master_reader_stats();
  const common::ReaderStats rp = node.robot_pose_reader_stats();
  const common::ReaderStats rw = node.robot_wrench_reader_stats();
  js["lost"] = m.lost + rp.lost + rw.lost;
  js["deadline_missed"] = m.deadline_missed + rp.deadline_missed + rw.deadline_missed;
  spdlog::info(
      "cdhd-mapper: {} cycles in {:.2f} s ({} woken, {} on receipt), {} overruns; final state {} "
      "({})",
      t.cycles, elapsed_s, t.woken, t.here, t.overruns, msg::to_string(o.state), o.reason);
  spdlog::info(
      "cdhd-mapper: master poses {}, answers {}, robot samples {}/{}, servo_cp {}; engaged {}, "
      "clutches {}, alignments {}, master losses {}, robot losses {}, rejected {}, foreign {}",
      s.master_poses, s.answers, s.robot_poses, s.robot_wrenches, s.commands, c.engagements,
      c.clutches, c.alignments, c.master_losses, c.robot_losses, c.rejected, s.foreign);
  spdlog::info(
      "cdhd-mapper: master pose age p50 {:.1f} us p99 {:.1f} us; pose -> answer p50 {:.1f} us "
      "p99 {:.1f} us; robot sample age p50 {:.1f} us p99 {:.1f} us",
      ns_to_us(node.master_pose_age().percentile(0.5)),
      ns_to_us(node.master_pose_age().percentile(0.99)),
      ns_to_us(node.answer_latency().percentile(0.5)),
      ns_to_us(node.answer_latency().percentile(0.99)),
      ns_to_us(node.robot_sample_age().percentile(0.5)),
      ns_to_us(node.robot_sample_age().percentile(0.99)));
  return js;
}

}  // namespace

int main(int argc, char** argv) {
  remote::NodeApp node_app(
      "cdhd-mapper",
      "cdhd-mapper: maps the master's pose onto the slave robot's servo_cp and the robot's "
      "measured wrench back onto the master's servo_cf");
  CLI::App& app = node_app.cli();
  common::DdsCli dds;
  node_app.add_standard_options(dds);
  std::string config_path;
  std::optional<std::string> device, robot, name;
  std::optional<std::uint32_t> source_id;
  remote::LoopOverrides overrides;
  node_app.add_config_option(config_path, "mapper", "mapper.yaml");
  common::add_device_name(node_app, device,
                          "master device name, topic prefix (overrides the "
                          "config's device)");
  app.add_option("--robot", robot, "robot name (overrides the config's robot)");
  app.add_option("--name", name, "node name, <name>/status (overrides the config's name)");
  app.add_option("--source-id", source_id, "servo_cf key (overrides the config's source_id)")
      ->check(CLI::Range(1u, 4294967295u));
  node_app.add_loop_overrides(overrides);
  node_app.add_run_options();
  app.footer("\nConfig keys (--config; docs/remote.md):\n\n" +
             remote::MapperNodeConfig::describe());
  if (const int rc = node_app.parse(argc, argv); rc >= 0) return rc;

  return node_app.run([&] {
    auto cfg = remote::NodeApp::load_config<remote::MapperNodeConfig>(config_path);
    if (device) cfg.device = *device;
    if (robot) cfg.robot = *robot;
    if (name) cfg.name = *name;
    if (source_id) cfg.source_id = *source_id;
    overrides.apply(cfg);

    using Session = remote::LoopSession<remote::MapperNode>;
    const common::ParticipantOptions popt =
        common::participant_options(dds, "cdhd-mapper-" + cfg.name);
    common::FifoReport dds_scheduling{};
    msg::NodeState last_state = msg::NodeState::kStarting;
    std::uint32_t last_flags = ~0u;
    const std::unique_ptr<Session> session = node_app.run_loop_node<Session>(
        cfg, dds_scheduling, [&] { return std::make_unique<Session>(popt, cfg); },
        [&](const Session& first) {
          spdlog::info(
              "cdhd-mapper: {} maps {}/measured_cp -> {}/servo_cp and {}/measured_cf -> "
              "{}/servo_cf (source {}) at {} Hz on domain {} ({}{})",
              cfg.name, cfg.device, cfg.robot, cfg.robot, cfg.device, cfg.source_id, cfg.rate_hz,
              first.participant.domain_id(), dds.profile, cfg.light_qos ? ", light QoS" : "");
        },
        [&](const Session& now) {
          const remote::MapperNodeStats s = now.node.stats();
          if (s.state != last_state || s.flags != last_flags) {
            spdlog::info("cdhd-mapper: state {} (flags {:#x}), engaged {}, master poses {}",
                         msg::to_string(s.state), s.flags, s.engagements, s.master_poses);
            last_state = s.state;
            last_flags = s.flags;
          }
        });
    node_app.write_node_summary(summarise(session->node, session->thread, node_app.elapsed_s()),
                                dds_scheduling);
    return 0;
  });
}
