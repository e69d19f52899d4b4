// `cdhd-bench`: latency and dropout of each haptic path, modelled on Apex.AI's
// performance_test, against Cyclone DDS's `ddsperf` ping-pong in the same run as the floor.
//
// The bench plays the master on the wire: it publishes PoseGrasp on <dev>/measured_cp at a
// fixed rate (each stamped) and receives ForceCommand on <dev>/servo_cf. It starts the far
// end of each path itself (separate processes):
//   echo    pose -> cdhd-echo -> bench
//   env     pose -> cdhd-virtual-env -> bench
//   mapper  pose -> cdhd-mapper -> cdhd-robot-sim -> cdhd-mapper -> bench (end to end: the
//           robot state carries the servo_cp it applied, the mapper the pose behind that
//           servo_cp, ForceCommand::origin_stamp_ns)
// A pose is "received" when its first answer arrives (echo, env: the answer's pose_seq;
// mapper: the answer's origin_stamp_ns); its latency is the arrival time minus its stamp,
// taken on the Fast DDS thread that delivers the answer (one clock). "lost" = sent -
// received, counted after a drain (nothing in flight): lost on the wire, superseded in a
// node's newest-value read (the env and mapper loops), or never sent (superseded in the
// bench's own hand-off to its publisher thread: "dropped before sending", counted apart).
//
// Output in --out DIR: summary.json, <path>.csv (per second), <path>_samples.csv (every
// received pose), the nodes' logs; --png: bench.png by deploy/tools/plot_bench.py.
#include <sys/utsname.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <cdhd/common/cli_checks.hpp>
#include <cdhd/common/clock.hpp>
#include <cdhd/common/dds.hpp>
#include <cdhd/common/dds_cli.hpp>
#include <cdhd/common/deploy_paths.hpp>
#include <cdhd/common/errors.hpp>
#include <cdhd/common/process.hpp>
#include <cdhd/common/realtime.hpp>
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
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace {

namespace common = cdhd::common;
namespace msg = cdhd::common::msg;
namespace topics = cdhd::common::topics;
namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

constexpr double kGoalP50Ratio = 1.5;  // our p50 <= 1.5 x ddsperf's round-trip p50
constexpr double kGoalP99Ratio = 2.0;  // our p99 <= 2 x ddsperf's round-trip p99

std::string loadavg() {
  std::ifstream in("/proc/loadavg");
  std::string line;
  std::getline(in, line);
  return line;
}

Json machine() {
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
  utsname u{};
  uname(&u);
  return Json{{"cores", std::thread::hardware_concurrency()},
              {"cpu", model},
              {"host", host},
              {"kernel", std::string(u.sysname) + " " + u.release}};
}

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

int g_fifo_priority = 0;  // > 0: every started process runs SCHED_FIFO at this priority

common::ChildProcess spawn(const std::vector<std::string>& args, const std::string& log_file,
                           bool capture = false, const std::vector<std::string>& extra_env = {}) {
  common::SpawnOptions o;
  o.capture_stdout = capture;
  o.log_file = log_file;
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

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw common::Error(path, "cannot be read");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  if (!out) throw common::Error(path, "cannot be written");
}

/// The first line `key: value` (top level or indented) with its value set to `v`, the
/// comment kept.
std::string set_yaml_key(const std::string& text, const std::string& key, const std::string& v) {
  std::istringstream in(text);
  std::string line, out;
  bool done = false;
  while (std::getline(in, line)) {
    const std::size_t k = line.find_first_not_of(" \t");
    if (!done && k != std::string::npos && line.compare(k, key.size() + 1, key + ":") == 0) {
      const std::size_t hash = line.find('#');
      line = line.substr(0, k + key.size() + 1) + " " + v +
             (hash == std::string::npos ? "" : "  " + line.substr(hash));
      done = true;
    }
    out += line + "\n";
  }
  if (!done) throw common::ConfigError(key, "not a key of the node's config");
  return out;
}

struct Settings {
  common::DdsCli dds;
  double rate_hz = 1000.0;
  double duration_s = 10.0;
  double warmup_s = 1.0;
  double drain_s = 0.5;
  bool post = true;  // the bench's pacing thread posts to a publisher thread (as the master)
  std::size_t handoff_depth = topics::kPoseHandoffDepth;  // post mode: as the master's
  bool light = true;     // cdhd.stream.light profiles (as deploy/system/system.yaml)
  std::string bin_dir;   // the nodes' executables
  int dds_priority = 0;  // > 0: every process's DDS side SCHED_FIFO (realtime.dds_priority)
};

const char* path_description(const std::string& p) {
  if (p == "echo") return "pose -> cdhd-echo -> bench";
  if (p == "env") return "pose -> cdhd-virtual-env -> bench";
  return "pose -> cdhd-mapper -> cdhd-robot-sim -> cdhd-mapper -> bench";
}

/// One path's raw results (indexed by the bench's pose seq, 1-based).
struct PathRun {
  std::string name;
  std::size_t warmup = 0, total = 0;
  std::vector<std::atomic<std::uint64_t>> stamp;  // pose stamps (written before post)
  std::vector<std::atomic<std::int64_t>> rtt_ns;  // first end-to-end answer (-1: none)
  std::vector<std::atomic<std::int64_t>> hop_ns;  // mapper: first answer by pose_seq
  // Stages of the first answer naming the pose (pose_seq): when the bench's publishing thread
  // called DataWriter::write, and the far end's stamp on that answer (its writer's post or
  // write). One host, one clock (CLOCK_REALTIME, as the stamps).
  std::vector<std::atomic<std::uint64_t>> write_ns, answer_stamp;
  std::atomic<std::uint64_t> answers{0}, unmatched{0}, foreign{0}, posted_seq{0};
  common::WriterStats writer;
  common::ReaderStats reader;
  Json processes = Json::array();
  std::string error;

  PathRun(std::string n, std::size_t w, std::size_t t)
      : name(std::move(n)),
        warmup(w),
        total(t),
        stamp(t + 2),
        rtt_ns(t + 2),
        hop_ns(t + 2),
        write_ns(t + 2),
        answer_stamp(t + 2) {
    for (auto& r : rtt_ns) r.store(-1, std::memory_order_relaxed);
    for (auto& r : hop_ns) r.store(-1, std::memory_order_relaxed);
  }

  /// Seq of the pose stamped `s` (stamps increase with seq), 0: none.
  std::uint64_t seq_of_stamp(std::uint64_t s) const {
    std::uint64_t lo = 1,
                  hi = std::min<std::uint64_t>(posted_seq.load(std::memory_order_acquire), total);
    while (lo <= hi) {
      const std::uint64_t mid = lo + (hi - lo) / 2;
      const std::uint64_t v = stamp[mid].load(std::memory_order_relaxed);
      if (v == s) return mid;
      if (v < s) {
        lo = mid + 1;
      } else {
        hi = mid - 1;
      }
    }
    return 0;
  }
};

struct Far {
  std::string name;
  common::ChildProcess process;
};

std::vector<std::string> dds_args(const Settings& s) {
  std::vector<std::string> a = {"--profile", s.dds.profile, "--profiles-file", s.dds.profiles_file};
  if (s.dds.domain) {
    a.push_back("--domain");
    a.push_back(std::to_string(*s.dds.domain));
  }
  if (s.light) {
    a.push_back("--stream-qos");
    a.push_back("light");
  }
  if (s.dds_priority > 0) {
    a.push_back("--dds-priority");
    a.push_back(std::to_string(s.dds_priority));
  }
  return a;
}

/// Starts the far end of `path` for device `dev`; configs and logs go to `dir`.
std::vector<Far> start_far_end(const Settings& s, const std::string& path, const std::string& dev,
                               const std::string& dir) {
  const double life_s = s.warmup_s + s.duration_s + 60.0;  // ends on SIGTERM before that
  const std::string rate = std::to_string(static_cast<int>(std::lround(s.rate_hz)));
  auto with = [&](std::vector<std::string> a) {
    for (auto& x : dds_args(s)) a.push_back(x);
    a.push_back("--duration");
    a.push_back(std::to_string(life_s));
    return a;
  };
  std::vector<Far> far;
  if (path == "echo") {
    far.push_back({"cdhd-echo", spawn(with({s.bin_dir + "/cdhd-echo", "--device-name", dev,
                                            "--source-id", "7", "--stiffness", "100"}),
                                      dir + "/cdhd-echo.log")});
  } else if (path == "env") {
    // The node's loop runs at the bench's rate: it answers the newest pose of each period.
    far.push_back({"cdhd-virtual-env",
                   spawn(with({s.bin_dir + "/cdhd-virtual-env", "--device-name", dev, "--name",
                               dev + "_ve", "--source-id", "3", "--rate", rate}),
                         dir + "/cdhd-virtual-env.log")});
  } else {
    // The shipped configs at the bench's rate; the mapper follows without the orientation
    // alignment (the bench's handle does not align with the tool).
    std::string robot_cfg = read_text(common::deploy_file("remote/robot_sim.yaml"));
    robot_cfg = set_yaml_key(robot_cfg, "rate_hz", rate);
    std::string mapper_cfg = read_text(common::deploy_file("remote/mapper.yaml"));
    mapper_cfg = set_yaml_key(mapper_cfg, "rate_hz", rate);
    mapper_cfg = set_yaml_key(mapper_cfg, "required", "false");
    write_text(dir + "/robot_sim.yaml", robot_cfg);
    write_text(dir + "/mapper.yaml", mapper_cfg);
    const std::string robot = dev + "_robot";
    far.push_back({"cdhd-robot-sim", spawn(with({s.bin_dir + "/cdhd-robot-sim", "--config",
                                                 dir + "/robot_sim.yaml", "--robot", robot}),
                                           dir + "/cdhd-robot-sim.log")});
    far.push_back({"cdhd-mapper", spawn(with({s.bin_dir + "/cdhd-mapper", "--config",
                                              dir + "/mapper.yaml", "--device-name", dev, "--robot",
                                              robot, "--name", dev + "_node", "--source-id", "2"}),
                                        dir + "/cdhd-mapper.log")});
  }
  return far;
}

void stop_far_end(std::vector<Far>& far, PathRun& run) {
  for (auto it = far.rbegin(); it != far.rend(); ++it) it->process.signal(SIGTERM);
  for (auto& f : far) {
    const int code = f.process.wait();
    run.processes.push_back(Json{{"name", f.name}, {"exit_code", code}});
  }
}

/// Runs one path: far end up, warm-up + measured poses, drain, far end down.
void run_path(const Settings& s, PathRun& run, const std::string& dir) {
  const std::string dev = "bench" + std::to_string(getpid()) + "_" + run.name;
  std::vector<Far> far = start_far_end(s, run.name, dev, dir);
  const bool mapper = run.name == "mapper";
  try {
    // --dds-priority: the participant, the writer (its publisher thread) and the reader under
    // SCHED_FIFO, as a node's realtime.dds_priority; the pacing thread keeps its scheduling.
    common::ScopedFifo dds_fifo(s.dds_priority);
    common::Participant participant(common::participant_options(s.dds, "cdhd-bench"));
    common::WriterOptions wopt;
    wopt.publisher_thread = s.post;
    wopt.handoff_depth = s.post ? s.handoff_depth : 0;
    wopt.on_write = [&run](std::uint64_t seq) {
      if (seq < run.write_ns.size()) {
        run.write_ns[seq].store(common::wire_clock_ns(), std::memory_order_relaxed);
      }
    };
    common::Writer<cdhd::PoseGrasp> writer(
        participant, topics::topic_name(dev, topics::kMeasuredCp),
        common::stream_qos(s.light, topics::kMeasuredCp).writer_profile, wopt);
    const common::StreamQos force_qos = common::stream_qos(s.light, topics::kServoCf);
    // Light: the deadline is enforced by the reader layer instead (common/stream_qos.hpp).
    common::ReaderOptions<cdhd::ForceCommand> ropt = force_qos.reader_options<cdhd::ForceCommand>();
    ropt.on_sample = [&run, mapper](const msg::ForceCommand& f, std::size_t) {
      const std::uint64_t now = common::wire_clock_ns();
      run.answers.fetch_add(1, std::memory_order_relaxed);
      const std::uint64_t posted = run.posted_seq.load(std::memory_order_acquire);
      auto first = [](std::atomic<std::int64_t>& slot, std::int64_t v) {
        std::int64_t none = -1;
        return slot.compare_exchange_strong(none, v, std::memory_order_relaxed);
      };
      // The pose this answer names (pose_seq, pose_stamp_ns): must be one of ours.
      const bool ours = f.pose_seq >= 1 && f.pose_seq <= posted &&
                        run.stamp[f.pose_seq].load(std::memory_order_relaxed) == f.pose_stamp_ns;
      if (!ours) {
        run.foreign.fetch_add(1, std::memory_order_relaxed);
        return;
      }
      const auto hop = static_cast<std::int64_t>(now - f.pose_stamp_ns);
      if (first(mapper ? run.hop_ns[f.pose_seq] : run.rtt_ns[f.pose_seq], hop)) {
        run.answer_stamp[f.pose_seq].store(f.header.stamp_ns, std::memory_order_relaxed);
      }
      if (!mapper) return;
      if (f.origin_stamp_ns == 0) return;  // the robot state behind it answers no known pose
      const std::uint64_t seq = run.seq_of_stamp(f.origin_stamp_ns);
      if (seq == 0) {
        run.unmatched.fetch_add(1, std::memory_order_relaxed);
        return;
      }
      first(run.rtt_ns[seq], static_cast<std::int64_t>(now - f.origin_stamp_ns));
    };
    common::Reader<cdhd::ForceCommand> reader(
        participant, topics::topic_name(dev, topics::kServoCf), force_qos.reader_profile, ropt);
    if (const common::FifoReport r = dds_fifo.release(); r.priority > 0 && !r.granted) {
      throw common::DdsError("--dds-priority", common::describe_dds_scheduling(r));
    }
    if (!writer.wait_for_matched(1, std::chrono::seconds(20)) ||
        !reader.wait_for_matched(1, std::chrono::seconds(20))) {
      throw common::DdsError(run.name,
                             "the far end did not match within 20 s (logs in " + dir + ")");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));

    const long period_ns = std::lround(1e9 / s.rate_hz);
    timespec t{};
    clock_gettime(CLOCK_MONOTONIC, &t);
    msg::PoseGrasp pose;
    pose.device_id = msg::device_id_for(dev);
    pose.buttons = msg::kButtonPresence;  // the mapper follows only with the presence bit
    for (std::size_t i = 1; i <= run.total; ++i) {
      sleep_until(t, period_ns);
      const double phase = 2.0 * M_PI * 0.5 * static_cast<double>(i) / s.rate_hz;  // 0.5 Hz
      pose.position = {0.02 * std::sin(phase), 0.02 * std::cos(phase) - 0.02, 0.0};
      pose.header.stamp_ns = common::wire_clock_ns();
      run.stamp[i].store(pose.header.stamp_ns, std::memory_order_relaxed);
      run.posted_seq.store(i, std::memory_order_release);  // before it can be answered
      if (s.post) {
        // The writer numbers the posts itself: a seq out of step is this code's own bug.
        if (writer.post(pose) != i) throw std::logic_error("writer seq out of step");
      } else {
        (void)writer.write(pose);
      }
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(s.drain_s));
    run.writer = writer.stats();
    run.reader = reader.stats();
  } catch (...) {
    stop_far_end(far, run);
    throw;
  }
  stop_far_end(far, run);
}

