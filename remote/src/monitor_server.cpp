// The monitor's web side: the page, its scripts from the Debian packages, the SSE stream and
// the token-checked command endpoint (cpp-httplib).
#include "cdhd/remote/monitor_server.hpp"

#include <httplib.h>

#include <cdhd/common/errors.hpp>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <random>
#include <stdexcept>

namespace cdhd::remote {

namespace fs = std::filesystem;
using nlohmann::json;

void MonitorServerConfig::validate() const {
  if (listen.empty()) throw common::ConfigError("listen", "empty address");
  common::require_range("port", port, 0, 65535);
  if (token.size() < 8) throw common::ConfigError("token", "must have at least 8 characters");
  common::require_range("max_streams", static_cast<double>(max_streams), 1, 64);
}

std::string random_token(std::size_t bytes) {
  std::random_device rd;
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  out.reserve(2 * bytes);
  for (std::size_t i = 0; i < bytes; ++i) {
    const unsigned v = rd() & 0xffu;
    out.push_back(kHex[v >> 4]);
    out.push_back(kHex[v & 0xfu]);
  }
  return out;
}

bool token_equal(const std::string& a, const std::string& b) noexcept {
  if (a.size() != b.size()) return false;
  unsigned char diff = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  }
  return diff == 0;
}

std::string sse_event(const std::string& event, const std::string& data) {
  std::string out;
  out.reserve(event.size() + data.size() + 16);
  out.append("event: ").append(event).append("\ndata: ").append(data).append("\n\n");
  return out;
}

MonitorServer::MonitorServer(MonitorServerConfig config, HelloFn hello, CommandHandler on_command,
                             WorkspaceFn workspace)
    : config_(std::move(config)),
      hello_(std::move(hello)),
      on_command_(std::move(on_command)),
      workspace_(std::move(workspace)) {
  config_.validate();
}

MonitorServer::~MonitorServer() {
  stop();
}

void MonitorServer::publish(std::string frame_json) {
  auto frame = std::make_shared<const std::string>(std::move(frame_json));
  {
    std::lock_guard<std::mutex> lock(frame_mutex_);
    frame_ = std::move(frame);
    frame_seq_.fetch_add(1);
  }
  frame_cv_.notify_all();
}

void MonitorServer::start() {
  // A second start() is a bug of the owner, not something a user or peer can cause.
  if (server_) throw std::logic_error("MonitorServer::start: already started");
  const fs::path index = fs::path(config_.assets_dir) / "index.html";
  if (!fs::is_regular_file(index)) {
    throw common::Error(index.string(), "the monitor page is missing");
  }
  server_ = std::make_unique<httplib::Server>();
  // One worker per open stream plus a few for the page's other requests.
  const std::size_t workers = config_.max_streams + 4;
  server_->new_task_queue = [workers] { return new httplib::ThreadPool(workers); };
  server_->set_keep_alive_max_count(100);
  server_->set_payload_max_length(4096);
  routes();
  if (config_.port == 0) {
    port_ = server_->bind_to_any_port(config_.listen);
    if (port_ < 0) port_ = 0;
  } else if (server_->bind_to_port(config_.listen, config_.port)) {
    port_ = config_.port;
  }
  if (port_ <= 0) {
    server_.reset();
    throw common::Error(config_.listen + ":" + std::to_string(config_.port),
                        "the monitor server cannot listen (address in use or not local?)");
  }
  thread_ = std::thread([this] { server_->listen_after_bind(); });
}

void MonitorServer::stop() {
  if (!server_) return;
  stopping_.store(true);
  frame_cv_.notify_all();
  server_->stop();
  if (thread_.joinable()) thread_.join();
  server_.reset();
}

