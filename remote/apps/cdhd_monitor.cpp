// `cdhd-monitor`: a live view of the running system in a web browser (docs/monitor.md).
// Subscribes to the device's topics and the configured nodes' ones (never in the 1 kHz
// path: every sample is queued by the DDS layer and taken at the display rate), decimates to
// 30-60 Hz keeping each window's extremes, computes the device's points in the live pose
// from the loaded design, and serves one page (three.js, chart.js from the Debian packages)
// with a server-sent-event stream. State buttons need the start-up token.
#include <spdlog/spdlog.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <cdhd/common/cli_checks.hpp>
#include <cdhd/common/clock.hpp>
#include <cdhd/common/dds_cli.hpp>
#include <cdhd/common/deploy_paths.hpp>
#include <cdhd/common/signals.hpp>
#include <cdhd/common/version.hpp>
#include <cdhd/device/geometry.hpp>
#include <cdhd/device/workspace_model.hpp>
#include <cdhd/remote/monitor_node.hpp>
#include <cdhd/remote/monitor_server.hpp>
#include <cdhd/remote/monitor_state.hpp>
#include <cdhd/remote/node_app.hpp>
#include <chrono>
#include <exception>
#include <filesystem>
#include <iostream>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

namespace {

namespace msg = cdhd::common::msg;
using nlohmann::json;

std::string dump(const json& j) {
  return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

/// The useful-workspace boundary of the design, computed once on a background thread at the
/// lowest CPU priority (the same computation as `cdhd workspace volume --ply`).
class WorkspaceMesh {
 public:
  WorkspaceMesh(const cdhd::device::Geometry* g, int subdivisions) {
    if (g == nullptr || subdivisions <= 0) {
      body_ = dump(
          {{"status", "off"}, {"message", g == nullptr ? "no geometry loaded" : "--workspace 0"}});
      return;
    }
    body_ = dump({{"status", "computing"}});
    thread_ = std::thread([this, g, subdivisions] { compute(*g, subdivisions); });
  }
  ~WorkspaceMesh() {
    if (thread_.joinable()) thread_.join();
  }
  std::string body() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return body_;
  }

 private:
  void compute(const cdhd::device::Geometry& g, int n) {
    // Lowest priority for this thread only (Linux: a thread id is a process id here).
    (void)setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), 19);
    json j;
    try {
      cdhd::device::VolumeOptions base;
      base.subdivisions = n;
      base.threads = 1;
      const cdhd::device::VolumeOptions opt = cdhd::device::frame_volume_options(g, base);
      const cdhd::device::OrientationRanges ranges;  // ±15°, ρ 20-35°: the useful workspace
      const cdhd::device::VolumeResult r = cdhd::device::useful_volume(g, ranges, opt);
      j = cdhd::remote::workspace_mesh_json(r);
      j["subdivisions"] = n;
      spdlog::info("cdhd-monitor: useful workspace boundary ready ({} rays, {:.1f} s)",
                   r.rays.size(), r.seconds);
    } catch (const std::exception& e) {
      j = {{"status", "failed"}, {"message", e.what()}};
      spdlog::warn("cdhd-monitor: workspace boundary failed: {}", e.what());
    }
    std::lock_guard<std::mutex> lock(mutex_);
    body_ = dump(j);
  }

  mutable std::mutex mutex_;
  std::string body_;
  std::thread thread_;
};

/// The monitor's command line.
struct Options {
  cdhd::common::DdsCli dds;
  cdhd::remote::MonitorConfig config;
  cdhd::remote::MonitorServerConfig server;
  std::string geometry = "default.yaml";
  std::string assets;
  int workspace_n = 8;
  int nice_level = 10;
  std::vector<std::string> envs, nodes;
  bool no_envs = false, no_nodes = false;
};

