// `cdhd-echo`: minimal force source. Answers every <device>/measured_cp pose with a
// <device>/servo_cf force command echoing the pose seq (spring-damper to an anchor point).
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cdhd/common/dds_cli.hpp>
#include <cdhd/common/signals.hpp>
#include <cdhd/remote/echo_node.hpp>
#include <cstdio>
#include <exception>
#include <iostream>

int main(int argc, char** argv) {
  const sigset_t signals = cdhd::common::block_termination_signals();

  CLI::App app{"cdhd-echo: test force source answering every pose with a force command"};
  cdhd::common::DdsCli dds;
  cdhd::common::add_dds_options(app, dds);
  cdhd::remote::EchoConfig config;
  double duration_s = 0.0;
  app.add_option("--device", config.device, "device name (topic prefix)")->capture_default_str();
  app.add_option("--source-id", config.source_id, "force source id (servo_cf key)")
      ->capture_default_str();
  app.add_option("--anchor", config.anchor, "spring anchor x y z [m]");
  app.add_option("--stiffness", config.stiffness, "spring stiffness [N/m]")->capture_default_str();
  app.add_option("--damping", config.damping, "damping [N*s/m]")->capture_default_str();
  app.add_option("--force", config.force_offset, "constant force x y z [N]");
  app.add_option("--torque", config.torque, "constant torque x y z [N*m]");
  app.add_option("--grasp-moment", config.grasp_moment, "constant grasp moment [N*m]")
      ->capture_default_str();
  app.add_option("--max-force", config.max_force, "force norm saturation [N]")
      ->capture_default_str();
  app.add_flag("--light-qos", config.light_qos,
               "1 kHz streams without DDS deadline/liveliness (cdhd.stream.light profiles)");
  app.add_option("--duration", duration_s, "stop after this many seconds (0: until a signal)")
      ->check(CLI::NonNegativeNumber);
  CLI11_PARSE(app, argc, argv);

  try {
    config.validate();
    cdhd::common::Participant participant(
        cdhd::common::participant_options(dds, "cdhd-echo-" + std::to_string(config.source_id)));
    cdhd::remote::EchoNode node(participant, config);
    spdlog::info("cdhd-echo: source {} answering {}/measured_cp on domain {} ({})",
                 config.source_id, config.device, participant.domain_id(), dds.profile);
    const auto start = std::chrono::steady_clock::now();
    int sig = 0;
    while (sig == 0) {
      sig = cdhd::common::wait_termination_signal(signals, std::chrono::milliseconds(200));
      if (duration_s > 0.0 &&
          std::chrono::steady_clock::now() - start >= std::chrono::duration<double>(duration_s)) {
        break;
      }
    }
    const cdhd::remote::EchoStats s = node.stats();
    spdlog::info("cdhd-echo: {}; poses {}, answered {}, failed {}, poses lost {}",
                 sig != 0 ? "signal received" : "duration reached", s.poses, s.answered, s.failed,
                 s.poses_lost);
  } catch (const std::exception& e) {
    std::cerr << "cdhd-echo: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
