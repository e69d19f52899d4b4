// `cdhd-virtual-env`: the virtual-environment renderer. Reads <device>/measured_cp, renders the
// handle tool point and both fingertips against the scene with god-object proxies on a 1 kHz
// loop thread, and writes <device>/servo_cf, <name>/contacts and <name>/status
// (docs/virtual_env.md).
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cdhd/common/cli_checks.hpp>
#include <cdhd/common/config_error.hpp>
#include <cdhd/device/geometry.hpp>
#include <cdhd/remote/node_app.hpp>
#include <cdhd/remote/virtual_env.hpp>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

namespace {

const CLI::Validator kPositive =
    cdhd::common::finite_number("a finite number > 0", [](double v) { return v > 0.0; });

std::string resolve_geometry(const std::string& name) {
  if (std::filesystem::exists(name)) return name;
  return cdhd::device::shipped_config(name);
}

nlohmann::json summary_json(const cdhd::remote::VirtualEnvStats& s,
                            const cdhd::remote::VirtualEnvNode& node, double seconds,
                            const std::string& ending) {
  return {
      {"node", "cdhd-virtual-env"},
      {"name", node.config().name},
      {"device", node.config().device},
      {"source_id", node.config().source_id},
      {"scene", node.scene().origin},
      {"objects", node.scene().objects.size()},
      {"triangles", node.scene().triangle_count()},
      {"duration_s", seconds},
      {"ending", ending},
      {"state", std::string(cdhd::common::msg::to_string(s.state))},
      {"cycles", s.cycles},
      {"overruns", s.overruns},
      {"cycles_woken", node.loop().stats().woken},
      {"cycles_on_receipt", node.loop().stats().here},
      {"poses", s.poses},
      {"rejected", s.rejected},
      {"foreign_poses", s.foreign_poses},
      {"commands", s.commands},
      {"contact_sets", s.contact_sets},
      {"statuses", s.statuses},
      {"silences", s.silences},
      {"contacts", s.contact_onsets},
      {"contact_cycles", s.contact_cycles},
      {"grasp_cycles", s.grasp_cycles},
      {"max_force_n", s.max_force},
      {"max_grasp_moment_nm", s.max_grasp_moment},
  };
}

/// The renderer's command line.
struct Options {
  cdhd::common::DdsCli dds;
  cdhd::remote::VirtualEnvConfig config;
  std::string scene_path;
  std::string geometry = "default.yaml";
  double hold_s = std::chrono::duration<double>(config.hold).count();
  std::string stream_qos = "spec";
  bool answer_on_loop = false;
  bool print_keys = false;
};

void add_options(cdhd::remote::NodeApp& node_app, Options& o) {
  CLI::App& app = node_app.cli();
  cdhd::remote::VirtualEnvConfig& config = o.config;
  node_app.add_standard_options(o.dds);
  app.add_option("--scene", o.scene_path,
                 "scene file (YAML; default: the shipped <deploy>/scenes/default.yaml)");
  app.add_option("--geometry", o.geometry,
                 "device config (a path, or a config shipped in deploy/configs): places the "
                 "fingertips")
      ->capture_default_str();
  cdhd::common::add_device_name(node_app, config.device)->capture_default_str();
  app.add_option("--device-id", config.device_id,
                 "render only poses of this device id (default: derived from --device-name)");
  app.add_option("--name", config.name, "environment name: <name>/contacts, <name>/status")
      ->capture_default_str();
  app.add_option("--source-id", config.source_id, "force source id (servo_cf key)")
      ->capture_default_str();
  cdhd::common::add_stream_qos(node_app, o.stream_qos)->capture_default_str();
  app.add_option("--rate", config.rate_hz, "loop rate [Hz]")
      ->check(CLI::Range(100.0, 4000.0))
      ->capture_default_str();
  app.add_flag("--answer-on-loop", o.answer_on_loop,
               "answer every pose from the loop thread (woken by the pose) instead of on the DDS "
               "thread that received it");
  app.add_option("--status-rate", config.status_rate_hz, "<name>/status rate [Hz]")
      ->check(kPositive)
      ->capture_default_str();
  app.add_option("--hold", o.hold_s,
                 "measured_cp silent for longer than this [s]: master lost, fade the force out")
      ->check(kPositive)
      ->capture_default_str();
  app.add_option("--fade", config.fade_s, "force fade out / in time [s]")
      ->check(kPositive)
      ->capture_default_str();
  app.add_option("--max-force", config.max_force, "force norm limit [N]")
      ->check(kPositive)
      ->capture_default_str();
  node_app.add_loop_options(config.realtime.priority, config.realtime.cpu);
  cdhd::common::add_dds_priority(node_app, config.realtime.dds_priority)->capture_default_str();
  node_app.add_run_options();
  app.add_flag("--scene-keys", o.print_keys, "print the scene file keys (Markdown) and exit");
}

/// The options that are not config members as they are, into the config.
void apply(Options& o) {
  o.config.light_qos = cdhd::common::is_light_stream_qos(o.stream_qos);
  o.config.answer_on_receipt = !o.answer_on_loop;
  o.config.hold =
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::duration<double>(o.hold_s));
}

