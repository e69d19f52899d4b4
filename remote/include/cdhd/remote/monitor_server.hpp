#pragma once
// The monitor's web side (cdhd-monitor, docs/monitor.md): one page over HTTP (cpp-httplib)
// and its live stream as server-sent events.
//
//   GET  /                 the page (deploy/monitor/index.html) and its assets (/app/...)
//   GET  /js/three/...     /usr/share/javascript/three (libjs-three), served locally
//   GET  /js/chart.js/...  /usr/share/javascript/chart.js (libjs-chart.js)
//   GET  /api/events       text/event-stream: "hello" once, then one "frame" per display frame
//   GET  /api/state        the latest frame (JSON), /api/hello the hello, /api/workspace the
//                          useful-workspace boundary mesh
//   POST /api/command      {"command": "pause", "token": "..."} (or header X-CDHD-Token):
//                          403 without the start-up token; 400 unknown command; otherwise
//                          forwarded (CommandHandler) and answered with its result
//
// Every command attempt, refused or not, goes to the CommandHandler with the sender's
// address, which logs it. Bound to 127.0.0.1 unless told otherwise.

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

namespace httplib {
class Server;
}

namespace cdhd::remote {

struct MonitorServerConfig {
  std::string listen = "127.0.0.1";
  int port = 8080;         // 0: any free port (port() tells which)
  std::string token;       // required by POST /api/command; must not be empty
  std::string assets_dir;  // the page: <deploy dir>/monitor
  std::string js_dir = "/usr/share/javascript";
  std::size_t max_streams = 8;  // concurrent /api/events streams (more: 503)

  /// Throws common::ConfigError naming the field and the reason.
  void validate() const;
};

struct CommandAttempt {
  std::string command;      // as sent
  std::string remote;       // "address:port"
  bool authorized = false;  // the token matched
};
struct CommandReply {
  int http_status = 200;
  std::string message;
};

class MonitorServer {
 public:
  using HelloFn = std::function<std::string()>;      // the hello JSON for a new stream
  using WorkspaceFn = std::function<std::string()>;  // /api/workspace body (JSON)
  /// Every attempt. For an unauthorized one the reply is ignored (403 is sent).
  using CommandHandler = std::function<CommandReply(const CommandAttempt&)>;

  MonitorServer(MonitorServerConfig config, HelloFn hello, CommandHandler on_command,
                WorkspaceFn workspace);
  ~MonitorServer();
  MonitorServer(const MonitorServer&) = delete;
  MonitorServer& operator=(const MonitorServer&) = delete;

  /// Binds and starts serving on a thread of its own. Throws common::Error when the
  /// address cannot be bound or the page is missing.
  void start();
  /// Ends every stream and stops serving (also done by the destructor).
  void stop();
  /// Hands one frame (JSON text) to every open stream; newest wins for a slow client.
  void publish(std::string frame_json);

  [[nodiscard]] int port() const noexcept { return port_; }
  [[nodiscard]] std::size_t streams() const noexcept { return streams_.load(); }
  [[nodiscard]] std::uint64_t frames_published() const noexcept { return frame_seq_.load(); }

 private:
  void routes();

  MonitorServerConfig config_;
  HelloFn hello_;
  CommandHandler on_command_;
  WorkspaceFn workspace_;
  std::unique_ptr<httplib::Server> server_;
  std::thread thread_;
  int port_ = 0;
  std::atomic<bool> stopping_{false};
  std::atomic<std::size_t> streams_{0};
  mutable std::mutex frame_mutex_;
  std::condition_variable frame_cv_;
  std::shared_ptr<const std::string> frame_;
  std::atomic<std::uint64_t> frame_seq_{0};
};

/// A random token of `bytes` bytes as hex (std::random_device).
std::string random_token(std::size_t bytes = 16);
/// Equality that takes the same time wherever the strings differ (lengths may leak).
bool token_equal(const std::string& a, const std::string& b) noexcept;
/// One server-sent event: "event: <event>\ndata: <data>\n\n" (data must be one line).
std::string sse_event(const std::string& event, const std::string& data);

}  // namespace cdhd::remote
