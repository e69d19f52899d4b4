// The monitor's web side over a real loopback socket: commands without the token are
// refused (403) and still reported, the stream starts with the hello and carries every
// published frame as a server-sent event, the page and the packaged scripts are served.
#include <gtest/gtest.h>
#include <httplib.h>
#include <unistd.h>

#include <atomic>
#include <cdhd/common/errors.hpp>
#include <cdhd/remote/monitor_server.hpp>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>
#include <vector>

namespace cdhd::test {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using remote::CommandAttempt;
using remote::CommandReply;
using remote::MonitorServer;
using remote::MonitorServerConfig;

struct ServerFixture : ::testing::Test {
  void SetUp() override {
    dir = fs::temp_directory_path() / ("cdhd_monitor_test_" + std::to_string(::getpid()));
    fs::create_directories(dir);
    std::ofstream(dir / "index.html") << "<!doctype html><title>test page</title>";
    std::ofstream(dir / "monitor.js") << "// js";
    MonitorServerConfig c;
    c.port = 0;
    c.token = "secret-token-1234";
    c.assets_dir = dir.string();
    server = std::make_unique<MonitorServer>(
        c, [] { return std::string(R"({"type":"hello","version":1})"); },
        [this](const CommandAttempt& a) {
          std::lock_guard<std::mutex> lock(mutex);
          attempts.push_back(a);
          return CommandReply{200, "sent " + a.command};
        },
        [] { return std::string(R"({"status":"off"})"); });
    server->start();
    ASSERT_GT(server->port(), 0);
  }
  void TearDown() override {
    server.reset();
    fs::remove_all(dir);
  }
  httplib::Client client() const {
    httplib::Client cli("127.0.0.1", server->port());
    cli.set_read_timeout(std::chrono::seconds(10));
    return cli;
  }
  std::vector<CommandAttempt> seen() {
    std::lock_guard<std::mutex> lock(mutex);
    return attempts;
  }

