// `cdhd-wire-fault`: a hostile or duplicated writer of <device>/servo_cf, for tests and fault
// plans (docs/dds.md, "A hostile or duplicated writer"). Two modes:
//   flood      valid, finite force commands of random source ids (a seeded generator, ids
//              from kFirstFloodId up, so never a configured id), as fast as one process goes
//              (--rate 0, the default) or at --rate Hz: the master must stay bounded in
//              memory and keep rendering its configured sources;
//   duplicate  valid commands of --force as source --source-id at --rate Hz (default 1000),
//              beside the real writer of that id: the master must refuse the second writer,
//              hold and fade the source, and never step.
// It prints one final line with what it wrote and exits 0 (2 on a usage or set-up error).

#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cdhd/common/dds.hpp>
#include <cdhd/common/dds_cli.hpp>
#include <cdhd/common/signals.hpp>
#include <cdhd/common/topics.hpp>
#include <cdhd/common/version.hpp>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <random>
#include <string>
#include <thread>
#include <vector>

namespace {

namespace common = cdhd::common;
namespace msg = cdhd::common::msg;
using Clock = std::chrono::steady_clock;

// Flood ids start here: far above any configured id of the shipped configs (1, 2, ...).
constexpr std::uint32_t kFirstFloodId = 1u << 16;

}  // namespace

int main(int argc, char** argv) {
  const sigset_t signals = common::block_termination_signals();
  CLI::App app{
      "cdhd-wire-fault: a hostile writer of <device>/servo_cf for tests and fault plans: "
      "--mode flood writes random source ids, --mode duplicate writes as --source-id beside "
      "its real writer"};
  std::string mode = "flood";
  std::string device = "cdhd";
  std::uint32_t source_id = 1;
  std::vector<double> force{0.0, 0.0, 0.0};
  double rate_hz = -1.0;  // per mode: flood 0 (as fast as it goes), duplicate 1000
  double duration_s = 10.0;
  std::uint64_t seed = 1;
  bool light_qos = false;
  common::DdsCli dds;
  app.add_option("--mode", mode, "flood (random source ids) or duplicate (a second writer)")
      ->check(CLI::IsMember({"flood", "duplicate"}))
      ->capture_default_str();
  app.add_option("--device-name", device, "device name (topic prefix)")->capture_default_str();
  app.add_option("--source-id", source_id, "duplicate: the source id to write as")
      ->capture_default_str();
  app.add_option("--force", force, "duplicate: the force x,y,z [N]")
      ->delimiter(',')
      ->expected(3)
      ->check(CLI::Range(-100.0, 100.0));
  app.add_option("--rate", rate_hz,
                 "samples per second (0: as fast as one process goes; default: flood 0, "
                 "duplicate 1000)")
      ->check(CLI::Range(0.0, 1e6));
  app.add_option("--duration", duration_s, "wall seconds to write")
      ->check(CLI::Range(0.0, 86400.0))
      ->capture_default_str();
  app.add_option("--seed", seed, "flood: seed of the source-id generator")->capture_default_str();
  app.add_flag("--light-qos", light_qos,
               "write with the cdhd.stream.light writer profile (a master run with "
               "--stream-qos light); default: the specified servo_cf profile, which matches both");
  common::add_dds_options(app, dds);
  common::add_version_flag(app, "cdhd-wire-fault");
  CLI11_PARSE(app, argc, argv);
  const bool flood = mode == "flood";
  if (rate_hz < 0.0) rate_hz = flood ? 0.0 : 1000.0;

  std::uint64_t written = 0, failed = 0;
  double elapsed_s = 0.0;
  try {
    common::Participant participant(common::participant_options(dds, "cdhd-wire-fault-" + mode));
    common::Writer<cdhd::ForceCommand> writer(
        participant, common::topics::topic_name(device, common::topics::kServoCf),
        light_qos ? common::topics::kLightStreamWriterProfile
                  : common::topics::kServoCf.writer_profile);
    std::mt19937_64 rng(seed);
    std::uniform_int_distribution<std::uint32_t> ids(kFirstFloodId, UINT32_MAX);
    msg::ForceCommand c{};
    c.source_id = source_id;
    for (int k = 0; k < 3; ++k) c.force[k] = force[static_cast<std::size_t>(k)];
    const auto start = Clock::now();
    const auto end = start + std::chrono::duration_cast<Clock::duration>(
                                 std::chrono::duration<double>(duration_s));
    const auto period = rate_hz > 0.0 ? std::chrono::duration_cast<Clock::duration>(
                                            std::chrono::duration<double>(1.0 / rate_hz))
                                      : Clock::duration::zero();
    auto next = start;
    for (std::uint64_t n = 0;; ++n) {
      const auto now = Clock::now();
      if (now >= end) break;
      if ((n & 1023) == 0 && common::wait_termination_signal(signals, std::chrono::milliseconds(0)))
        break;
      if (flood) c.source_id = ids(rng);
      c.header.stamp_ns = 0;  // stamped by the writer
      (writer.write(c) ? written : failed) += 1;
      if (period > Clock::duration::zero()) {
        next += period;
        if (next < now) next = now;  // late: no burst to catch up
        std::this_thread::sleep_until(next);
      }
    }
    elapsed_s = std::chrono::duration<double>(Clock::now() - start).count();
  } catch (const std::exception& e) {
    spdlog::error("cdhd-wire-fault: {}", e.what());
    return 2;
  }
  const double rate = elapsed_s > 0.0 ? static_cast<double>(written) / elapsed_s : 0.0;
  if (flood) {
    std::printf(
        "cdhd-wire-fault: flood wrote %llu samples of random source ids (seed %llu) to "
        "%s/servo_cf in %.1f s (%.0f/s), %llu write failures\n",
        static_cast<unsigned long long>(written), static_cast<unsigned long long>(seed),
        device.c_str(), elapsed_s, rate, static_cast<unsigned long long>(failed));
  } else {
    std::printf(
        "cdhd-wire-fault: duplicate wrote %llu samples as source %u (force %.2f,%.2f,%.2f N) to "
        "%s/servo_cf in %.1f s (%.0f/s), %llu write failures\n",
        static_cast<unsigned long long>(written), source_id, force[0], force[1], force[2],
        device.c_str(), elapsed_s, rate, static_cast<unsigned long long>(failed));
  }
  std::fflush(stdout);
  return 0;
}