void MonitorServer::routes() {
  httplib::Server& s = *server_;
  const auto mount = [&](const std::string& at, const fs::path& dir) {
    if (!s.set_mount_point(at, dir.string())) {
      throw common::Error(dir.string(), "the monitor server cannot serve it at " + at);
    }
  };
  mount("/app", config_.assets_dir);
  // Only the two packages the page uses, not all of /usr/share/javascript.
  mount("/js/three", fs::path(config_.js_dir) / "three");
  mount("/js/chart.js", fs::path(config_.js_dir) / "chart.js");
  s.set_file_extension_and_mimetype_mapping("mjs", "text/javascript");

  const std::string index = (fs::path(config_.assets_dir) / "index.html").string();
  s.Get("/", [index](const httplib::Request&, httplib::Response& res) {
    std::ifstream in(index, std::ios::binary);
    std::string body((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    res.set_header("Cache-Control", "no-cache");
    res.set_content(body, "text/html; charset=utf-8");
  });

  s.Get("/api/state", [this](const httplib::Request&, httplib::Response& res) {
    std::shared_ptr<const std::string> f;
    {
      std::lock_guard<std::mutex> lock(frame_mutex_);
      f = frame_;
    }
    res.set_header("Cache-Control", "no-cache");
    res.set_content(f ? *f : std::string("{}"), "application/json");
  });
  s.Get("/api/hello", [this](const httplib::Request&, httplib::Response& res) {
    res.set_header("Cache-Control", "no-cache");
    res.set_content(hello_(), "application/json");
  });
  s.Get("/api/workspace", [this](const httplib::Request&, httplib::Response& res) {
    res.set_header("Cache-Control", "no-cache");
    res.set_content(workspace_(), "application/json");
  });

  s.Get("/api/events", [this](const httplib::Request&, httplib::Response& res) {
    if (streams_.load() >= config_.max_streams) {
      res.status = 503;
      res.set_content("too many open streams\n", "text/plain");
      return;
    }
    streams_.fetch_add(1);
    res.set_header("Cache-Control", "no-cache");
    res.set_header("X-Accel-Buffering", "no");
    auto last_seq = std::make_shared<std::uint64_t>(0);
    auto hello_sent = std::make_shared<bool>(false);
    res.set_chunked_content_provider(
        "text/event-stream",
        [this, last_seq, hello_sent](std::size_t, httplib::DataSink& sink) {
          if (stopping_.load()) return false;
          if (!*hello_sent) {
            *hello_sent = true;
            // retry: the browser's reconnection delay after a lost stream (ms).
            const std::string first = "retry: 1000\n\n" + sse_event("hello", hello_());
            return sink.write(first.data(), first.size());
          }
          std::shared_ptr<const std::string> f;
          {
            std::unique_lock<std::mutex> lock(frame_mutex_);
            frame_cv_.wait_for(lock, std::chrono::seconds(1),
                               [&] { return stopping_.load() || frame_seq_.load() != *last_seq; });
            if (stopping_.load()) return false;
            if (frame_seq_.load() != *last_seq) {
              *last_seq = frame_seq_.load();
              f = frame_;
            }
          }
          if (!f) {
            static const std::string kKeepAlive = ": keep-alive\n\n";
            return sink.write(kKeepAlive.data(), kKeepAlive.size());
          }
          const std::string ev = sse_event("frame", *f);
          return sink.write(ev.data(), ev.size());
        },
        [this](bool) { streams_.fetch_sub(1); });
  });

  s.Post("/api/command", [this](const httplib::Request& req, httplib::Response& res) {
    CommandAttempt a;
    a.remote = req.remote_addr + ":" + std::to_string(req.remote_port);
    std::string token = req.get_header_value("X-CDHD-Token");
    const json body = json::parse(req.body, nullptr, false);
    if (body.is_object()) {
      if (body.contains("command") && body["command"].is_string()) {
        a.command = body["command"].get<std::string>();
      }
      if (token.empty() && body.contains("token") && body["token"].is_string()) {
        token = body["token"].get<std::string>();
      }
    } else if (req.has_param("command")) {
      a.command = req.get_param_value("command");
    }
    a.authorized = !token.empty() && token_equal(token, config_.token);
    CommandReply reply = on_command_(a);
    if (!a.authorized) {
      reply.http_status = 403;
      reply.message = token.empty() ? "a command needs the monitor's token" : "wrong token";
    }
    res.status = reply.http_status;
    res.set_content(json{{"ok", res.status == 200}, {"message", reply.message}}.dump(
                        -1, ' ', false, json::error_handler_t::replace),
                    "application/json");
  });
  s.Post(".*", [](const httplib::Request&, httplib::Response& res) {
    res.status = 404;
    res.set_content("{\"ok\":false,\"message\":\"no such endpoint\"}", "application/json");
  });
}

}  // namespace cdhd::remote
