// The operator station's two timings (issue 16), printed:
// - page load: GET / and every asset the page names, over one keep-alive
//   connection on loopback (the server's share of a page load; the browser's
//   own is measured by tests/station with playwright);
// - event latency from the rig to the WebSocket: a real unit on
//   fixtures/rigs/sim.yaml (RigBackend: RunSession on the simulated rig, at
//   `--sim-speed` real seconds per simulated second), each committed pose's
//   event stamped as the run reports it, and the first WebSocket message
//   showing that pose stamped as a viewer receives it. Includes the
//   coalescing (at most one push per 50 ms, by design).
// Usage: station_latency [PROCEDURE] [SIM_SPEED]  (defaults:
// procedures/acceptance.yaml, 1.0). A plain program, not Google Benchmark:
// one run is one sample set.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <mutex>
#include <regex>
#include <thread>

#include "station_server/station_client.hpp"
#include "ypsrig/station/rig_backend.hpp"
#include "ypsrig/station/server.hpp"
#include "ypsrig/station/station.hpp"

namespace {

using namespace ypsrig::station;
using Clock = std::chrono::steady_clock;
using json = nlohmann::json;

// The rig's events, stamped on their way to the station.
class Stamped final : public RunEvents {
 public:
  explicit Stamped(RunEvents& inner) : inner_(inner) {}
  void planned(const std::vector<PlannedStep>& s, double p, double r) override {
    inner_.planned(s, p, r);
  }
  void step_began(const std::string& s) override {
    ++step_;
    inner_.step_began(s);
  }
  void step_ended(const std::string& s, ypsrig::rig::journal::Outcome o) override {
    inner_.step_ended(s, o);
  }
  void pose_done(const std::string& s, std::int64_t done, std::int64_t total, double eta) override {
    {
      std::lock_guard lock(mutex);
      at[{step_, done}] = Clock::now();
    }
    inner_.pose_done(s, done, total, eta);
  }
  void pose_error(const std::string& s, std::int64_t p, double a, double b) override {
    inner_.pose_error(s, p, a, b);
  }
  void activity(const std::string& w) override { inner_.activity(w); }
  std::optional<std::string> ask(const PromptQuestion& q) override { return inner_.ask(q); }

  std::mutex mutex;
  std::map<std::pair<int, std::int64_t>, Clock::time_point> at;  // (step #, pose k) -> when

 private:
  RunEvents& inner_;
  int step_ = 0;
};

class StampingBackend final : public RunBackend {
 public:
  explicit StampingBackend(RunBackend& b) : b_(b) {}
  StationInfo info() override { return b_.info(); }
  RunEnd run(const StartRequest& r, RunEvents& e) override {
    stamped.emplace(e);
    return b_.run(r, *stamped);
  }
  void terminate() override { b_.terminate(); }
  void abort() override { b_.abort(); }
  std::optional<Stamped> stamped;

 private:
  RunBackend& b_;
};

// A minimal WebSocket client on a raw socket: the upgrade, then unmasked
// server text frames (fragments joined; control frames skipped).
class RawViewer {
 public:
  explicit RawViewer(unsigned short port) : c_(port) {
    c_.send("GET /api/events HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port) +
            "\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: "
            "dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n");
    while (buffer_.find("\r\n\r\n") == std::string::npos) buffer_ += c_.read_some();
    buffer_.erase(0, buffer_.find("\r\n\r\n") + 4);
  }
  // The next message, or "" when the connection ends.
  std::string next() {
    for (;;) {
      if (buffer_.size() >= 2) {
        std::size_t len = static_cast<unsigned char>(buffer_[1]) & 0x7f, head = 2;
        if (len == 126 && buffer_.size() >= 4) {
          len = (std::size_t(static_cast<unsigned char>(buffer_[2])) << 8) |
                static_cast<unsigned char>(buffer_[3]);
          head = 4;
        } else if (len == 127 && buffer_.size() >= 10) {
          len = 0;
          for (int i = 2; i < 10; ++i) len = (len << 8) | static_cast<unsigned char>(buffer_[i]);
          head = 10;
        } else if (len >= 126) {
          head = 0;
        }
        if (head && buffer_.size() >= head + len) {
          const int opcode = buffer_[0] & 0x0f;
          const bool fin = (buffer_[0] & 0x80) != 0;
          if (opcode == 1 || opcode == 0) message_ += buffer_.substr(head, len);
          buffer_.erase(0, head + len);
          if ((opcode == 1 || opcode == 0) && fin) return std::exchange(message_, "");
          continue;  // a fragment, a ping
        }
      }
      const std::string more = c_.read_some();
      if (more.empty()) return "";
      buffer_ += more;
    }
  }

