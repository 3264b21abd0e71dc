// The station's server on real sockets on loopback, with a fake rig backend
// (fake_backend.hpp) and a real journal: every 4xx path, traversal attempts,
// the token off loopback, a second start refused, stop mid-run, prompts,
// concurrent viewers, and the limits against hostile clients. Every refused
// request is checked to have left the rig alone (no run started).
#include <gtest/gtest.h>

#include <filesystem>
#include <optional>
#include <thread>

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>

#include "fake_backend.hpp"
#include "station_client.hpp"
#include "ypsrig/station/server.hpp"
#include "ypsrig/station/station.hpp"

namespace ypsrig::station::testing {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
namespace net = boost::asio;

// A WebSocket viewer of /api/events: a thread reads every message until the
// server closes or close() is called. A Beast stream takes no read and write
// from two threads at once, so a viewer that sends is made with reading off
// and starts its reader only after its last send().
class Viewer {
 public:
  explicit Viewer(unsigned short port, const std::string& origin = "", bool reading = true)
      : ws_(ioc_) {
    net::ip::tcp::endpoint ep(net::ip::make_address("127.0.0.1"), port);
    beast::get_lowest_layer(ws_).connect(ep);
    const std::string host = "127.0.0.1:" + std::to_string(port);
    const std::string o = origin.empty() ? "http://" + host : origin;
    ws_.set_option(websocket::stream_base::decorator(
        [o](websocket::request_type& req) { req.set(beast::http::field::origin, o); }));
    beast::error_code ec;
    ws_.handshake(host, "/api/events", ec);
    accepted_ = !ec;
    if (reading) start_reading();
  }
  ~Viewer() { close(); }

  bool accepted() const { return accepted_; }
  void start_reading() {
    if (accepted_ && !reader_.joinable()) reader_ = std::thread([this] { read(); });
  }
  // Waits until a state message satisfies `pred`; returns that state.
  template <typename Pred>
  std::optional<json> wait_for(Pred pred) {
    std::unique_lock lock(mutex_);
    std::optional<json> found;
    cv_.wait_for(lock, kPatience, [&] {
      for (const auto& m : messages_)
        if (pred(m["state"])) {
          found = m["state"];
          return true;
        }
      return ended_;
    });
    return found;
  }
  std::size_t count() {
    std::lock_guard lock(mutex_);
    return messages_.size();
  }
  // Sends `bytes` as one text message (only before start_reading()).
  beast::error_code send(const std::string& bytes) {
    beast::error_code ec;
    ws_.write(net::buffer(bytes), ec);
    return ec;
  }
  bool ended() {
    std::unique_lock lock(mutex_);
    cv_.wait_for(lock, kPatience, [&] { return ended_; });
    return ended_;
  }
  void close() {
    if (!reader_.joinable()) return;
    ::shutdown(beast::get_lowest_layer(ws_).socket().native_handle(), SHUT_RDWR);
    reader_.join();
  }

 private:
  void read() {
    for (;;) {
      beast::flat_buffer buffer;
      beast::error_code ec;
      ws_.read(buffer, ec);
      std::lock_guard lock(mutex_);
      if (ec) {
        ended_ = true;
        cv_.notify_all();
        return;
      }
      messages_.push_back(json::parse(beast::buffers_to_string(buffer.data())));
      cv_.notify_all();
    }
  }
  net::io_context ioc_;
  websocket::stream<beast::tcp_stream> ws_;
  bool accepted_ = false;
  std::thread reader_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<json> messages_;
  bool ended_ = false;
};

// Pose k of the state's run; -1 when there is no run.
std::int64_t pose_k(const json& s) {
  return s["run"].is_object() ? s["run"]["pose"]["k"].get<std::int64_t>() : -1;
}

class StationServer : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("ypsrig-station-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    backend_.emplace((dir_ / "journal.db").string());
  }
  void TearDown() override {
    if (server_) {
      server_->stop();
      thread_.join();
    }
    server_.reset();
    station_.reset();
    fs::remove_all(dir_);
  }

  void serve(ServerOptions o = {}) {
    StationOptions so;
    so.station_id = "ST-test";
    so.version = "test";
    so.journal_path = (dir_ / "journal.db").string();
    so.auth_required = !o.token.empty();
    station_.emplace(*backend_, so);
    o.port = 0;
    auto s = Server::open(*station_, o);
    ASSERT_TRUE(s) << s.error().describe();
    server_ = std::move(*s);
    port_ = server_->port();
    thread_ = std::thread([this] { server_->run(); });
  }

