// pose_logger: prints the device's <device>/measured_cp poses as JSON lines (SI units: m,
// rad, m/s), every --every-th sample, and the received / lost counts at the end. The
// samples arrive on a Fast DDS thread (on_sample); nothing else runs on that thread.
#include <CLI/CLI.hpp>
#include <atomic>
#include <cdhd/common/dds.hpp>
#include <cdhd/common/dds_cli.hpp>
#include <cdhd/common/topics.hpp>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <thread>

namespace cc = cdhd::common;
namespace topics = cdhd::common::topics;

int main(int argc, char** argv) {
  // The SDK's profiles unless $CDHD_DDS_PROFILES names others (or --profiles-file does).
  ::setenv("CDHD_DDS_PROFILES", CDHD_SDK_PROFILES_FILE, 0);
  // The SDK's start-up layer: --version, --log-level, the exit codes in --help, "did you
  // mean", CDHD_DOMAIN / CDHD_PROFILE (docs/config.md, "Command line").
  cc::App start("pose_logger",
                "pose_logger: prints the device pose as JSON lines (cdhd SDK example)");
  CLI::App& app = start.cli();
  cc::DdsCli dds;
  cc::add_dds_options(start, dds);
  std::string device = "cdhd";
  double duration_s = 5.0;
  unsigned every = 100;
  std::string stream_qos = "spec";
  cc::add_device_name(start, device)->capture_default_str();
  cc::App::add_duration_to(app, duration_s, "run this long [s]")->capture_default_str();
  app.add_option("--every", every, "print every n-th pose")->check(CLI::PositiveNumber);
  cc::add_stream_qos(start, stream_qos)->capture_default_str();
  if (const int rc = start.parse(argc, argv); rc >= 0) return rc;
  const cc::StreamQos qos =
      cc::stream_qos(cc::is_light_stream_qos(stream_qos), topics::kMeasuredCp);

  cc::Participant participant(cc::participant_options(dds, "pose_logger"));
  std::atomic<std::uint64_t> count{0};
  cc::ReaderOptions<cdhd::PoseGrasp> options = qos.reader_options<cdhd::PoseGrasp>();
  options.on_sample = [&](const cc::msg::PoseGrasp& p, std::size_t) {
    if (count.fetch_add(1) % every != 0) return;
    std::printf(
        "{\"seq\": %llu, \"stamp_ns\": %llu, \"device_id\": %u, \"position_m\": [%.6f, %.6f, "
        "%.6f], \"orientation_wxyz\": [%.6f, %.6f, %.6f, %.6f], \"grasp_rad\": %.6f, "
        "\"buttons\": %u}\n",
        static_cast<unsigned long long>(p.header.seq),
        static_cast<unsigned long long>(p.header.stamp_ns), p.device_id, p.position[0],
        p.position[1], p.position[2], p.orientation[0], p.orientation[1], p.orientation[2],
        p.orientation[3], p.grasp, p.buttons);
    std::fflush(stdout);
  };
  cc::Reader<cdhd::PoseGrasp> poses(participant, topics::topic_name(device, topics::kMeasuredCp),
                                    qos.reader_profile, options);
  std::this_thread::sleep_for(std::chrono::duration<double>(duration_s));
  const cc::ReaderStats st = poses.stats();
  std::fprintf(stderr, "pose_logger: %s/measured_cp received %llu, lost %llu, writers %d\n",
               device.c_str(), static_cast<unsigned long long>(st.received),
               static_cast<unsigned long long>(st.lost), st.matched);
  return st.received > 0 ? 0 : 1;
}