 private:
  testing::Connection c_;
  std::string buffer_, message_;
};

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(p * static_cast<double>(v.size() - 1))];
}

}  // namespace

int main(int argc, char** argv) {
  const std::string src = YPSRIG_SOURCE_DIR;
  const std::string procedure = argc > 1 ? argv[1] : src + "/procedures/acceptance.yaml";
  const double speed = argc > 2 ? std::stod(argv[2]) : 1.0;
  const std::string out = "/tmp/ypsrig-station-latency-" + std::to_string(::getpid());
  RigBackendOptions o;
  o.rig = src + "/fixtures/rigs/sim.yaml";
  o.procedures = {procedure};
  o.out = out;
  o.sim_clock_scale = speed;
  auto rig = RigBackend::open(o);
  if (!rig) {
    std::fprintf(stderr, "%s\n", rig.error().message.c_str());
    return 2;
  }
  StampingBackend backend(**rig);
  StationOptions so;
  so.journal_path = (*rig)->journal_path();
  Station station(backend, so);
  ServerOptions server_options;
  server_options.port = 0;
  auto server = Server::open(station, server_options);
  if (!server) return 3;
  std::thread io([&] { (*server)->run(); });
  const auto port = (*server)->port();
  const std::string host = "127.0.0.1:" + std::to_string(port);

  // Page load: the page and its assets, 20 times.
  std::vector<double> page_ms;
  std::size_t page_bytes = 0;
  for (int i = 0; i < 20; ++i) {
    testing::Connection c(port);
    const auto t0 = Clock::now();
    page_bytes = 0;
    for (const char* target : {"/", "/static/app.js", "/static/app.css", "/api/state"}) {
      c.send(std::string("GET ") + target + " HTTP/1.1\r\nHost: " + host + "\r\n\r\n");
      std::string got;
      testing::Reply r;
      while (r.status == 0 || r.body.size() < std::stoul(r.headers["content-length"])) {
        got += c.read_some();
        r = testing::parse_reply(got);
        if (r.status != 0 && !r.headers.count("content-length")) break;
      }
      page_bytes += r.body.size();
    }
    page_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }

  // Event latency over one unit.
  RawViewer viewer(port);
  viewer.next();  // the state on connect
  const auto start = station.start({{"serial", "YPS-000001"},
                                    {"operator", "bench"},
                                    {"procedure", station.state()["procedures"][0]["name"]}});
  if (start.status != 202) {
    std::fprintf(stderr, "start refused: %s\n", start.body.dump().c_str());
    return 3;
  }
  std::vector<double> latency_ms;
  std::map<std::pair<int, std::int64_t>, bool> seen;
  int step = 0;
  std::string last_step;
  for (;;) {
    const std::string m = viewer.next();
    const auto t = Clock::now();
    if (m.empty() && station.state()["busy"] == true) continue;  // a quiet 10 s (receive timeout)
    if (m.empty()) break;
    const json s = json::parse(m)["state"];
    if (!s["run"].is_object()) continue;
    const json& run = s["run"];
    if (run["current_step"].get<int>() >= 0) step = run["current_step"].get<int>() + 1;
    const std::int64_t k = run["pose"]["k"];
    std::lock_guard lock(backend.stamped->mutex);
    // Every pose stamped and not yet shown, up to the one this message shows.
    for (auto& [key, when] : backend.stamped->at)
      if (!seen[key] && when <= t && key.second <= k && key.second > 0) {
        seen[key] = true;
        if (key.second == k)
          latency_ms.push_back(std::chrono::duration<double, std::milli>(t - when).count());
      }
    if (!s["verdict"].is_null()) break;
  }
  (void)step;
  const auto verdict = station.state()["verdict"];
  std::printf(
      "page load (GET / + app.js + app.css + /api/state, one connection, %zu bytes): "
      "median %.2f ms, p95 %.2f ms over %zu loads\n",
      page_bytes, percentile(page_ms, 0.5), percentile(page_ms, 0.95), page_ms.size());
  std::printf(
      "event latency rig -> WebSocket (pose committed -> first message showing it, "
      "sim speed %.2f): median %.2f ms, p95 %.2f ms, max %.2f ms over %zu poses; run %s\n",
      speed, percentile(latency_ms, 0.5), percentile(latency_ms, 0.95), percentile(latency_ms, 1.0),
      latency_ms.size(), verdict.is_null() ? "?" : verdict["outcome"].get<std::string>().c_str());
  (*server)->stop();
  io.join();
  server->reset();
  std::filesystem::remove_all(out);
  return 0;
}
