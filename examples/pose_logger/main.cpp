// pose_logger: prints the device's <device>/measured_cp poses as JSON lines (SI units: m,
// rad, m/s), every --every-th sample, and the received / lost counts at the end. The
// samples arrive on a Fast DDS thread (on_sample); nothing else runs on that thread.
#include <CLI/CLI.hpp>
#include <atomic>
#include <cdhd/common/dds.hpp>
#include <cdhd/common/dds_cli.hpp>
#include <cdhd/common/topics.hpp>
#include <cdhd/common/version.hpp>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <thread>

namespace cc = cdhd::common;
namespace topics = cdhd::common::topics;

int main(int argc, char** argv) {
  // The SDK's profiles unless $CDHD_DDS_PROFILES names others (or --profiles-file does).
  ::setenv("CDHD_DDS_PROFILES", CDHD_SDK_PROFILES_FILE, 0);
  CLI::App app{"pose_logger: prints the device pose as JSON lines (cdhd SDK example)"};
  cc::add_version_flag(app, "pose_logger");
  cc::DdsCli dds;
  cc::add_dds_options(app, dds);
  std::string device = "cdhd";
  double duration_s = 5.0;
  unsigned every = 100;
  bool light = false;
  app.add_option("--device", device, "device name (topic prefix)")->capture_default_str();
  app.add_option("--duration", duration_s, "run this long [s]")->capture_default_str();
  app.add_option("--every", every, "print every n-th pose")->check(CLI::PositiveNumber);
  app.add_flag("--light-qos", light,
               "cdhd.stream.light profiles (the master's --stream-qos light)");
  CLI11_PARSE(app, argc, argv);

  cc::Participant participant(cc::participant_options(dds, "pose_logger"));
  std::atomic<std::uint64_t> count{0};
  cc::ReaderOptions<cdhd::PoseGrasp> options;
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
  cc::Reader<cdhd::PoseGrasp> poses(
      participant, topics::topic_name(device, topics::kMeasuredCp),
      light ? topics::kLightStreamReaderProfile : topics::kMeasuredCp.reader_profile, options);
  std::this_thread::sleep_for(std::chrono::duration<double>(duration_s));
  const cc::ReaderStats st = poses.stats();
  std::fprintf(stderr, "pose_logger: %s/measured_cp received %llu, lost %llu, writers %d\n",
               device.c_str(), static_cast<unsigned long long>(st.received),
               static_cast<unsigned long long>(st.lost), st.matched);
  return st.received > 0 ? 0 : 1;
}