struct Floor {
  bool ok = false;
  std::string error, command;
  std::size_t intervals = 0;
  std::uint64_t count = 0, timeouts = 0;
  // Round trip (2 x ddsperf's figures): count-weighted means of the per-second percentiles,
  // the worst per-second p99, the largest max.
  double mean = 0, p50 = 0, p90 = 0, p99 = 0, p99_worst = 0, max = 0;
};

Floor run_ddsperf(const std::string& ddsperf, double rate_hz, double duration_s,
                  std::size_t payload, std::uint32_t domain, const std::string& dir) {
  Floor r;
  const std::string uri =
      "CYCLONEDDS_URI=<CycloneDDS><Domain id=\"any\"><General><Interfaces>"
      "<NetworkInterface name=\"lo\"/></Interfaces><AllowMulticast>false</AllowMulticast>"
      "</General><Discovery><ParticipantIndex>auto</ParticipantIndex><Peers>"
      "<Peer address=\"127.0.0.1\"/></Peers><MaxAutoParticipantIndex>20</MaxAutoParticipantIndex>"
      "</Discovery></Domain></CycloneDDS>";
  const int seconds = static_cast<int>(std::ceil(duration_s)) + 1;  // first second: discovery
  const std::string rate = std::to_string(static_cast<int>(std::lround(rate_hz))) + "Hz";
  std::vector<std::string> ping = {
      ddsperf, "-D",   std::to_string(seconds), "-i", std::to_string(domain), "ping",
      rate,    "size", std::to_string(payload)};
  for (const auto& a : ping) r.command += (r.command.empty() ? "" : " ") + a;
  try {
    common::ChildProcess pong =
        spawn({ddsperf, "-D", std::to_string(seconds + 3), "-i", std::to_string(domain), "pong"},
              dir + "/ddsperf-pong.log", false, {uri});
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    common::ChildProcess pinger = spawn(ping, "", true, {uri});
    const std::string out = pinger.read_output();
    (void)pinger.wait();
    pong.signal(SIGTERM);
    (void)pong.wait();
    write_text(dir + "/ddsperf-ping.log", out);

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
      r.error = "no latency lines in ddsperf output (" + dir + "/ddsperf-ping.log)";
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

Json summary_json(const common::SampleSummary& v) {
  return Json{{"count", v.count}, {"min", v.min}, {"mean", v.mean},  {"p50", v.p50},
              {"p90", v.p90},     {"p99", v.p99}, {"p99_9", v.p999}, {"max", v.max}};
}

std::string fmt(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f", v);
  return b;
}

/// A path's latencies in µs (every received pose; the mapper's first hops) and the
/// count-weighted means of the per-second p50 and p99.
struct Latencies {
  std::vector<double> all, hop;
  double w50 = 0, w99 = 0, weight = 0;
};

/// The latencies, written as they are read: the per-second CSV and the every-sample CSV.
Latencies latencies_with_csvs(const Settings& s, const PathRun& run, const std::string& out_dir) {
  const auto per_second = static_cast<std::size_t>(std::lround(s.rate_hz));
  std::ofstream csv(out_dir + "/" + run.name + ".csv");
  csv << "t_s,sent,received,lost,min_us,mean_us,p50_us,p99_us,p99_9_us,max_us\n";
  std::ofstream raw(out_dir + "/" + run.name + "_samples.csv");
  raw << "seq,t_s,latency_us\n";
  Latencies l;
  l.all.reserve(run.total - run.warmup);
  std::vector<double> window;
  std::size_t sent_window = 0, second = 0;
  auto close_window = [&] {
    if (sent_window == 0) return;
    const common::SampleSummary w = common::summarise_samples(window);
    csv << second << "," << sent_window << "," << w.count << "," << sent_window - w.count;
    if (w.count > 0) {
      csv << "," << fmt(w.min) << "," << fmt(w.mean) << "," << fmt(w.p50) << "," << fmt(w.p99)
          << "," << fmt(w.p999) << "," << fmt(w.max) << "\n";
      l.w50 += w.p50 * static_cast<double>(w.count);
      l.w99 += w.p99 * static_cast<double>(w.count);
      l.weight += static_cast<double>(w.count);
    } else {
      csv << ",,,,,,\n";
    }
    window.clear();
    sent_window = 0;
    ++second;
  };
  for (std::size_t seq = run.warmup + 1; seq <= run.total; ++seq) {
    ++sent_window;
    const std::int64_t r = run.rtt_ns[seq].load(std::memory_order_relaxed);
    if (r >= 0) {
      const double us = static_cast<double>(r) / 1e3;
      l.all.push_back(us);
      window.push_back(us);
      raw << seq << "," << static_cast<double>(seq - run.warmup - 1) / s.rate_hz << "," << fmt(us)
          << "\n";
    }
    const std::int64_t h = run.hop_ns[seq].load(std::memory_order_relaxed);
    if (h >= 0) l.hop.push_back(static_cast<double>(h) / 1e3);
    if ((seq - run.warmup) % per_second == 0) close_window();
  }
  close_window();
  return l;
}

/// Stages of the first answer naming each measured pose (the echo and env paths' whole
/// latency; the mapper's first hop).
Json stages_json(const PathRun& run, bool mapper) {
  std::vector<double> st_handoff, st_out, st_back;
  for (std::size_t seq = run.warmup + 1; seq <= run.total; ++seq) {
    const std::int64_t first = (mapper ? run.hop_ns : run.rtt_ns)[seq].load();
    const auto stamp = static_cast<double>(run.stamp[seq].load());
    const auto written = static_cast<double>(run.write_ns[seq].load());
    const auto answered = static_cast<double>(run.answer_stamp[seq].load());
    if (first < 0 || written == 0 || answered == 0) continue;
    const double received_at = stamp + static_cast<double>(first);
    st_handoff.push_back((written - stamp) / 1e3);
    st_out.push_back((answered - written) / 1e3);
    st_back.push_back((received_at - answered) / 1e3);
  }
  return Json{{"of", mapper ? "first hop (the mapper's answer naming the pose)"
                            : "the whole latency (the answer naming the pose)"},
              {"handoff", summary_json(common::summarise_samples(std::move(st_handoff)))},
              {"out_and_far_end", summary_json(common::summarise_samples(std::move(st_out)))},
              {"back", summary_json(common::summarise_samples(std::move(st_back)))},
              {"note",
               "handoff: pose stamped -> the bench's publishing thread calls "
               "DataWriter::write (the post -> publisher thread wake-up; ~0 in write mode); "
               "out_and_far_end: -> the far end stamps its answer (DDS hop out, the far "
               "end's receive path and, for env and mapper, its wait for a loop cycle); "
               "back: -> the bench receives it (the far end's hand-off to its publisher "
               "thread, the DDS hop back, the bench's receive path)"}};
}

/// Never handed to Fast DDS: superseded in the publisher-thread hand-off (post mode), over
/// the whole run (warm-up included: the counters are the writer's).
Json dropped_json(const Settings& s, const common::WriterStats& w) {
  const std::uint64_t handed = w.sent + w.failed;
  const std::uint64_t dropped = s.post && w.posted > handed ? w.posted - handed : 0;
  return Json{{"count", dropped},
              {"posted", w.posted},
              {"fraction",
               w.posted > 0 ? static_cast<double>(dropped) / static_cast<double>(w.posted) : 0.0},
              {"write_failed", w.failed},
              {"over", "warm-up and measured poses"}};
}

/// The mapper path's extra keys: where the lost ones went, its first hop.
void add_mapper_keys(const PathRun& run, std::size_t received, std::vector<double> hop, Json& j) {
  const std::size_t sent = run.total - run.warmup;
  j["unmatched_origin_answers"] = run.unmatched.load();
  // Where the lost ones went: never answered by the mapper at all (not sent, lost on the
  // way, or superseded in the mapper's read), or answered but not through the robot
  // (superseded in the servo_cp -> robot -> measured_cf chain's newest-value reads).
  std::size_t hop_received = 0;
  for (std::size_t seq = run.warmup + 1; seq <= run.total; ++seq) {
    if (run.hop_ns[seq].load(std::memory_order_relaxed) >= 0) ++hop_received;
  }
  j["lost_breakdown"] =
      Json{{"not_answered_by_mapper", sent - hop_received},
           {"answered_not_through_robot", hop_received >= received ? hop_received - received : 0}};
  j["first_hop_latency_us"] = summary_json(common::summarise_samples(std::move(hop)));
  j["first_hop"] = "pose -> cdhd-mapper -> bench (the mapper's answer naming the pose)";
}

/// Per-second CSV, every-sample CSV and the path's JSON (without the ratios).
Json analyse(const Settings& s, const PathRun& run, const std::string& out_dir) {
  Latencies l = latencies_with_csvs(s, run, out_dir);
  const bool mapper = run.name == "mapper";
  const std::size_t sent = run.total - run.warmup;
  const std::size_t received = l.all.size();
  const common::SampleSummary lat = common::summarise_samples(std::move(l.all));
  Json j{{"name", run.name},
         {"path", path_description(run.name)},
         {"sent", sent},
         {"received", received},
         {"lost", sent - received},
         {"lost_fraction", sent > 0 ? static_cast<double>(sent - received) / sent : 0.0},
         {"dropped_before_sending", dropped_json(s, run.writer)},
         {"answers", run.answers.load()},
         {"foreign_answers", run.foreign.load()},
         {"reader_seq_gaps", run.reader.lost},
         {"reader_deadline_missed", run.reader.deadline_missed},
         {"latency_us", summary_json(lat)},
         {"stages_us", stages_json(run, mapper)},
         {"floor_round_trips", mapper ? 2 : 1},
         {"per_second_weighted_us", Json{{"p50", l.weight > 0 ? l.w50 / l.weight : 0.0},
                                         {"p99", l.weight > 0 ? l.w99 / l.weight : 0.0}}},
         {"csv", run.name + ".csv"},
         {"samples_csv", run.name + "_samples.csv"},
         {"processes", run.processes}};
  if (mapper) add_mapper_keys(run, received, std::move(l.hop), j);
  return j;
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, sep)) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

/// The bench's command line beyond Settings.
struct BenchCli {
  Settings s;
  std::string paths_arg = "echo,env,mapper";
  std::vector<std::string> paths;  // paths_arg, checked
  std::string out_dir = "cdhd-bench-out";
  std::string ddsperf = "ddsperf";
  std::uint32_t ddsperf_domain = 79;
  std::size_t payload = 0;
  bool no_ddsperf = false, png = false, require_goals = false;
  std::string mode = "post", stream_qos = "light";
};

void add_bench_options(common::App& start, BenchCli& o) {
  CLI::App& app = start.cli();
  Settings& s = o.s;
  s.dds.profile = "cdhd.participant.loopback";
  s.dds.domain = 78;
  common::add_dds_options(start, s.dds);
  s.bin_dir = common::executable_dir();
  app.add_option("--rate", s.rate_hz, "pose rate [Hz] (the env and mapper loops run at it)")
      ->check(common::finite_in(1000.0, 4000.0))
      ->capture_default_str();
  common::App::add_duration_to(app, s.duration_s,
                               "measured seconds of wall time per path (after the warm-up)")
      ->capture_default_str();
  app.add_option("--warmup", s.warmup_s, "seconds of poses before the measured ones, per path")
      ->check(common::finite_in(0.2, 60.0))
      ->capture_default_str();
  app.add_option("--paths", o.paths_arg,
                 "comma-separated, run one after the other: echo (pose -> cdhd-echo), env "
                 "(pose -> cdhd-virtual-env), mapper (pose -> cdhd-mapper -> cdhd-robot-sim -> "
                 "cdhd-mapper)")
      ->capture_default_str();
  app.add_option("--out", o.out_dir, "output directory (created): summary.json, the CSVs, the logs")
      ->capture_default_str();
  start.add_summary_file("also write the summary (summary.json) here");
  app.add_option("--payload", o.payload,
                 "bytes of ddsperf's ping sample (0: the serialized size of our PoseGrasp, so "
                 "the floor carries what our pose carries); our samples are fixed by the IDL")
      ->check(CLI::Range(0, 1 << 20))
      ->capture_default_str();
  app.add_option("--mode", o.mode,
                 "post: the pacing thread posts to the writer's publisher thread (as the master "
                 "does); write: it calls DataWriter::write itself")
      ->check(CLI::IsMember({"write", "post"}))
      ->capture_default_str();
  app.add_option("--handoff-depth", s.handoff_depth,
                 "post mode: the hand-off queue to the publisher thread (default the master's "
                 "measured_cp depth; 0: a newest-value slot, a pose posted while the previous "
                 "one is still waiting replaces it)")
      ->check(CLI::Range(0, 4096))
      ->capture_default_str();
  common::add_stream_qos(start, o.stream_qos)->capture_default_str();
  app.add_option("--bin-dir", s.bin_dir,
                 "where cdhd-echo, cdhd-virtual-env, cdhd-mapper and "
                 "cdhd-robot-sim are")
      ->capture_default_str();
  app.add_option("--ddsperf", o.ddsperf, "Cyclone DDS ddsperf executable")->capture_default_str();
  app.add_option("--ddsperf-domain", o.ddsperf_domain, "domain id for ddsperf")
      ->check(CLI::Range(0, 232))
      ->capture_default_str();
  app.add_flag("--no-ddsperf", o.no_ddsperf, "skip the ddsperf floor (no ratios)");
  app.add_flag("--png", o.png, "also write bench.png (deploy/tools/plot_bench.py, matplotlib)");
  app.add_flag("--require-goals", o.require_goals,
               "exit 4 (a budget missed) when a ratio goal is missed (p50 <= 1.5 x, p99 <= 2 x the "
               "path's ddsperf floor)");
  CLI::Option* priority =
      app.add_option("--priority", g_fifo_priority,
                     "run this process and every started one SCHED_FIFO at this priority (0: "
                     "normal)")
          ->check(CLI::Range(0, 99));
  start.add_deprecated("--fifo", "--priority", g_fifo_priority)->excludes(priority);
  common::add_dds_priority(start, s.dds_priority)
      ->description(
          "only the DDS side of this process and of every started one SCHED_FIFO at this "
          "priority (their realtime.dds_priority; the loops and the pacing thread keep their "
          "scheduling; 0: normal)");
  // --paths: one at least, each a known one.
  start.after_parse([&o] {
    o.paths = split(o.paths_arg, ',');
    if (o.paths.empty()) throw common::ConfigError("--paths", "no path given");
    for (const auto& p : o.paths) {
      if (p != "echo" && p != "env" && p != "mapper") {
        throw common::ConfigError("--paths", "unknown path '" + p + "' (echo, env, mapper)");
      }
    }
  });
}

/// The report's head: the tool, the machine, the settings (also printed as the first lines).
Json report_head(const BenchCli& o, std::size_t pose_bytes, std::size_t force_bytes) {
  const Settings& s = o.s;
  Json report;
  report["tool"] = "cdhd-bench";
  report["version"] = std::string(common::version());
  report["time_utc"] = utc_now();
  report["machine"] = machine();
  report["load"] = Json{{"loadavg_before", loadavg()}};
  auto sched = g_fifo_priority > 0 ? "SCHED_FIFO " + std::to_string(g_fifo_priority)
                                   : std::string("normal (SCHED_OTHER)");
  if (s.dds_priority > 0) sched += ", DDS threads SCHED_FIFO " + std::to_string(s.dds_priority);
  report["settings"] = Json{{"rate_hz", s.rate_hz},
                            {"duration_s", s.duration_s},
                            {"warmup_s", s.warmup_s},
                            {"drain_s", s.drain_s},
                            {"paths", o.paths},
                            {"profile", s.dds.profile},
                            {"profiles_file", s.dds.profiles_file},
                            {"domain", s.dds.domain.value_or(0)},
                            {"stream_qos", o.stream_qos},
                            {"mode", o.mode},
                            {"handoff_depth", s.post ? s.handoff_depth : 0},
                            {"scheduling", sched},
                            {"pose_bytes", pose_bytes},
                            {"force_bytes", force_bytes},
                            {"ddsperf_payload_bytes", o.payload}};
  std::printf(
      "cdhd-bench %s: %.0f Hz, %.1f s per path after %.1f s warm-up, profile %s, "
      "stream QoS %s, %s, %s\nmachine: %s, load average %s\n",
      std::string(common::version()).c_str(), s.rate_hz, s.duration_s, s.warmup_s,
      s.dds.profile.c_str(), o.stream_qos.c_str(), o.mode.c_str(), sched.c_str(),
      report["machine"]["cpu"].get<std::string>().c_str(), loadavg().c_str());
  std::fflush(stdout);
  return report;
}

/// A measured path's two lines: sent, received, latency; its stages.
void print_path(const std::string& p, const Json& j) {
  const auto& l = j["latency_us"];
  std::printf(
      "%-7s sent %zu received %zu lost %zu (dropped before sending %llu)  p50 %.1f  "
      "p99 %.1f  p99.9 %.1f  max %.1f us\n",
      p.c_str(), j["sent"].get<std::size_t>(), j["received"].get<std::size_t>(),
      j["lost"].get<std::size_t>(),
      static_cast<unsigned long long>(j["dropped_before_sending"]["count"].get<std::uint64_t>()),
      l["p50"].get<double>(), l["p99"].get<double>(), l["p99_9"].get<double>(),
      l["max"].get<double>());
  const auto& st = j["stages_us"];
  std::printf(
      "%-7s %s p50 / p99: hand-off %.1f / %.1f  out + far end %.1f / %.1f  back %.1f / %.1f "
      "us\n",
      "", p == "mapper" ? "first-hop stages" : "stages", st["handoff"]["p50"].get<double>(),
      st["handoff"]["p99"].get<double>(), st["out_and_far_end"]["p50"].get<double>(),
      st["out_and_far_end"]["p99"].get<double>(), st["back"]["p50"].get<double>(),
      st["back"]["p99"].get<double>());
  std::fflush(stdout);
}

/// Every path, one after the other; `all_received` false when one failed or received nothing.
Json run_paths(const BenchCli& o, bool& all_received) {
  const Settings& s = o.s;
  Json jpaths = Json::array();
  all_received = true;
  for (const auto& p : o.paths) {
    const std::string dir = o.out_dir + "/" + p;
    fs::create_directories(dir);
    const auto warmup = static_cast<std::size_t>(std::lround(s.rate_hz * s.warmup_s));
    const auto measured = static_cast<std::size_t>(std::lround(s.rate_hz * s.duration_s));
    PathRun run(p, warmup, warmup + measured);
    try {
      run_path(s, run, dir);
    } catch (const std::exception& e) {
      // The other paths still run; the summary says what failed and the exit code is 1.
      std::fprintf(stderr, "cdhd-bench: %s: %s\n", p.c_str(), e.what());
      all_received = false;
      jpaths.push_back(Json{{"name", p},
                            {"path", path_description(p)},
                            {"error", e.what()},
                            {"processes", run.processes}});
      continue;
    }
    Json j = analyse(s, run, o.out_dir);
    print_path(p, j);
    if (j["received"].get<std::size_t>() == 0) all_received = false;
    jpaths.push_back(std::move(j));
  }
  return jpaths;
}

/// Each measured path against the floor `f`: its ratios and goals (added to its JSON, one
/// line each). True when every path met both goals.
bool judge_against_floor(const Floor& f, Json& jpaths) {
  bool goals_met = true;
  for (auto& j : jpaths) {
    if (j.contains("error")) continue;
    // Like for like: per-second percentiles on both sides (ddsperf only gives those),
    // and the floor of as many ddsperf round trips as the path has (echo, env: 1 =
    // 2 DDS hops; mapper: 2 = its 4 hops). The goals are on the path's floor.
    const double p50 = j["per_second_weighted_us"]["p50"].get<double>();
    const double p99 = j["per_second_weighted_us"]["p99"].get<double>();
    const double trips = j["floor_round_trips"].get<double>();
    const double r50 = p50 / (trips * f.p50), r99 = p99 / (trips * f.p99);
    // A path that received nothing meets no goal.
    const bool any = j["received"].get<std::size_t>() > 0;
    const bool m50 = any && r50 <= kGoalP50Ratio, m99 = any && r99 <= kGoalP99Ratio;
    goals_met = goals_met && m50 && m99;
    j["ratio_to_ddsperf"] = Json{{"p50", p50 / f.p50}, {"p99", p99 / f.p99}};
    j["path_floor_us"] = Json{{"p50", trips * f.p50}, {"p99", trips * f.p99}};
    j["ratio_to_path_floor"] = Json{{"p50", r50}, {"p99", r99}};
    j["goals"] = Json{{"p50_ratio", Json{{"max", kGoalP50Ratio}, {"met", m50}}},
                      {"p99_ratio", Json{{"max", kGoalP99Ratio}, {"met", m99}}},
                      {"against", "ratio_to_path_floor"}};
    std::printf(
        "%-7s / %.0f ddsperf round trip%s: p50 %.2fx (goal <= %.1fx: %s)  p99 %.2fx (goal "
        "<= %.1fx: %s)  [/ 1 round trip: p50 %.2fx p99 %.2fx]\n",
        j["name"].get<std::string>().c_str(), trips, trips > 1 ? "s" : "", r50, kGoalP50Ratio,
        m50 ? "met" : "MISSED", r99, kGoalP99Ratio, m99 ? "met" : "MISSED", p50 / f.p50,
        p99 / f.p99);
  }
  return goals_met;
}

/// The ddsperf floor (the report's "ddsperf"), the paths judged against it.
Json measure_floor(const BenchCli& o, Json& jpaths, bool& goals_met) {
  const Floor f =
      run_ddsperf(o.ddsperf, o.s.rate_hz, o.s.duration_s, o.payload, o.ddsperf_domain, o.out_dir);
  Json floor_json{{"ok", f.ok},
                  {"command", f.command},
                  {"payload_bytes", o.payload},
                  {"note",
                   "round trip = 2 x ddsperf's half round trip; count-weighted "
                   "means of its per-second percentiles"}};
  if (!f.ok) {
    floor_json["error"] = f.error;
    std::printf("ddsperf floor: FAILED: %s\n", f.error.c_str());
    return floor_json;
  }
  floor_json["seconds"] = f.intervals;
  floor_json["count"] = f.count;
  floor_json["timeouts"] = f.timeouts;
  floor_json["round_trip_us"] = Json{{"mean", f.mean},
                                     {"p50", f.p50},
                                     {"p90", f.p90},
                                     {"p99", f.p99},
                                     {"p99_worst_second", f.p99_worst},
                                     {"max", f.max}};
  std::printf("ddsperf %s: round trip p50 %.1f  p99 %.1f us (%zu s)\n", f.command.c_str(), f.p50,
              f.p99, f.intervals);
  goals_met = judge_against_floor(f, jpaths);
  return floor_json;
}

/// --png: bench.png by deploy/tools/plot_bench.py. False when the plot failed.
bool plot(const std::string& out_dir) {
  const std::string script = common::deploy_file("tools/plot_bench.py");
  const std::string py =
      fs::exists("/usr/bin/python3") ? std::string("/usr/bin/python3") : "python3";
  const std::string cmd =
      py + " '" + script + "' --dir '" + out_dir + "' --out '" + out_dir + "/bench.png'";
  std::fflush(stdout);
  if (std::system(cmd.c_str()) != 0) {
    std::cerr << "cdhd-bench: --png: plot failed: " << cmd << "\n";
    return false;
  }
  std::printf("wrote %s/bench.png\n", out_dir.c_str());
  return true;
}

/// The whole bench after the parse: the paths, the floor, the report; the exit code.
int run_bench(BenchCli& o, const common::App& start) {
  msg::PoseGrasp probe_pose;
  cdhd::PoseGrasp wire_pose;
  common::WireTraits<cdhd::PoseGrasp>::to_wire(probe_pose, wire_pose);
  cdhd::ForceCommand wire_force;
  const std::size_t pose_bytes = cdhd::PoseGrasp::getCdrSerializedSize(wire_pose) + 4;
  const std::size_t force_bytes = cdhd::ForceCommand::getCdrSerializedSize(wire_force) + 4;
  if (o.payload == 0) o.payload = pose_bytes;

  fs::create_directories(o.out_dir);
  Json report = report_head(o, pose_bytes, force_bytes);
  bool all_received = true;
  Json jpaths = run_paths(o, all_received);
  bool goals_met = true;
  Json floor_json;
  if (!o.no_ddsperf) floor_json = measure_floor(o, jpaths, goals_met);
  report["paths"] = jpaths;
  report["ddsperf"] = o.no_ddsperf ? Json(nullptr) : floor_json;
  report["goals"] = Json{{"p50_ratio_max", kGoalP50Ratio},
                         {"p99_ratio_max", kGoalP99Ratio},
                         {"evaluated", !o.no_ddsperf && floor_json.value("ok", false)},
                         {"all_met", goals_met}};
  report["load"]["loadavg_after"] = loadavg();
  write_text(o.out_dir + "/summary.json", report.dump(2) + "\n");
  std::printf("wrote %s/summary.json and per-path CSVs\n", o.out_dir.c_str());
  start.write_summary(report, common::App::OnWriteError::kFail);

  if (o.png && !plot(o.out_dir)) return common::code(common::Exit::kRuntime);
  if (!all_received) {
    std::cerr << "cdhd-bench: a path received no answer (logs in " << o.out_dir << "/<path>)\n";
    return common::code(common::Exit::kRuntime);
  }
  if (!o.no_ddsperf && !floor_json.value("ok", false)) return common::code(common::Exit::kRuntime);
  if (o.require_goals && !goals_met) return common::code(common::Exit::kBudget);
  return common::code(common::Exit::kOk);
}

}  // namespace

int main(int argc, char** argv) {
  (void)common::block_termination_signals();
  common::App start(
      "cdhd-bench",
      "cdhd-bench: latency and dropout of each haptic path (the bench plays the master on the "
      "wire and starts the far end itself), with Cyclone DDS ddsperf ping-pong in the same run "
      "as the floor. Writes summary.json and per-second CSVs to --out (docs/dds.md).");
  BenchCli o;
  add_bench_options(start, o);
  if (const int rc = start.parse(argc, argv); rc >= 0) return rc;
  o.s.post = o.mode == "post";
  o.s.light = o.stream_qos == "light";
  if (g_fifo_priority > 0) {
    sched_param sp{};
    sp.sched_priority = g_fifo_priority;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
      std::cerr << "cdhd-bench: --priority: SCHED_FIFO not permitted: " << std::strerror(errno)
                << "\n";
      return common::code(common::Exit::kRuntime);
    }
  }
  return start.run([&] { return run_bench(o, start); });
}
