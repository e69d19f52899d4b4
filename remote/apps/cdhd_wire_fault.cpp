// `cdhd-wire-fault`: a hostile or duplicated writer of <device>/servo_cf, for tests and fault
// plans (docs/dds.md, "A hostile or duplicated writer"). Two modes:
//   flood      valid, finite force commands of random source ids (a seeded generator, ids
//              from kFirstFloodId up, so never a configured id), as fast as one process goes
//              (--rate 0, the default) or at --rate Hz: the master must stay bounded in
//              memory and keep rendering its configured sources;
//   duplicate  valid commands of --force as source --source-id at --rate Hz (default 1000),
//              beside the real writer of that id: the master must refuse the second writer,
//              hold and fade the source, and never step.
// It prints one final line with what it wrote and exits 0 (the exit-code table of every
// executable: 2 a command-line error, 1 a set-up error such as a participant refused).

#include <CLI/CLI.hpp>
#include <cdhd/common/app.hpp>
#include <cdhd/common/dds.hpp>
#include <cdhd/common/dds_cli.hpp>
#include <cdhd/common/signals.hpp>
#include <cdhd/common/topics.hpp>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <optional>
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

/// What to write, from the command line.
struct WireFault {
  bool flood = true;
  std::string device = "cdhd";
  std::uint32_t source_id = 1;
  std::vector<double> force{0.0, 0.0, 0.0};
  double rate_hz = 0.0;  // 0: as fast as one process goes
  double duration_s = 10.0;
  std::uint64_t seed = 1;
  bool light_qos = false;
};

/// What was written.
struct Written {
  std::uint64_t samples = 0, failed = 0;
  double elapsed_s = 0.0;
  std::uint32_t domain = 0;
};

/// Writes <device>/servo_cf as `w` says until its duration or SIGINT / SIGTERM.
Written write_servo_cf(const WireFault& w, const common::DdsCli& dds, const sigset_t& signals) {
  common::Participant participant(common::participant_options(
      dds, std::string("cdhd-wire-fault-") + (w.flood ? "flood" : "duplicate")));
  common::Writer<cdhd::ForceCommand> writer(
      participant, common::topics::topic_name(w.device, common::topics::kServoCf),
      w.light_qos ? common::topics::kLightStreamWriterProfile
                  : common::topics::kServoCf.writer_profile);
  std::mt19937_64 rng(w.seed);
  std::uniform_int_distribution<std::uint32_t> ids(kFirstFloodId, UINT32_MAX);
  msg::ForceCommand c{};
  c.source_id = w.source_id;
  for (int k = 0; k < 3; ++k) c.force[k] = w.force[static_cast<std::size_t>(k)];
  Written out;
  out.domain = participant.domain_id();
  const auto start = Clock::now();
  const auto end = start + std::chrono::duration_cast<Clock::duration>(
                               std::chrono::duration<double>(w.duration_s));
  const auto period = w.rate_hz > 0.0 ? std::chrono::duration_cast<Clock::duration>(
                                            std::chrono::duration<double>(1.0 / w.rate_hz))
                                      : Clock::duration::zero();
  auto next = start;
  for (std::uint64_t n = 0;; ++n) {
    const auto now = Clock::now();
    if (now >= end) break;
    if ((n & 1023) == 0 && common::wait_termination_signal(signals, std::chrono::milliseconds(0)))
      break;
    if (w.flood) c.source_id = ids(rng);
    c.header.stamp_ns = 0;  // stamped by the writer
    (writer.write(c) ? out.samples : out.failed) += 1;
    if (period > Clock::duration::zero()) {
      next += period;
      if (next < now) next = now;  // late: no burst to catch up
      std::this_thread::sleep_until(next);
    }
  }
  out.elapsed_s = std::chrono::duration<double>(Clock::now() - start).count();
  return out;
}

/// The one final line.
void print_written(const WireFault& w, const Written& n) {
  const double rate = n.elapsed_s > 0.0 ? static_cast<double>(n.samples) / n.elapsed_s : 0.0;
  if (w.flood) {
    std::printf(
        "cdhd-wire-fault: flood wrote %llu samples of random source ids (seed %llu) to "
        "%s/servo_cf on domain %u in %.1f s (%.0f/s), %llu write failures\n",
        static_cast<unsigned long long>(n.samples), static_cast<unsigned long long>(w.seed),
        w.device.c_str(), n.domain, n.elapsed_s, rate, static_cast<unsigned long long>(n.failed));
  } else {
    std::printf(
        "cdhd-wire-fault: duplicate wrote %llu samples as source %u (force %.2f,%.2f,%.2f N) to "
        "%s/servo_cf on domain %u in %.1f s (%.0f/s), %llu write failures\n",
        static_cast<unsigned long long>(n.samples), w.source_id, w.force[0], w.force[1], w.force[2],
        w.device.c_str(), n.domain, n.elapsed_s, rate, static_cast<unsigned long long>(n.failed));
  }
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  const sigset_t signals = common::block_termination_signals();
  common::App start(
      "cdhd-wire-fault",
      "cdhd-wire-fault: a hostile writer of <device>/servo_cf for tests and fault plans: "
      "--mode flood writes random source ids, --mode duplicate writes as --source-id beside "
      "its real writer");
  CLI::App& app = start.cli();
  WireFault w;
  std::string mode = "flood";
  std::optional<double> rate_hz;  // per mode: flood 0 (as fast as it goes), duplicate 1000
  std::string stream_qos = "spec";
  common::DdsCli dds;
  app.add_option("--mode", mode, "flood (random source ids) or duplicate (a second writer)")
      ->check(CLI::IsMember({"flood", "duplicate"}))
      ->capture_default_str();
  common::add_device_name(start, w.device)->capture_default_str();
  app.add_option("--source-id", w.source_id, "duplicate: the source id to write as")
      ->capture_default_str();
  app.add_option("--force", w.force, "duplicate: the force x,y,z [N]")
      ->delimiter(',')
      ->expected(3)
      ->check(common::finite_in(-100.0, 100.0));
  app.add_option("--rate", rate_hz,
                 "samples per second (0: as fast as one process goes; default: flood 0, "
                 "duplicate 1000)")
      ->check(common::finite_in(0.0, 1e6));
  start.add_duration("wall seconds to write (default: 10)");
  app.add_option("--seed", w.seed, "flood: seed of the source-id generator")->capture_default_str();
  common::add_stream_qos(start, stream_qos)->capture_default_str();
  common::add_dds_options(start, dds);
  app.footer(
      "\n--stream-qos light writes with the cdhd.stream.light writer profile (a master run with "
      "--stream-qos light); spec, the default, the specified servo_cf profile, which matches "
      "both.");
  if (const int rc = start.parse(argc, argv); rc >= 0) return rc;
  w.flood = mode == "flood";
  w.rate_hz = rate_hz.value_or(w.flood ? 0.0 : 1000.0);
  if (start.duration_s() > 0.0) w.duration_s = start.duration_s();
  w.light_qos = common::is_light_stream_qos(stream_qos);
  return start.run([&] {
    print_written(w, write_servo_cf(w, dds, signals));
    return common::code(common::Exit::kOk);
  });
}
