// `cdhd-bench-rtt`: pose -> force round trip through the echo node (`cdhd-echo`, a separate
// process) at a fixed rate over real Fast DDS, and in the same run the raw DDS ping-pong
// round trip of Cyclone DDS's `ddsperf` (ping / pong processes) as the floor.
//
// Our round trip: the bench stamps each pose (header.stamp_ns), the echo node copies that
// stamp into its force command, and the bench takes the difference on the Fast DDS thread
// that delivers the answer (one clock, so no synchronisation error).
// ddsperf prints half the round trip ((t_pong - t_ping) / 2, per second); the floor below
// is twice those figures.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <cdhd/common/dds.hpp>
#include <cdhd/common/dds_cli.hpp>
#include <cdhd/common/process.hpp>
#include <cdhd/common/sample_stats.hpp>
#include <cdhd/common/signals.hpp>
#include <cdhd/common/topics.hpp>
#include <cdhd/common/version.hpp>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <iostream>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace {

namespace common = cdhd::common;
namespace msg = cdhd::common::msg;
namespace topics = cdhd::common::topics;

using Percentiles = common::SampleSummary;

std::string loadavg() {
  std::ifstream in("/proc/loadavg");
  std::string line;
  std::getline(in, line);
  return line + "\n";
}

std::string machine() {
  std::ifstream cpu("/proc/cpuinfo");
  std::string line, model;
  while (std::getline(cpu, line)) {
    if (line.rfind("model name", 0) == 0) {
      model = line.substr(line.find(':') + 2);
      break;
    }
  }
  char host[256] = {};
  gethostname(host, sizeof host - 1);
  return std::to_string(std::thread::hardware_concurrency()) + " cores, " + model + ", host " +
         host;
}

int g_fifo_priority = 0;       // > 0: every measured process runs SCHED_FIFO at this priority
int g_publisher_priority = 0;  // > 0: SCHED_FIFO for the publisher thread of post mode

/// Starts a measured process (SCHED_FIFO at g_fifo_priority when set).
common::ChildProcess spawn(const std::vector<std::string>& args, bool capture,
                           const std::vector<std::string>& extra_env) {
  common::SpawnOptions o;
  o.capture_stdout = capture;
  o.extra_env = extra_env;
  o.fifo_priority = g_fifo_priority;
  return common::ChildProcess::spawn(args, o);
}

void sleep_until(timespec& t, long period_ns) {
  t.tv_nsec += period_ns;
  while (t.tv_nsec >= 1000000000L) {
    t.tv_nsec -= 1000000000L;
    ++t.tv_sec;
  }
  clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &t, nullptr);
}

struct OursResult {
  Percentiles rtt_us;
  Percentiles per_second_us;  // count-weighted means of per-second percentiles (as ddsperf)
  std::size_t sent = 0;
  std::size_t answered = 0;
  std::uint64_t lost_gaps = 0;
  std::uint64_t deadline_missed = 0;
};