void add_options(cdhd::remote::NodeApp& node_app, Options& o) {
  CLI::App& app = node_app.cli();
  node_app.add_standard_options(o.dds);
  cdhd::common::add_device_name(node_app, o.config.device)->capture_default_str();
  app.add_option("--device-id", o.config.device_id,
                 "show only samples of this device id (default: derived from --device-name)");
  app.add_option("--env", o.envs,
                 "virtual environment whose <env>/contacts to show (repeatable; default: env)");
  app.add_flag("--no-env", o.no_envs, "show no environment's contacts");
  app.add_option("--node", o.nodes,
                 "node whose <node>/status (NodeStatus) to show (repeatable; default: mapper, "
                 "psm1, env)");
  app.add_flag("--no-node", o.no_nodes, "show no node's status");
  app.add_option("--geometry", o.geometry,
                 "device design for the 3D view: a path or a config shipped in deploy/configs "
                 "(the master's device.geometry); 'none': no 3D device")
      ->capture_default_str();
  app.add_option("--rate", o.config.display_rate_hz, "display rate [Hz]: frames per second")
      ->check(cdhd::common::finite_in(1.0, 120.0))
      ->capture_default_str();
  app.add_option("--workspace", o.workspace_n,
                 "subdivisions of the useful-workspace boundary mesh (0: none), as `cdhd "
                 "workspace volume -n`")
      ->check(CLI::Range(0, 16))
      ->capture_default_str();
  app.add_option("--listen", o.server.listen,
                 "address to listen on (127.0.0.1: this machine only; 0.0.0.0: every interface)")
      ->capture_default_str();
  app.add_option("--port", o.server.port, "HTTP port (0: any free port)")
      ->check(CLI::Range(0, 65535))
      ->capture_default_str();
  app.add_option("--token", o.server.token,
                 "token the state buttons need (default: generated and printed)");
  app.add_option("--assets", o.assets, "the page's folder (default: <deploy dir>/monitor)");
  app.add_option("--js-dir", o.server.js_dir, "where libjs-three and libjs-chart.js are installed")
      ->capture_default_str();
  app.add_option("--max-streams", o.server.max_streams, "open pages at most")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  node_app.add_run_options();
  app.add_option("--nice", o.nice_level,
                 "CPU niceness of the whole monitor (its DDS threads too): a viewer yields to "
                 "the nodes that close the loop")
      ->check(CLI::Range(0, 19))
      ->capture_default_str();
}

/// --env / --no-env and --node / --no-node over the config's defaults.
void apply_lists(Options& o) {
  if (o.no_envs) {
    o.config.environments.clear();
  } else if (!o.envs.empty()) {
    o.config.environments = o.envs;
  }
  if (o.no_nodes) {
    o.config.nodes.clear();
  } else if (!o.nodes.empty()) {
    o.config.nodes = o.nodes;
  }
}

/// The design of --geometry (a path, else a shipped config), none for 'none'.
std::optional<cdhd::device::Geometry> load_design(const std::string& geometry) {
  if (geometry == "none") return std::nullopt;
  const std::string path =
      std::filesystem::exists(geometry) ? geometry : cdhd::device::shipped_config(geometry);
  std::optional<cdhd::device::Geometry> g = cdhd::device::load_geometry(path);
  spdlog::info("cdhd-monitor: design '{}' from {}", g->spec().name, path);
  return g;
}

/// A state button pressed on a page: sent on `cmd_topic` if authorized, known and a master
/// listens; `r` records what became of it.
cdhd::remote::CommandReply handle_command(cdhd::remote::MonitorNode& node,
                                          const std::string& cmd_topic,
                                          const cdhd::remote::CommandAttempt& a,
                                          cdhd::remote::CommandRecord& r) {
  r.t_ns = cdhd::common::monotonic_ns();
  r.wall_ns = cdhd::common::wire_clock_ns();
  r.command = a.command.substr(0, 32);
  r.remote = a.remote;
  cdhd::remote::CommandReply reply;
  msg::OperatingCommandKind kind{};
  if (!a.authorized) {
    r.detail = "refused: no or wrong token";
    spdlog::warn("cdhd-monitor: command '{}' from {} refused: no or wrong token", r.command,
                 a.remote);
  } else if (!cdhd::remote::parse_command(a.command, kind)) {
    r.detail = "refused: unknown command";
    reply = {400, "unknown command '" + r.command +
                      "' (enable, disable, pause, resume, clear_fault, home)"};
    spdlog::warn("cdhd-monitor: unknown command '{}' from {}", r.command, a.remote);
  } else if (node.command_readers() == 0) {
    r.detail = "not sent: no master listening";
    reply = {503, "no master listening on " + cmd_topic};
    spdlog::warn("cdhd-monitor: command '{}' from {} not sent: no master on {}", r.command,
                 a.remote, cmd_topic);
  } else if (!node.send(kind)) {
    r.detail = "write failed";
    reply = {500, "the DDS write failed"};
    spdlog::error("cdhd-monitor: command '{}' from {}: write on {} failed", r.command, a.remote,
                  cmd_topic);
  } else {
    r.accepted = true;
    r.detail = "sent";
    reply = {200, "sent '" + r.command + "' on " + cmd_topic};
    spdlog::info("cdhd-monitor: command '{}' from {} sent on {}", r.command, a.remote, cmd_topic);
  }
  return reply;
}

