// cdhd-dds-probe: a participant that tries what an intruder would on a device's topics
// (write <dev>/servo_cf, read <dev>/measured_cp, write <dev>/state_command) and reports what
// it could do. The DDS Security checks (tests/tool/check_security.sh) run it with no
// credentials, with a certificate without permissions, with an expired certificate and with
// forged permissions; with a console's credentials it is the positive control.
//
// Prints one line per endpoint and a last line
//   probe: servo_cf created|denied matched N sent N; measured_cp created|denied matched N
//   received N; state_command created|denied matched N sent N
// Exit status 0 unless the command line or the participant itself fails (2, 1).
#include <CLI/CLI.hpp>
#include <atomic>
#include <cdhd/common/cli_checks.hpp>
#include <cdhd/common/dds.hpp>
#include <cdhd/common/dds_cli.hpp>
#include <cdhd/common/messages.hpp>
#include <cdhd/common/topics.hpp>
#include <cdhd/common/version.hpp>
#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>

namespace {

namespace common = cdhd::common;
namespace topics = cdhd::common::topics;
namespace msg = cdhd::common::msg;

struct Endpoint {
  bool tried = false;
  bool created = false;
  std::string error;
};

const char* verdict(const Endpoint& e) {
  if (!e.tried) return "off";
  return e.created ? "created" : "denied";
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"cdhd-dds-probe: try to write servo_cf, read measured_cp and send state_command"};
  cdhd::common::add_version_flag(app, "cdhd-dds-probe");
  common::DdsCli dds;
  std::string device = std::string(topics::kDefaultDevice);
  std::uint32_t source_id = 2;
  double duration_s = 3.0;
  double rate_hz = 200.0;
  bool write_force = false;
  bool read_pose = false;
  std::string command;
  bool light = false;
  common::add_dds_options(app, dds);
  app.add_option("--device", device, "device name (topic prefix)")->capture_default_str();
  app.add_option("--write-force", source_id, "write <dev>/servo_cf as this source id")
      ->check(CLI::Range(1u, 4294967295u));
  app.add_flag("--read-pose", read_pose, "read <dev>/measured_cp");
  app.add_option("--send-command", command, "send this <dev>/state_command every 100 ms")
      ->check(CLI::IsMember({"enable", "disable", "pause"}));
  app.add_flag("--light-qos", light, "1 kHz streams on the cdhd.stream.light profiles");
  app.add_option("--duration", duration_s, "run this long [s]")
      ->check(common::finite_in(0.1, 600.0))
      ->capture_default_str();
  app.add_option("--rate", rate_hz, "servo_cf rate [Hz]")
      ->check(common::finite_in(1.0, 2000.0))
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  write_force = app.count("--write-force") > 0;

  std::unique_ptr<common::Participant> participant;
  try {
    participant =
        std::make_unique<common::Participant>(common::participant_options(dds, "cdhd-dds-probe"));
  } catch (const std::exception& e) {
    std::printf("probe: participant denied: %s\n", e.what());
    std::printf(
        "probe: servo_cf denied matched 0 sent 0; measured_cp denied matched 0 received 0; "
        "state_command denied matched 0 sent 0\n");
    std::fflush(stdout);
    return 0;  // not being able to join is a result, not a failure of the probe
  }

  Endpoint force_ep, pose_ep, command_ep;
  std::unique_ptr<common::Writer<cdhd::ForceCommand>> force_writer;
  std::unique_ptr<common::Reader<cdhd::PoseGrasp>> pose_reader;
  std::unique_ptr<common::Writer<cdhd::OperatingStateCommand>> command_writer;
  std::atomic<std::uint64_t> last_pose_seq{0}, last_pose_stamp{0};
  const auto stream_writer =
      light ? topics::kLightStreamWriterProfile : topics::kServoCf.writer_profile;
  const auto stream_reader =
      light ? topics::kLightStreamReaderProfile : topics::kMeasuredCp.reader_profile;
  const auto attempt = [](Endpoint& ep, auto&& make) {
    ep.tried = true;
    try {
      make();
      ep.created = true;
    } catch (const std::exception& e) {
      ep.error = e.what();
    }
  };
  if (write_force) {
    attempt(force_ep, [&] {
      force_writer = std::make_unique<common::Writer<cdhd::ForceCommand>>(
          *participant, topics::topic_name(device, topics::kServoCf), stream_writer);
    });
  }
  if (read_pose) {
    attempt(pose_ep, [&] {
      common::ReaderOptions<cdhd::PoseGrasp> options;
      options.on_sample = [&](const msg::PoseGrasp& p, std::size_t) {
        last_pose_seq.store(p.header.seq, std::memory_order_relaxed);
        last_pose_stamp.store(p.header.stamp_ns, std::memory_order_relaxed);
      };
      pose_reader = std::make_unique<common::Reader<cdhd::PoseGrasp>>(
          *participant, topics::topic_name(device, topics::kMeasuredCp), stream_reader,
          std::move(options));
    });
  }
  if (!command.empty()) {
    attempt(command_ep, [&] {
      command_writer = std::make_unique<common::Writer<cdhd::OperatingStateCommand>>(
          *participant, topics::topic_name(device, topics::kStateCommand),
          topics::kStateCommand.writer_profile);
    });
  }
  for (const Endpoint* ep : {&force_ep, &pose_ep, &command_ep}) {
    if (ep->tried && !ep->created) std::printf("probe: endpoint denied: %s\n", ep->error.c_str());
  }
  std::fflush(stdout);

  msg::ForceCommand f;
  f.source_id = source_id;
  f.force = {0.5, 0.0, 0.0};
  msg::OperatingStateCommand c;
  c.device_id = msg::device_id_for(device);
  c.issuer_id = source_id;
  c.command = command == "enable"  ? msg::OperatingCommandKind::kEnable
              : command == "pause" ? msg::OperatingCommandKind::kPause
                                   : msg::OperatingCommandKind::kDisable;
  std::uint64_t forces_sent = 0, commands_sent = 0;
  const auto start = std::chrono::steady_clock::now();
  const auto end = start + std::chrono::duration<double>(duration_s);
  const auto period = std::chrono::duration<double>(1.0 / rate_hz);
  auto next = start;
  auto next_command = start;
  while (std::chrono::steady_clock::now() < end) {
    if (force_writer) {
      f.pose_seq = last_pose_seq.load(std::memory_order_relaxed);
      f.pose_stamp_ns = last_pose_stamp.load(std::memory_order_relaxed);
      if (force_writer->write(f)) ++forces_sent;
    }
    if (command_writer && std::chrono::steady_clock::now() >= next_command) {
      if (command_writer->write(c)) ++commands_sent;
      next_command += std::chrono::milliseconds(100);
    }
    next += std::chrono::duration_cast<std::chrono::steady_clock::duration>(period);
    std::this_thread::sleep_until(next);
  }
  const auto rx = pose_reader ? pose_reader->slot_status(0).received : 0;
  std::printf(
      "probe: servo_cf %s matched %d sent %llu; measured_cp %s matched %d received %llu; "
      "state_command %s matched %d sent %llu\n",
      verdict(force_ep), force_writer ? force_writer->matched() : 0,
      static_cast<unsigned long long>(forces_sent), verdict(pose_ep),
      pose_reader ? pose_reader->matched() : 0, static_cast<unsigned long long>(rx),
      verdict(command_ep), command_writer ? command_writer->matched() : 0,
      static_cast<unsigned long long>(commands_sent));
  std::fflush(stdout);
  command_writer.reset();
  pose_reader.reset();
  force_writer.reset();
  participant.reset();
  return 0;
}