/// The config, and the loop above the DDS threads.
void validate(const cdhd::remote::VirtualEnvConfig& config) {
  config.validate();
  if (config.realtime.priority > 0 && config.realtime.dds_priority >= config.realtime.priority) {
    throw cdhd::common::ConfigError(
        "--dds-priority", "must be below --priority (" + std::to_string(config.realtime.priority) +
                              "), not " + std::to_string(config.realtime.dds_priority) +
                              ": the loop thread must preempt the DDS threads");
  }
}

/// One participant's life: re-created as a whole after a freeze beyond the lease.
struct Session {
  cdhd::common::Participant participant;
  cdhd::remote::VirtualEnvNode node;
  Session(const cdhd::common::ParticipantOptions& o, const cdhd::remote::VirtualEnvConfig& c,
          cdhd::remote::Scene s, const cdhd::device::Geometry& geometry)
      : participant(o), node(participant, c, std::move(s), geometry) {}
  void start() { node.start(); }
  void stop() { node.stop(); }
};

void log_ending(const cdhd::remote::NodeApp& node_app, const cdhd::remote::VirtualEnvStats& s,
                const cdhd::remote::VirtualEnvNode& node) {
  spdlog::info(
      "cdhd-virtual-env: {}; {} cycles, {} poses rendered ({} rejected, {} foreign), {} "
      "commands, {} contacts ({} cycles in contact, {} grasping), max force {:.2f} N, max "
      "grasp moment {:.3f} N*m, {} master silences, {} overruns; cycles woken {}, on receipt {}",
      node_app.ending_text(), s.cycles, s.poses, s.rejected, s.foreign_poses, s.commands,
      s.contact_onsets, s.contact_cycles, s.grasp_cycles, s.max_force, s.max_grasp_moment,
      s.silences, s.overruns, node.loop().stats().woken, node.loop().stats().here);
}

int run(cdhd::remote::NodeApp& node_app, Options& o) {
  const cdhd::remote::VirtualEnvConfig& config = o.config;
  validate(config);
  if (o.scene_path.empty()) o.scene_path = cdhd::remote::default_scene_path();
  cdhd::remote::Scene scene = cdhd::remote::load_scene(o.scene_path);
  const cdhd::device::Geometry g = cdhd::device::load_geometry(resolve_geometry(o.geometry));
  spdlog::info("cdhd-virtual-env: scene {}: {} objects, {} triangles; device {} ({})", o.scene_path,
               scene.objects.size(), scene.triangle_count(), o.geometry, g.spec().name);
  const cdhd::common::ParticipantOptions popt =
      cdhd::common::participant_options(o.dds, "cdhd-virtual-env-" + config.name);
  // The DDS side's threads inherit SCHED_FIFO realtime.dds_priority (each session's: a
  // re-join's too); the loop thread (start) after.
  cdhd::common::FifoReport dds_scheduling{};
  const auto make = [&] {
    return cdhd::remote::NodeApp::make_with_dds_priority<Session>(
        config.realtime.dds_priority, dds_scheduling, popt, config, scene, g);
  };
  std::unique_ptr<Session> session = make();
  node_app.log_dds_scheduling(dds_scheduling, config.realtime.priority);
  node_app.start_clock();
  session->start();
  node_app.warn_refusals(config.realtime, session->node.loop().realtime(), "");
  spdlog::info(
      "cdhd-virtual-env: '{}' rendering {}/measured_cp -> {}/servo_cf (source {}), "
      "{}/contacts, {}/status at {} Hz on domain {} ({})",
      config.name, config.device, config.device, config.source_id, config.name, config.name,
      config.rate_hz, session->participant.domain_id(), o.dds.profile);

  auto state = cdhd::common::msg::NodeState::kStarting;
  node_app.run_rejoining(session, make, [&] {
    const cdhd::remote::VirtualEnvStats s = session->node.stats();
    if (s.state != state) {
      if (s.state == cdhd::common::msg::NodeState::kHolding) {
        spdlog::warn(
            "cdhd-virtual-env: {}/measured_cp silent beyond the hold (master lost?): force "
            "faded out",
            config.device);
      } else {
        spdlog::info("cdhd-virtual-env: {} ({} poses rendered)",
                     cdhd::common::msg::to_string(s.state), s.poses);
      }
      state = s.state;
    }
  });
  const cdhd::remote::VirtualEnvNode& node = session->node;
  const cdhd::remote::VirtualEnvStats s = node.stats();
  log_ending(node_app, s, node);
  nlohmann::json summary = summary_json(s, node, node_app.elapsed_s(), node_app.ending());
  summary["rejoins"] = node_app.rejoins();
  summary["dds_scheduling"] = cdhd::remote::NodeApp::dds_scheduling_json(dds_scheduling);
  node_app.write_summary(summary, cdhd::remote::NodeApp::OnWriteError::kFail);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  cdhd::remote::NodeApp node_app(
      "cdhd-virtual-env",
      "cdhd-virtual-env: virtual-environment renderer (proxy contacts of the handle and both "
      "fingertips against a scene; servo_cf, contacts and status)");
  Options o;
  add_options(node_app, o);
  if (const int rc = node_app.parse(argc, argv); rc >= 0) return rc;
  apply(o);
  if (o.print_keys) {
    std::cout << cdhd::remote::scene_keys();
    return 0;
  }
  return node_app.run([&] { return run(node_app, o); });
}