/// Our round trip: poses at `rate_hz` for `duration_s` after a 1 s warm-up.
OursResult run_ours(const cdhd::common::DdsCli& dds, const std::string& echo_path, double rate_hz,
                    double duration_s, bool post, bool light) {
  const std::string dev = "bench" + std::to_string(getpid()) + (post ? "p" : "d");
  std::vector<std::string> echo_args = {echo_path,
                                        "--device",
                                        dev,
                                        "--source-id",
                                        "7",
                                        "--stiffness",
                                        "100",
                                        "--profile",
                                        dds.profile,
                                        "--profiles-file",
                                        dds.profiles_file,
                                        "--duration",
                                        std::to_string(duration_s + 30.0)};
  if (light) echo_args.push_back("--light-qos");
  if (dds.domain) {
    echo_args.push_back("--domain");
    echo_args.push_back(std::to_string(*dds.domain));
  }
  common::ChildProcess echo = spawn(echo_args, false, {});

  const auto warmup = static_cast<std::size_t>(rate_hz);  // 1 s
  const auto measured = static_cast<std::size_t>(rate_hz * duration_s);
  const std::size_t total = warmup + measured;
  std::vector<std::atomic<std::int64_t>> rtt_ns(total + 2);
  for (auto& r : rtt_ns) r.store(-1, std::memory_order_relaxed);

  OursResult result;
  {
    common::Participant participant(cdhd::common::participant_options(dds, "cdhd-bench-rtt"));
    common::WriterOptions wopt;
    wopt.publisher_thread = post;
    wopt.publisher_priority = g_publisher_priority;
    common::Writer<cdhd::PoseGrasp> writer(
        participant, topics::topic_name(dev, topics::kMeasuredCp),
        light ? topics::kLightStreamWriterProfile : topics::kMeasuredCp.writer_profile, wopt);
    common::ReaderOptions<cdhd::ForceCommand> ropt;
    ropt.on_sample = [&](const msg::ForceCommand& f, std::size_t) {
      const std::uint64_t now = common::wire_clock_ns();
      if (f.pose_seq >= 1 && f.pose_seq < rtt_ns.size()) {
        rtt_ns[f.pose_seq].store(static_cast<std::int64_t>(now - f.pose_stamp_ns),
                                 std::memory_order_relaxed);
      }
    };
    if (light) ropt.deadline = topics::kStreamDeadline;  // enforced by the layer instead
    common::Reader<cdhd::ForceCommand> reader(
        participant, topics::topic_name(dev, topics::kServoCf),
        light ? topics::kLightStreamReaderProfile : topics::kServoCf.reader_profile, ropt);
    if (!writer.wait_for_matched(1, std::chrono::seconds(10)) ||
        !reader.wait_for_matched(1, std::chrono::seconds(10))) {
      echo.signal(SIGTERM);
      (void)echo.wait();
      throw std::runtime_error("echo node did not match within 10 s");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));

    const long period_ns = static_cast<long>(1e9 / rate_hz);
    timespec t{};
    clock_gettime(CLOCK_MONOTONIC, &t);
    msg::PoseGrasp pose;
    pose.device_id = msg::device_id_for(dev);  // the device the echo serves
    for (std::size_t i = 0; i < total; ++i) {
      sleep_until(t, period_ns);
      const double phase = 2.0 * M_PI * static_cast<double>(i) / rate_hz;
      pose.position = {0.05 * std::sin(phase), 0.05 * std::cos(phase), 0.0};
      pose.header.stamp_ns = 0;
      if (post) {
        (void)writer.post(pose);
      } else {
        (void)writer.write(pose);
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    result.deadline_missed = reader.stats().deadline_missed;
  }
  echo.signal(SIGTERM);
  (void)echo.wait();

  std::vector<double> us, window;
  us.reserve(measured);
  const auto per_second = static_cast<std::size_t>(rate_hz);
  double weight = 0.0;
  auto close_window = [&] {
    if (window.empty()) return;
    const Percentiles w = common::summarise_samples(window);
    const double n = static_cast<double>(w.count);
    result.per_second_us.p50 += w.p50 * n;
    result.per_second_us.p90 += w.p90 * n;
    result.per_second_us.p99 += w.p99 * n;
    result.per_second_us.mean += w.mean * n;
    result.per_second_us.max = std::max(result.per_second_us.max, w.max);
    weight += n;
    window.clear();
  };
  for (std::size_t seq = warmup + 1; seq <= total; ++seq) {
    const std::int64_t r = rtt_ns[seq].load(std::memory_order_relaxed);
    if (r >= 0) {
      us.push_back(static_cast<double>(r) / 1e3);
      window.push_back(us.back());
    }
    if ((seq - warmup) % per_second == 0) close_window();
  }
  close_window();
  if (weight > 0.0) {
    result.per_second_us.p50 /= weight;
    result.per_second_us.p90 /= weight;
    result.per_second_us.p99 /= weight;
    result.per_second_us.mean /= weight;
    result.per_second_us.count = static_cast<std::size_t>(weight);
  }
  result.sent = measured;
  result.answered = us.size();
  result.rtt_us = common::summarise_samples(std::move(us));
  return result;
}

struct DdsperfResult {
  bool ok = false;
  std::string error;
  std::size_t intervals = 0;
  std::uint64_t count = 0;
  // Round trip (2x ddsperf's figures), count-weighted mean of the per-second percentiles,
  // and the worst per-second p99 / max.
  double p50 = 0, p90 = 0, p99 = 0, p99_worst = 0, max = 0, mean = 0;
  std::uint64_t timeouts = 0;
};

DdsperfResult run_ddsperf(const std::string& ddsperf, double duration_s, std::uint32_t domain) {
  DdsperfResult r;
  const std::string uri =
      "CYCLONEDDS_URI=<CycloneDDS><Domain id=\"any\"><General><Interfaces>"
      "<NetworkInterface name=\"lo\"/></Interfaces><AllowMulticast>false</AllowMulticast>"
      "</General><Discovery><ParticipantIndex>auto</ParticipantIndex><Peers>"
      "<Peer address=\"127.0.0.1\"/></Peers><MaxAutoParticipantIndex>20</MaxAutoParticipantIndex>"
      "</Discovery></Domain></CycloneDDS>";
  const int seconds = static_cast<int>(std::ceil(duration_s)) + 1;  // first second: discovery
  try {
    common::ChildProcess pong =
        spawn({ddsperf, "-D", std::to_string(seconds + 2), "-i", std::to_string(domain), "pong"},
              true, {uri});
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    common::ChildProcess ping = spawn(
        {ddsperf, "-D", std::to_string(seconds), "-i", std::to_string(domain), "ping", "1000Hz"},
        true, {uri});
    const std::string out = ping.read_output();
    (void)ping.wait();
    pong.signal(SIGTERM);
    (void)pong.read_output();
    (void)pong.wait();

    const std::regex line(
        R"(size \d+ mean ([\d.]+)us min ([\d.]+)us 50% ([\d.]+)us 90% ([\d.]+)us 99% ([\d.]+)us max ([\d.]+)us cnt (\d+))");
    std::istringstream in(out);
    std::string l;
    bool first = true;
    double w50 = 0, w90 = 0, w99 = 0, wmean = 0;
    while (std::getline(in, l)) {
      if (l.find("timed out") != std::string::npos) ++r.timeouts;
      std::smatch m;
      if (!std::regex_search(l, m, line)) continue;
      if (first) {  // discovery / warm-up second
        first = false;
        continue;
      }
      const double cnt = std::stod(m[7]);
      wmean += 2.0 * std::stod(m[1]) * cnt;
      w50 += 2.0 * std::stod(m[3]) * cnt;
      w90 += 2.0 * std::stod(m[4]) * cnt;
      w99 += 2.0 * std::stod(m[5]) * cnt;
      r.p99_worst = std::max(r.p99_worst, 2.0 * std::stod(m[5]));
      r.max = std::max(r.max, 2.0 * std::stod(m[6]));
      r.count += static_cast<std::uint64_t>(cnt);
      ++r.intervals;
    }
    if (r.count == 0) {
      r.error = "no latency lines in ddsperf output:\n" + out;
      return r;
    }
    const double n = static_cast<double>(r.count);
    r.mean = wmean / n;
    r.p50 = w50 / n;
    r.p90 = w90 / n;
    r.p99 = w99 / n;
    r.ok = true;
  } catch (const std::exception& e) {
    r.error = e.what();
  }
  return r;
}

void print_ours(const char* label, const OursResult& o) {
  std::printf(
      "%-28s n=%zu answered=%zu lost=%zu  p50 %7.1f  p90 %7.1f  p99 %7.1f  max %8.1f  mean %7.1f us"
      "  (deadline misses seen by the bench: %llu)\n",
      label, o.sent, o.answered, o.sent - o.answered, o.rtt_us.p50, o.rtt_us.p90, o.rtt_us.p99,
      o.rtt_us.max, o.rtt_us.mean, static_cast<unsigned long long>(o.deadline_missed));
  std::printf(
      "%-28s per-second percentiles (weighted, like ddsperf's): p50 %7.1f  p90 %7.1f  "
      "p99 %7.1f us\n",
      "", o.per_second_us.p50, o.per_second_us.p90, o.per_second_us.p99);
}

}  // namespace