  fs::path dir;
  std::unique_ptr<MonitorServer> server;
  std::mutex mutex;
  std::vector<CommandAttempt> attempts;
};

TEST_F(ServerFixture, CommandWithoutTheTokenIsRefusedAndReported) {
  httplib::Client cli = client();
  auto none = cli.Post("/api/command", R"({"command":"enable"})", "application/json");
  ASSERT_TRUE(none);
  EXPECT_EQ(none->status, 403);
  EXPECT_FALSE(json::parse(none->body)["ok"].get<bool>());
  auto wrong = cli.Post("/api/command", R"({"command":"enable","token":"secret-token-1235"})",
                        "application/json");
  ASSERT_TRUE(wrong);
  EXPECT_EQ(wrong->status, 403);
  httplib::Headers h = {{"X-CDHD-Token", "secret-token-1234"}};
  auto right = cli.Post("/api/command", h, R"({"command":"pause"})", "application/json");
  ASSERT_TRUE(right);
  EXPECT_EQ(right->status, 200);
  EXPECT_EQ(json::parse(right->body)["message"], "sent pause");
  auto in_body = cli.Post("/api/command", R"({"command":"resume","token":"secret-token-1234"})",
                          "application/json");
  ASSERT_TRUE(in_body);
  EXPECT_EQ(in_body->status, 200);
  const std::vector<CommandAttempt> a = seen();
  ASSERT_EQ(a.size(), 4u);
  EXPECT_FALSE(a[0].authorized);
  EXPECT_FALSE(a[1].authorized);
  EXPECT_TRUE(a[2].authorized);
  EXPECT_EQ(a[2].command, "pause");
  EXPECT_TRUE(a[3].authorized);
  EXPECT_EQ(a[0].remote.rfind("127.0.0.1:", 0), 0u) << a[0].remote;
}

TEST_F(ServerFixture, StreamStartsWithHelloThenCarriesFrames) {
  std::atomic<bool> done{false};
  std::string received;
  std::mutex m;
  std::thread reader([&] {
    httplib::Client cli = client();
    cli.Get("/api/events", [&](const char* data, std::size_t n) {
      std::lock_guard<std::mutex> lock(m);
      received.append(data, n);
      return !done.load();
    });
  });
  const auto has = [&](const std::string& what) {
    std::lock_guard<std::mutex> lock(m);
    return received.find(what) != std::string::npos;
  };
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  int published = 0;
  while (!has(R"(data: {"seq":3})") && std::chrono::steady_clock::now() < deadline) {
    if (has("event: hello") && published < 3) {
      ++published;
      server->publish(R"({"seq":)" + std::to_string(published) + "}");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  done.store(true);
  server->publish(R"({"seq":4})");  // wakes the stream so the client can leave
  reader.join();
  std::lock_guard<std::mutex> lock(m);
  const std::size_t hello =
      received.find("event: hello\ndata: {\"type\":\"hello\",\"version\":1}\n\n");
  ASSERT_NE(hello, std::string::npos) << received;
  EXPECT_EQ(received.rfind("retry: ", 0), 0u);
  const std::size_t frame = received.find("event: frame\ndata: {\"seq\":3}\n\n");
  ASSERT_NE(frame, std::string::npos) << received;
  EXPECT_LT(hello, frame);
}

TEST_F(ServerFixture, PageStateAndPackagedScriptsAreServed) {
  httplib::Client cli = client();
  auto page = cli.Get("/");
  ASSERT_TRUE(page);
  EXPECT_EQ(page->status, 200);
  EXPECT_NE(page->body.find("test page"), std::string::npos);
  auto js = cli.Get("/app/monitor.js");
  ASSERT_TRUE(js);
  EXPECT_EQ(js->status, 200);
  server->publish(R"({"type":"frame","seq":9})");
  auto state = cli.Get("/api/state");
  ASSERT_TRUE(state);
  EXPECT_EQ(json::parse(state->body)["seq"], 9);
  auto ws = cli.Get("/api/workspace");
  ASSERT_TRUE(ws);
  EXPECT_EQ(json::parse(ws->body)["status"], "off");
  if (fs::exists("/usr/share/javascript/three/three.min.js")) {
    auto three = cli.Get("/js/three/three.min.js");
    ASSERT_TRUE(three);
    EXPECT_EQ(three->status, 200);
    EXPECT_GT(three->body.size(), 100000u);
  }
  // Nothing outside the two packages is served.
  auto other = cli.Get("/js/jquery/jquery.js");
  ASSERT_TRUE(other);
  EXPECT_EQ(other->status, 404);
}

TEST(MonitorServer, TokensAndConfig) {
  const std::string t = remote::random_token(16);
  EXPECT_EQ(t.size(), 32u);
  EXPECT_EQ(t.find_first_not_of("0123456789abcdef"), std::string::npos);
  EXPECT_NE(t, remote::random_token(16));
  EXPECT_TRUE(remote::token_equal("abc", "abc"));
  EXPECT_FALSE(remote::token_equal("abc", "abd"));
  EXPECT_FALSE(remote::token_equal("abc", "abcd"));
  MonitorServerConfig c;
  c.token = "short";
  EXPECT_THROW(c.validate(), common::ConfigError);
  c.token = "long-enough";
  c.port = 70000;
  EXPECT_THROW(c.validate(), common::ConfigError);
  EXPECT_EQ(remote::sse_event("frame", "{}"), "event: frame\ndata: {}\n\n");
}

TEST(MonitorServer, MissingPageIsAnError) {
  MonitorServerConfig c;
  c.port = 0;
  c.token = "long-enough";
  c.assets_dir = "/nonexistent/cdhd-monitor";
  MonitorServer s(
      c, [] { return std::string("{}"); }, [](const CommandAttempt&) { return CommandReply{}; },
      [] { return std::string("{}"); });
  EXPECT_THROW(s.start(), std::runtime_error);
}

}  // namespace
}  // namespace cdhd::test