/// Where the page is and, when generated, the token; a warning when it is not this machine only.
void log_serving(const Options& o, const cdhd::common::Participant& participant, bool generated,
                 int port) {
  const std::string url = "http://" + o.server.listen + ":" + std::to_string(port) + "/";
  spdlog::info("cdhd-monitor: {} on domain {} ({}), serving {}", o.config.device,
               participant.domain_id(), o.dds.profile, url);
  if (generated) {
    spdlog::info("cdhd-monitor: command token {} (open {}#token={})", o.server.token, url,
                 o.server.token);
  }
  if (o.server.listen != "127.0.0.1" && o.server.listen != "localhost") {
    spdlog::warn("cdhd-monitor: listening on {}: plain HTTP, the token travels unencrypted",
                 o.server.listen);
  }
}

/// Until `stop`: at the display rate, takes what DDS queued into the state and publishes a
/// frame (a stall does not catch up in a burst).
void publish_frames(const std::atomic<bool>& stop, double rate_hz, std::mutex& state_mutex,
                    cdhd::remote::MonitorState& state, cdhd::remote::MonitorNode& node,
                    cdhd::remote::MonitorServer& server) {
  const auto period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(1.0 / rate_hz));
  auto next = std::chrono::steady_clock::now();
  while (!stop.load()) {
    next += period;
    std::this_thread::sleep_until(next);
    const auto now = std::chrono::steady_clock::now();
    if (now - next > 10 * period) next = now;  // stalled: do not catch up in a burst
    std::string text;
    {
      std::lock_guard<std::mutex> lock(state_mutex);
      const std::int64_t t = cdhd::common::monotonic_ns();
      node.pump(state, t);
      state.set_clients(server.streams());
      text = dump(state.frame(t));
    }
    server.publish(std::move(text));
  }
}

int run(cdhd::remote::NodeApp& node_app, Options& o) {
  // Before any thread exists (Fast DDS's inherit it): every thread of the monitor yields
  // to the nodes that close the loop on this machine.
  if (o.nice_level > 0 && setpriority(PRIO_PROCESS, 0, o.nice_level) != 0) {
    spdlog::warn("cdhd-monitor: cannot set niceness {}", o.nice_level);
  }
  o.config.validate();
  const bool generated = o.server.token.empty();
  if (generated) o.server.token = cdhd::remote::random_token();
  o.server.assets_dir = o.assets.empty() ? cdhd::common::deploy_file("monitor") : o.assets;

  const std::optional<cdhd::device::Geometry> g = load_design(o.geometry);
  const cdhd::device::Geometry* gp = g ? &*g : nullptr;

  const std::int64_t start_ns = cdhd::common::monotonic_ns();
  cdhd::remote::MonitorState state(o.config, gp, start_ns);
  std::mutex state_mutex;

  cdhd::common::Participant participant(cdhd::common::participant_options(o.dds, "cdhd-monitor"));
  cdhd::remote::MonitorNode node(participant, o.config);
  WorkspaceMesh workspace(gp, o.workspace_n);

  const std::string cmd_topic = o.config.device + "/state_command";
  cdhd::remote::MonitorServer server(
      o.server,
      [&] {
        std::lock_guard<std::mutex> lock(state_mutex);
        return dump(state.hello(cdhd::common::monotonic_ns()));
      },
      [&](const cdhd::remote::CommandAttempt& a) {
        cdhd::remote::CommandRecord r;
        const cdhd::remote::CommandReply reply = handle_command(node, cmd_topic, a, r);
        std::lock_guard<std::mutex> lock(state_mutex);
        state.add_command(r);
        return reply;
      },
      [&] { return workspace.body(); });
  server.start();
  log_serving(o, participant, generated, server.port());

  std::atomic<bool> stop{false};
  std::thread frames(
      [&] { publish_frames(stop, o.config.display_rate_hz, state_mutex, state, node, server); });
  node_app.wait([] {});
  stop.store(true);
  frames.join();
  server.stop();
  spdlog::info("cdhd-monitor: {}; {} frames published", node_app.ending_text(),
               server.frames_published());
  node_app.write_summary(nlohmann::json{{"node", "cdhd-monitor"},
                                        {"device", o.config.device},
                                        {"domain", participant.domain_id()},
                                        {"profile", o.dds.profile},
                                        {"duration_s", node_app.elapsed_s()},
                                        {"ending", node_app.ending()},
                                        {"frames", server.frames_published()}},
                         cdhd::remote::NodeApp::OnWriteError::kFail);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  cdhd::remote::NodeApp node_app(
      "cdhd-monitor",
      "cdhd-monitor: a live view of the running system (3D device, tensions, forces, round "
      "trips, operating state) in a web browser; docs/monitor.md");
  Options o;
  add_options(node_app, o);
  if (const int rc = node_app.parse(argc, argv); rc >= 0) return rc;
  apply_lists(o);
  return node_app.run([&] { return run(node_app, o); });
}