  std::string host() const { return "127.0.0.1:" + std::to_string(port_); }

  Reply get(const std::string& target, const std::string& extra = "") {
    return send_request(port_, "GET " + target + " HTTP/1.1\r\nHost: " + host() + "\r\n" + extra +
                                   "Connection: close\r\n\r\n");
  }
  json state() { return get("/api/state").json(); }

  // A POST as the page sends it (CSRF header, same Origin, JSON); `extra`
  // headers replace nothing, they are added.
  Reply post(const std::string& path, const std::string& body, const std::string& extra = "",
             bool csrf = true) {
    std::string req =
        "POST " + path + " HTTP/1.1\r\nHost: " + host() + "\r\nOrigin: http://" + host() +
        "\r\nContent-Type: application/json\r\nContent-Length: " + std::to_string(body.size()) +
        "\r\n";
    if (csrf) req += "X-Ypsrig-Csrf: " + station_->csrf() + "\r\n";
    req += extra + "Connection: close\r\n\r\n" + body;
    return send_request(port_, req);
  }
  Reply start(const std::string& serial = "YPS-000123") {
    return post("/api/start",
                json{{"serial", serial}, {"operator", "ana"}, {"procedure", "acceptance"}}.dump());
  }

  template <typename Pred>
  json wait_state(Pred pred) {
    const auto end = std::chrono::steady_clock::now() + kPatience;
    json s;
    while (std::chrono::steady_clock::now() < end) {
      s = state();
      if (pred(s)) return s;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    ADD_FAILURE() << "state never reached: " << s.dump();
    return s;
  }
  json wait_verdict() {
    return wait_state([](const json& s) { return !s["verdict"].is_null(); });
  }

  fs::path dir_;
  std::optional<FakeBackend> backend_;
  std::optional<Station> station_;
  std::unique_ptr<Server> server_;
  std::thread thread_;
  unsigned short port_ = 0;
};

TEST_F(StationServer, PageAndStateCarryTheSecurityHeaders) {
  serve();
  const Reply page = get("/");
  ASSERT_EQ(page.status, 200);
  EXPECT_EQ(page.headers.at("content-type"), "text/html; charset=utf-8");
  EXPECT_NE(page.headers.at("content-security-policy").find("default-src 'none'"),
            std::string::npos);
  EXPECT_NE(page.headers.at("content-security-policy").find("frame-ancestors 'none'"),
            std::string::npos);
  EXPECT_EQ(page.headers.at("x-content-type-options"), "nosniff");
  EXPECT_EQ(page.headers.at("referrer-policy"), "no-referrer");
  EXPECT_NE(page.body.find("<html"), std::string::npos);

  const Reply st = get("/api/state");
  ASSERT_EQ(st.status, 200);
  EXPECT_EQ(st.headers.at("cache-control"), "no-store");
  const json s = st.json();
  EXPECT_EQ(s["station"], "ST-test");
  EXPECT_EQ(s["busy"], false);
  EXPECT_EQ(s["run"], nullptr);
  EXPECT_EQ(s["auth_required"], false);
  EXPECT_EQ(s["csrf"], station_->csrf());
  EXPECT_EQ(s["procedures"][0]["serial_pattern"], "^YPS-[0-9]{6}$");
  EXPECT_EQ(s["devices"][0]["state"], "up");
}

TEST_F(StationServer, UnknownPathsAndTraversalAttemptsAre404Or400) {
  serve();
  for (const std::string target :
       {"/nope", "/static/../index.html", "/static/%2e%2e/%2e%2e/etc/passwd",
        "/static/..%2f..%2fetc%2fpasswd", "/artifacts/1/../../journal.db",
        "/artifacts/1/%2e%2e%2fjournal.db", "/artifacts//etc/passwd", "/artifacts/-1/record.json",
        "/artifacts/1/etc/passwd", "/%2fetc%2fpasswd", "//etc/passwd", "/static//etc/passwd",
        "/artifacts/1/report.html/..", "/artifacts/99999999999999999999/record.json",
        "/static/app.js.bak", "/api/../journal.db"})
    EXPECT_EQ(get(target).status, 404) << target;
  for (const std::string target : {"/static/index.html%00.js", "/artifacts/1/report.html%00",
                                   "/%zz", "/static/%2", "http://evil.example/etc/passwd", "*"})
    EXPECT_EQ(get(target).status, 400) << target;
  // The journal is not reachable under any name.
  EXPECT_EQ(get("/journal.db").status, 404);
  EXPECT_EQ(backend_->runs, 0);
}

TEST_F(StationServer, WrongMethodsAre405) {
  serve();
  const Reply r = get("/api/start");
  EXPECT_EQ(r.status, 405);
  EXPECT_EQ(r.headers.at("allow"), "POST");
  EXPECT_EQ(post("/api/state", "{}").status, 405);
  EXPECT_EQ(send_request(port_, "DELETE /api/start HTTP/1.1\r\nHost: " + host() +
                                    "\r\nConnection: close\r\n\r\n")
                .status,
            405);
  EXPECT_EQ(backend_->runs, 0);
}

TEST_F(StationServer, CommandsWithoutCsrfOrFromAnotherOriginAre403) {
  serve();
  const std::string body = json{{"serial", "YPS-000123"}, {"operator", "ana"}}.dump();
  EXPECT_EQ(post("/api/start", body, "", false).status, 403);
  EXPECT_EQ(
      post("/api/start", body, "X-Ypsrig-Csrf: 0123456789abcdef0123456789abcdef\r\n", false).status,
      403);
  // Origin of another site (the header is then sent twice: the last counts).
  EXPECT_EQ(post("/api/start", body, "Origin: http://evil.example\r\n").status, 403);
  EXPECT_EQ(post("/api/start", body, "Origin: null\r\n").status, 403);
  // A DNS-rebinding page: its own name as Host.
  EXPECT_EQ(send_request(port_, "GET /api/state HTTP/1.1\r\nHost: evil.example:" +
                                    std::to_string(port_) + "\r\nConnection: close\r\n\r\n")
                .status,
            403);
  EXPECT_EQ(backend_->runs, 0);
}

TEST_F(StationServer, BadBodiesAre400And415And413) {
  serve();
  EXPECT_EQ(post("/api/start", "{not json").status, 400);
  EXPECT_EQ(post("/api/start", "[1,2]").status, 400);
  EXPECT_EQ(post("/api/start", R"({"serial": 12, "operator": "ana"})").status, 400);
  const Reply bad_serial = start("X-1");
  EXPECT_EQ(bad_serial.status, 400);
  EXPECT_EQ(bad_serial.json()["field"], "serial");
  EXPECT_NE(bad_serial.json()["error"].get<std::string>().find("^YPS-[0-9]{6}$"),
            std::string::npos);
  EXPECT_EQ(post("/api/start", json{{"serial", "YPS-000123"}, {"operator", "a\x1b[2Jb"}}.dump())
                .json()["field"],
            "operator");
  EXPECT_EQ(post("/api/start", json{{"serial", "YPS-000123"}, {"operator", ""}}.dump()).status,
            400);
  EXPECT_EQ(post("/api/start",
                 json{{"serial", "YPS-000123"}, {"operator", "ana"}, {"procedure", "other"}}.dump())
                .json()["field"],
            "procedure");
  EXPECT_EQ(post("/api/abort", "{}").status, 400);
  // Content-Type other than JSON (a form post from another page).
  EXPECT_EQ(send_request(port_, "POST /api/stop HTTP/1.1\r\nHost: " + host() +
                                    "\r\nX-Ypsrig-Csrf: " + station_->csrf() +
                                    "\r\nContent-Type: text/plain\r\nContent-Length: "
                                    "2\r\nConnection: close\r\n\r\n{}")
                .status,
            415);
  // A body over 64 KiB, announced and sent.
  const std::string big(65 * 1024, ' ');
  EXPECT_EQ(post("/api/start", "{" + big + "}").status, 413);
  EXPECT_EQ(backend_->runs, 0);
}

TEST_F(StationServer, HeadersTooLargeAre431) {
  serve();
  const Reply r = get("/api/state", "X-Filler: " + std::string(9000, 'a') + "\r\n");
  EXPECT_EQ(r.status, 431);
}

TEST_F(StationServer, MalformedHttpIs400) {
  serve();
  EXPECT_EQ(send_request(port_, "GARBAGE\r\n\r\n").status, 400);
  EXPECT_EQ(
      send_request(port_, "GET / HTTP/1.1\r\nHost: " + host() + "\r\nContent-Length: -5\r\n\r\n")
          .status,
      400);
  EXPECT_EQ(send_request(port_, "GET / HTTP/1.1\r\nHost: " + host() +
                                    "\r\nTransfer-Encoding: chunked\r\n\r\nzz\r\n")
                .status,
            400);
}

TEST_F(StationServer, OffLoopbackTheServerRefusesToStartWithoutAToken) {
  StationOptions so;
  Station station(*backend_, so);
  ServerOptions o;
  o.address = "0.0.0.0";
  o.port = 0;
  auto refused = Server::open(station, o);
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(refused.error().message.find("token"), std::string::npos);
  o.token = "s3cret";
  EXPECT_TRUE(Server::open(station, o));
  o.address = "not-an-address";
  EXPECT_FALSE(Server::open(station, o));
}

TEST_F(StationServer, WithATokenEveryCommandNeedsIt) {
  ServerOptions o;
  o.token = "0123456789abcdef";
  serve(o);
  EXPECT_EQ(state()["auth_required"], true);
  EXPECT_EQ(start().status, 401);
  const std::string body =
      json{{"serial", "YPS-000123"}, {"operator", "ana"}, {"procedure", "acceptance"}}.dump();
  EXPECT_EQ(post("/api/start", body, "Authorization: Bearer wrong\r\n").status, 401);
  EXPECT_EQ(post("/api/start", body, "Authorization: Bearer 0123456789abcdeF\r\n").status, 401);
  EXPECT_EQ(post("/api/stop", "{}").status, 401);
  EXPECT_EQ(backend_->runs, 0);
  EXPECT_EQ(post("/api/start", body, "Authorization: Bearer 0123456789abcdef\r\n").status, 202);
  EXPECT_EQ(wait_verdict()["verdict"]["outcome"], "PASS");
  EXPECT_EQ(backend_->runs, 1);
}

TEST_F(StationServer, ARunPassesAndLandsInTheHistoryWithItsArtifacts) {
  serve();
  ASSERT_EQ(start().status, 202);
  const json s = wait_verdict();
  EXPECT_EQ(s["verdict"]["outcome"], "PASS");
  EXPECT_EQ(s["verdict"]["serial"], "YPS-000123");
  EXPECT_EQ(s["run"]["state"], "finished");
  EXPECT_EQ(s["run"]["operator"], "ana");
  EXPECT_EQ(s["run"]["pose"]["k"], 3);
  EXPECT_EQ(s["run"]["errors"].size(), 3u);
  EXPECT_EQ(s["run"]["steps"][1]["state"], "pass");
  EXPECT_EQ(s["busy"], false);
  ASSERT_EQ(s["history"].size(), 1u);
  const json h = s["history"][0];
  EXPECT_EQ(h["operator"], "ana");
  EXPECT_EQ(h["outcome"], "PASS");
  const Reply record = get(h["links"]["json"]);
  ASSERT_EQ(record.status, 200);
  EXPECT_EQ(record.headers.at("content-type"), "application/json");
  EXPECT_NE(record.body.find("\"ana\""), std::string::npos) << "the record carries the operator";
  const Reply html = get(h["links"]["html"]);
  ASSERT_EQ(html.status, 200);
  EXPECT_NE(html.headers.at("content-security-policy").find("sandbox"), std::string::npos);
  EXPECT_EQ(get(h["links"]["junit"]).status, 200);
  const Reply pdf = get(h["links"]["certificate"]);
  ASSERT_EQ(pdf.status, 200);
  EXPECT_EQ(pdf.body.rfind("%PDF", 0), 0u);
  // Runs the journal does not have.
  EXPECT_EQ(get("/artifacts/2/record.json").status, 404);
  EXPECT_EQ(get("/artifacts/0/record.json").status, 404);
}

TEST_F(StationServer, AFailingUnitNamesItsFailingMeasurement) {
  backend_->failing_value = 3.4;
  serve();
  ASSERT_EQ(start().status, 202);
  const json v = wait_verdict()["verdict"];
  EXPECT_EQ(v["outcome"], "FAIL");
  ASSERT_EQ(v["failing"].size(), 1u);
  EXPECT_EQ(v["failing"][0]["measurement"], "position_error_mm");
  EXPECT_EQ(v["failing"][0]["value"], 3.4);
  EXPECT_EQ(v["failing"][0]["limit"], "<= 3");
}

TEST_F(StationServer, ASecondStartWhileARunGoesOnIsRefused) {
  backend_->paced = true;
  serve();
  ASSERT_EQ(start().status, 202);
  const Reply second = start("YPS-000999");
  EXPECT_EQ(second.status, 409);
  EXPECT_NE(second.json()["error"].get<std::string>().find("YPS-000123"), std::string::npos);
  EXPECT_EQ(state()["run"]["serial"], "YPS-000123");
  for (int k = 0; k < 3; ++k) backend_->release_pose();
  EXPECT_EQ(wait_verdict()["verdict"]["outcome"], "PASS");
  EXPECT_EQ(backend_->runs, 1);
  // The next unit may start, and the verdict is cleared for it.
  backend_->paced = false;
  ASSERT_EQ(start("YPS-000124").status, 202);
  EXPECT_EQ(wait_verdict()["verdict"]["serial"], "YPS-000124");
  EXPECT_EQ(state()["history"].size(), 2u);
  EXPECT_EQ(state()["history"][0]["serial"], "YPS-000124") << "newest first";
}

TEST_F(StationServer, StopMidRunEndsAbortedWithTeardown) {
  backend_->paced = true;
  serve();
  EXPECT_EQ(post("/api/stop", "{}").status, 409) << "nothing to stop yet";
  ASSERT_EQ(start().status, 202);
  backend_->release_pose();
  wait_state([](const json& s) { return pose_k(s) == 1; });
  ASSERT_EQ(post("/api/stop", "{}").status, 202);
  const json s = wait_verdict();
  EXPECT_EQ(s["verdict"]["outcome"], "ABORTED");
  EXPECT_TRUE(backend_->teardown_ran);
  EXPECT_EQ(s["run"]["steps"][2]["state"], "pass") << "teardown ran";
  EXPECT_EQ(s["history"][0]["outcome"], "ABORTED");
}

TEST_F(StationServer, AbortNeedsConfirmationAndSkipsTeardown) {
  backend_->paced = true;
  serve();
  ASSERT_EQ(start().status, 202);
  EXPECT_EQ(post("/api/abort", R"({"confirm": false})").status, 400);
  EXPECT_EQ(state()["busy"], true);
  ASSERT_EQ(post("/api/abort", R"({"confirm": true})").status, 202);
  EXPECT_EQ(wait_verdict()["verdict"]["outcome"], "ABORTED");
  EXPECT_FALSE(backend_->teardown_ran);
}

TEST_F(StationServer, APromptIsAnsweredFromThePage) {
  backend_->with_prompt = true;
  serve();
  ASSERT_EQ(start().status, 202);
  const json s = wait_state(
      [](const json& st) { return st["run"].is_object() && !st["run"]["prompt"].is_null(); });
  const json prompt = s["run"]["prompt"];
  EXPECT_EQ(prompt["text"], "Mount the unit");
  EXPECT_EQ(prompt["choices"], json({"OK", "Cancel"}));
  EXPECT_EQ(s["run"]["activity"], "prompt");
  EXPECT_EQ(post("/api/prompt", json{{"id", "p999"}, {"answer", "OK"}}.dump()).status, 409);
  EXPECT_EQ(post("/api/prompt", json{{"id", prompt["id"]}, {"answer", "Maybe"}}.dump()).status,
            400);
  ASSERT_EQ(post("/api/prompt", json{{"id", prompt["id"]}, {"answer", "OK"}}.dump()).status, 200);
  EXPECT_EQ(wait_verdict()["verdict"]["outcome"], "PASS");
  EXPECT_EQ(backend_->last_answer, "OK");
  // Answered once: the same id again is stale.
  EXPECT_EQ(post("/api/prompt", json{{"id", prompt["id"]}, {"answer", "OK"}}.dump()).status, 409);
}

TEST_F(StationServer, StopWhileAPromptIsOpenEndsTheRun) {
  backend_->with_prompt = true;
  serve();
  ASSERT_EQ(start().status, 202);
  wait_state(
      [](const json& st) { return st["run"].is_object() && !st["run"]["prompt"].is_null(); });
  ASSERT_EQ(post("/api/stop", "{}").status, 202);
  EXPECT_EQ(wait_verdict()["verdict"]["outcome"], "ABORTED");
  EXPECT_EQ(backend_->last_answer, "<none>");
}

TEST_F(StationServer, ViewersGetTheCurrentStateAndEveryChange) {
  backend_->paced = true;
  serve();
  Viewer first(port_);
  ASSERT_TRUE(first.accepted());
  ASSERT_TRUE(first.wait_for([](const json& s) { return s["busy"] == false; }));
  ASSERT_EQ(start().status, 202);
  backend_->release_pose();
  ASSERT_TRUE(first.wait_for([](const json& s) { return pose_k(s) == 1; }));
  // A reload mid-run: a new viewer gets the current state at once.
  Viewer second(port_);
  ASSERT_TRUE(second.accepted());
  const auto now = second.wait_for([](const json&) { return true; });
  ASSERT_TRUE(now);
  EXPECT_EQ((*now)["busy"], true);
  EXPECT_EQ((*now)["run"]["pose"]["k"], 1);
  backend_->release_pose();
  backend_->release_pose();
  for (Viewer* v : {&first, &second}) {
    const auto end = v->wait_for([](const json& s) { return !s["verdict"].is_null(); });
    ASSERT_TRUE(end);
    EXPECT_EQ((*end)["verdict"]["outcome"], "PASS");
  }
  // What a viewer sends is ignored ...
  Viewer talker(port_, "", /*reading=*/false);
  ASSERT_TRUE(talker.accepted());
  EXPECT_FALSE(talker.send("hello"));
  EXPECT_EQ(state()["busy"], false);
  // ... and a message over the limit closes it.
  (void)talker.send(std::string(8 * 1024, 'x'));
  talker.start_reading();
  EXPECT_TRUE(talker.ended());
}

TEST_F(StationServer, ChangesAreCoalesced) {
  backend_->poses = 200;
  serve();
  Viewer v(port_);
  ASSERT_TRUE(v.accepted());
  ASSERT_TRUE(v.wait_for([](const json&) { return true; }));
  ASSERT_EQ(start().status, 202);
  ASSERT_TRUE(v.wait_for([](const json& s) { return !s["verdict"].is_null(); }));
  // 200 poses make ~800 changes (activity, error, progress per pose) in a
  // few milliseconds: at most one message per 50 ms reaches the viewer.
  EXPECT_LT(v.count(), 50u);
}

TEST_F(StationServer, AWebSocketFromAnotherOriginIsRefused) {
  serve();
  Viewer v(port_, "http://evil.example");
  EXPECT_FALSE(v.accepted());
  EXPECT_EQ(get("/api/events").status, 426);
}

TEST_F(StationServer, SlowClientsAreClosed) {
  ServerOptions o;
  o.limits.request_timeout = std::chrono::milliseconds(200);
  serve(o);
  Connection slow(port_);
  ASSERT_TRUE(slow.send("GET /api/state HTTP/1.1\r\nHost: "));
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_TRUE(slow.closed_by_server());
  EXPECT_LT(std::chrono::steady_clock::now() - t0, kPatience);
  // The server still answers others.
  EXPECT_EQ(get("/api/state").status, 200);
}

TEST_F(StationServer, TooManyRequestsOnOneConnectionAre429) {
  ServerOptions o;
  o.limits.request_burst = 5;
  o.limits.requests_per_second = 1;
  serve(o);
  std::string pipelined;
  for (int i = 0; i < 10; ++i)
    pipelined += "GET /api/state HTTP/1.1\r\nHost: " + host() + "\r\n\r\n";
  Connection c(port_);
  ASSERT_TRUE(c.send(pipelined));
  const std::string all = c.read_all();
  EXPECT_NE(all.find("HTTP/1.1 429"), std::string::npos);
  EXPECT_EQ(all.find("HTTP/1.1 200"), 0u);
}

TEST_F(StationServer, ConnectionsOverTheLimitAre503) {
  ServerOptions o;
  o.limits.max_connections = 2;
  serve(o);
  Connection a(port_), b(port_);
  ASSERT_TRUE(a.send("GET /api/state HTTP/1.1\r\nHost: " + host() + "\r\n\r\n"));
  ASSERT_TRUE(b.send("GET /api/state HTTP/1.1\r\nHost: " + host() + "\r\n\r\n"));
  // Both answered and kept open (keep-alive): they count.
  EXPECT_EQ(parse_reply(a.read_some()).status, 200);
  EXPECT_EQ(parse_reply(b.read_some()).status, 200);
  EXPECT_EQ(get("/api/state").status, 503);
}

}  // namespace
}  // namespace ypsrig::station::testing