int main(int argc, char** argv) {
  (void)cdhd::common::block_termination_signals();
  CLI::App app{"cdhd-bench-rtt: pose -> force round trip through cdhd-echo vs. ddsperf ping-pong"};
  cdhd::common::add_version_flag(app, "cdhd-bench-rtt");
  cdhd::common::DdsCli dds;
  dds.profile = "cdhd.participant.loopback";
  dds.domain = 78;
  cdhd::common::add_dds_options(app, dds);
  double duration_s = 10.0;
  double rate_hz = 1000.0;
  std::string mode = "both";
  std::string echo_path = common::executable_dir() + "/../remote/cdhd-echo";
  std::string ddsperf = "ddsperf";
  std::uint32_t ddsperf_domain = 79;
  bool no_ddsperf = false;
  app.add_option("--duration", duration_s, "measured seconds per run (after 1 s warm-up)")
      ->check(CLI::Range(1.0, 3600.0))
      ->capture_default_str();
  app.add_option("--rate", rate_hz, "pose rate [Hz]")
      ->check(CLI::Range(10.0, 10000.0))
      ->capture_default_str();
  app.add_option("--mode", mode,
                 "write: loop thread calls DataWriter::write; post: loop posts "
                 "to the publisher thread (what the master does); both")
      ->check(CLI::IsMember({"write", "post", "both"}))
      ->capture_default_str();
  app.add_option("--echo", echo_path, "cdhd-echo executable")->capture_default_str();
  app.add_option("--ddsperf", ddsperf, "Cyclone DDS ddsperf executable")->capture_default_str();
  app.add_option("--ddsperf-domain", ddsperf_domain, "domain id for ddsperf")
      ->check(CLI::Range(0, 232))
      ->capture_default_str();
  app.add_flag("--no-ddsperf", no_ddsperf, "skip the ddsperf floor");
  app.add_option("--publisher-fifo", g_publisher_priority,
                 "post mode: SCHED_FIFO priority of the writer's publisher thread only (as the "
                 "master may do), everything else normal")
      ->check(CLI::Range(0, 99));
  std::string stream_qos = "spec";
  app.add_option("--stream-qos", stream_qos,
                 "spec: cdhd.stream profiles (DDS deadline 2 ms, manual liveliness); light: "
                 "cdhd.stream.light profiles, the bench's reader enforces the 2 ms deadline")
      ->check(CLI::IsMember({"spec", "light"}))
      ->capture_default_str();
  int repeat = 1;
  app.add_option("--repeat", repeat, "repetitions, ours and ddsperf interleaved")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  app.add_option("--fifo", g_fifo_priority,
                 "run this process (all its DDS threads), cdhd-echo and ddsperf with SCHED_FIFO "
                 "at this priority (0: normal scheduling); on a shared machine")
      ->check(CLI::Range(0, 99));
  CLI11_PARSE(app, argc, argv);
  const bool light = stream_qos == "light";
  if (g_fifo_priority > 0) {
    sched_param sp{};
    sp.sched_priority = g_fifo_priority;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
      std::cerr << "cdhd-bench-rtt: --fifo: SCHED_FIFO not permitted: " << std::strerror(errno)
                << "\n";
      return 1;
    }
  }

  std::printf("machine: %s\n", machine().c_str());
  std::printf("scheduling: %s\n", g_fifo_priority > 0
                                      ? ("SCHED_FIFO " + std::to_string(g_fifo_priority) +
                                         " for every measured process")
                                            .c_str()
                                      : "normal (SCHED_OTHER)");
  if (g_publisher_priority > 0) {
    std::printf("post mode: publisher thread SCHED_FIFO %d\n", g_publisher_priority);
  }
  std::printf("stream QoS: %s\n",
              light ? "light (no DDS deadline/liveliness; deadline in the layer)"
                    : "spec (DDS deadline 2 ms, MANUAL_BY_TOPIC liveliness 100 ms)");
  std::printf(
      "ours: %s, profile %s, domain %u, %.0f Hz, %.0f s measured per mode, "
      "PoseGrasp %zu B / ForceCommand %zu B payload fields\n",
      "Fast DDS 2.9.1", dds.profile.c_str(), dds.domain.value_or(0), rate_hz, duration_s,
      sizeof(msg::PoseGrasp), sizeof(msg::ForceCommand));
  std::fflush(stdout);
  try {
    // Repetitions interleave ours and ddsperf, so that both see the same machine; the
    // summary takes medians over the repetitions.
    std::vector<std::string> labels;
    std::vector<std::vector<double>> p50s, p99s, ratio50, ratio99;
    std::vector<double> floor50, floor99;
    for (int rep = 1; rep <= repeat; ++rep) {
      std::printf("-- repetition %d/%d, load average %s", rep, repeat, loadavg().c_str());
      std::vector<std::pair<std::string, OursResult>> ours;
      if (mode == "write" || mode == "both") {
        ours.emplace_back("ours (write)",
                          run_ours(dds, echo_path, rate_hz, duration_s, false, light));
        print_ours("ours (loop write):", ours.back().second);
        std::fflush(stdout);
      }
      if (mode == "post" || mode == "both") {
        ours.emplace_back("ours (post)",
                          run_ours(dds, echo_path, rate_hz, duration_s, true, light));
        print_ours("ours (post -> publisher):", ours.back().second);
        std::fflush(stdout);
      }
      if (labels.empty()) {
        for (const auto& o : ours) labels.push_back(o.first);
        p50s.resize(ours.size());
        p99s.resize(ours.size());
        ratio50.resize(ours.size());
        ratio99.resize(ours.size());
      }
      for (std::size_t i = 0; i < ours.size(); ++i) {
        p50s[i].push_back(ours[i].second.rtt_us.p50);
        p99s[i].push_back(ours[i].second.rtt_us.p99);
      }
      if (no_ddsperf) continue;
      const DdsperfResult floor = run_ddsperf(ddsperf, duration_s, ddsperf_domain);
      if (!floor.ok) {
        std::printf("ddsperf floor: FAILED: %s\n", floor.error.c_str());
        return 2;
      }
      std::printf(
          "%-28s n=%llu over %zu s, timeouts %llu  p50 %7.1f  p90 %7.1f  p99 %7.1f "
          "(worst second %.1f)  max %8.1f  mean %7.1f us  (round trip = 2 x ddsperf's "
          "figures; count-weighted per-second percentiles)\n",
          "ddsperf ping 1000Hz / pong:", static_cast<unsigned long long>(floor.count),
          floor.intervals, static_cast<unsigned long long>(floor.timeouts), floor.p50, floor.p90,
          floor.p99, floor.p99_worst, floor.max, floor.mean);
      floor50.push_back(floor.p50);
      floor99.push_back(floor.p99);
      for (std::size_t i = 0; i < ours.size(); ++i) {
        // Ratios on like-for-like figures: per-second percentiles on both sides.
        const Percentiles& w = ours[i].second.per_second_us;
        ratio50[i].push_back(w.p50 / floor.p50);
        ratio99[i].push_back(w.p99 / floor.p99);
        std::printf("%s / ddsperf (per-second percentiles): p50 %.2fx  p90 %.2fx  p99 %.2fx\n",
                    labels[i].c_str(), w.p50 / floor.p50, w.p90 / floor.p90, w.p99 / floor.p99);
      }
      std::fflush(stdout);
    }
    auto median = [](std::vector<double> v) {
      if (v.empty()) return 0.0;
      std::sort(v.begin(), v.end());
      return v[v.size() / 2];
    };
    std::printf("== summary: medians over %d repetition(s) of %.0f s\n", repeat, duration_s);
    if (!floor50.empty()) {
      std::printf("ddsperf round trip: p50 %.1f us, p99 %.1f us\n", median(floor50),
                  median(floor99));
    }
    for (std::size_t i = 0; i < labels.size(); ++i) {
      const double m50 = median(p50s[i]), m99 = median(p99s[i]);
      std::printf("%s: p50 %.1f us (target <= 100: %s), p99 %.1f us (target <= 300: %s)",
                  labels[i].c_str(), m50, m50 <= 100.0 ? "met" : "MISSED", m99,
                  m99 <= 300.0 ? "met" : "MISSED");
      if (!ratio50[i].empty()) {
        const double r50 = median(ratio50[i]);
        std::printf(", ratio to ddsperf p50 %.2fx (target <= 3x: %s), p99 %.2fx", r50,
                    r50 <= 3.0 ? "met" : "MISSED", median(ratio99[i]));
      }
      std::printf("\n");
    }
  } catch (const std::exception& e) {
    std::cerr << "cdhd-bench-rtt: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
