// `cdhd-echo`: minimal force source. Answers every <device>/measured_cp pose with a
// <device>/servo_cf force command echoing the pose seq (spring-damper to an anchor point).
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cdhd/common/cli_checks.hpp>
#include <cdhd/common/dds_cli.hpp>
#include <cdhd/common/realtime.hpp>
#include <cdhd/remote/echo_node.hpp>
#include <cdhd/remote/node_app.hpp>
#include <cmath>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

namespace {

const CLI::Validator kFinite =
    cdhd::common::finite_number("a finite number", [](double) { return true; });
const CLI::Validator kNonNegative =
    cdhd::common::finite_number("a finite number >= 0", [](double v) { return v >= 0.0; });
const CLI::Validator kPositive =
    cdhd::common::finite_number("a finite number > 0", [](double v) { return v > 0.0; });

double ms(std::chrono::nanoseconds d) {
  return 1e-6 * static_cast<double>(d.count());
}

void log_event(const cdhd::remote::EchoEvent& e, const std::string& device) {
  using Kind = cdhd::remote::EchoEvent::Kind;
  if (e.kind == Kind::kReceiving) {
    if (e.first) {
      spdlog::info(
          "cdhd-echo: {}/measured_cp receiving: first pose {:.1f} ms after start, "
          "commanding servo_cf",
          device, ms(e.elapsed));
    } else {
      spdlog::info(
          "cdhd-echo: {}/measured_cp receiving again after {:.1f} ms of silence: "
          "commanding servo_cf",
          device, ms(e.elapsed));
    }
  } else {
    spdlog::warn(
        "cdhd-echo: {}/measured_cp silent for {:.1f} ms (master lost?): stopped "
        "commanding servo_cf; answered {} so far",
        device, ms(e.elapsed), e.stats.answered);
  }
}

}  // namespace

/// An anchor further than this from the device's origin (m) is not near a desktop device.
constexpr double kPlausibleAnchorM = 2.0;

int main(int argc, char** argv) {
  cdhd::remote::NodeApp node_app(
      "cdhd-echo",
      "cdhd-echo: test spring force source (not a topic echo: for printing a topic use `cdhd "
      "topic echo`). Answers every <device>/measured_cp pose with a <device>/servo_cf force "
      "command (spring-damper to an anchor, echoing the pose seq), the master's test peer");
  CLI::App& app = node_app.cli();
  cdhd::common::DdsCli dds;
  node_app.add_standard_options(dds);
  cdhd::remote::EchoConfig config;
  int dds_priority = 0;
  double hold_s = std::chrono::duration<double>(config.hold).count();
  cdhd::common::add_device_name(node_app, config.device)->capture_default_str();
  app.add_option("--device-id", config.device_id,
                 "answer only poses of this device id (default: derived from --device, as the "
                 "master derives it)");
  app.add_option("--source-id", config.source_id, "force source id (servo_cf key)")
      ->capture_default_str();
  app.add_option("--anchor", config.anchor, "spring anchor x,y,z [m] (or x y z)")
      ->delimiter(',')
      ->check(kFinite);
  app.add_option("--stiffness", config.stiffness, "spring stiffness [N/m]")
      ->check(kNonNegative)
      ->capture_default_str();
  app.add_option("--damping", config.damping, "damping [N*s/m]")
      ->check(kNonNegative)
      ->capture_default_str();
  app.add_option("--force", config.force_offset, "constant force x,y,z [N] (or x y z)")
      ->delimiter(',')
      ->check(kFinite);
  app.add_option("--torque", config.torque, "constant torque x,y,z [N*m] (or x y z)")
      ->delimiter(',')
      ->check(kFinite);
  app.add_option("--grasp-moment", config.grasp_moment, "constant grasp moment [N*m]")
      ->check(kFinite)
      ->capture_default_str();
  app.add_option("--max-force", config.max_force, "force norm saturation [N]")
      ->check(kPositive)
      ->capture_default_str();
  std::string stream_qos = "spec";
  cdhd::common::add_stream_qos(node_app, stream_qos)->capture_default_str();
  node_app.add_run_options();
  app.add_option("--hold", hold_s,
                 "measured_cp silent for longer than this [s]: master lost, stop commanding")
      ->check(kPositive)
      ->capture_default_str();
  cdhd::common::add_dds_priority(node_app, dds_priority)->capture_default_str();
  if (const int rc = node_app.parse(argc, argv); rc >= 0) return rc;
  config.light_qos = cdhd::common::is_light_stream_qos(stream_qos);
  // SI on the command line: an anchor beyond 2 m of a desktop device's origin was given in mm.
  if (const std::string w =
          cdhd::common::metres_look_like_millimetres("--anchor", config.anchor, kPlausibleAnchorM);
      !w.empty()) {
    spdlog::warn("cdhd-echo: {}", w);
  }
  config.hold =
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::duration<double>(hold_s));

  return node_app.run([&] {
    config.validate();
    // One participant's life: re-created as a whole after a freeze beyond the lease.
    struct Session {
      cdhd::common::Participant participant;
      cdhd::remote::EchoNode node;
      Session(const cdhd::common::ParticipantOptions& o, const cdhd::remote::EchoConfig& c)
          : participant(o),
            node(participant, c, [device = c.device](const auto& e) { log_event(e, device); }) {}
      void start() {}  // the node answers from its reader's callback
      void stop() {}
    };
    const cdhd::common::ParticipantOptions popt =
        cdhd::common::participant_options(dds, "cdhd-echo-" + std::to_string(config.source_id));
    // Fast DDS's threads (the answers run on its receive thread) inherit SCHED_FIFO
    // --dds-priority (each session's: a re-join's too).
    cdhd::common::FifoReport dds_scheduling{};
    const auto make = [&] {
      return cdhd::remote::NodeApp::make_with_dds_priority<Session>(dds_priority, dds_scheduling,
                                                                    popt, config);
    };
    std::unique_ptr<Session> session = make();
    if (dds_scheduling.priority > 0 && !dds_scheduling.granted) {
      spdlog::warn("cdhd-echo: {}", cdhd::common::describe_dds_scheduling(dds_scheduling));
    } else if (dds_scheduling.priority > 0) {
      spdlog::info("cdhd-echo: {}", cdhd::common::describe_dds_scheduling(dds_scheduling));
    }
    spdlog::info("cdhd-echo: source {} answering {}/measured_cp on domain {} ({})",
                 config.source_id, config.device, session->participant.domain_id(), dds.profile);
    node_app.run_rejoining(session, make, [] {});
    const cdhd::remote::EchoStats s = session->node.stats();
    spdlog::info(
        "cdhd-echo: {}; poses {}, answered {}, failed {}, poses lost {}, master silences {}, "
        "re-joins {}",
        node_app.ending_text(), s.poses, s.answered, s.failed, s.poses_lost, s.silences,
        node_app.rejoins());
    node_app.write_summary(
        nlohmann::json{
            {"node", "cdhd-echo"},
            {"device", config.device},
            {"source_id", config.source_id},
            {"duration_s", node_app.elapsed_s()},
            {"ending", node_app.ending()},
            {"poses", s.poses},
            {"answered", s.answered},
            {"failed", s.failed},
            {"poses_lost", s.poses_lost},
            {"silences", s.silences},
            {"foreign_poses", s.foreign_poses},
            {"rejoins", node_app.rejoins()},
            {"dds_scheduling", cdhd::remote::NodeApp::dds_scheduling_json(dds_scheduling)}},
        cdhd::remote::NodeApp::OnWriteError::kFail);
    return 0;
  });
}
