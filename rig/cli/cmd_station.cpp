// `ypsrig station serve --rig RIG --procedure FILE [--procedure FILE ...]
// [--calibration CAL] [--out DIR] [--db FILE] [--station ID]
// [--listen 127.0.0.1:8080] [--token-file FILE] [--push URL]` — the operator
// station (rig/station): argument checks and wiring only. Serves until
// SIGINT/SIGTERM; a run going on is then stopped (teardown runs).
// Exit codes: 0 served and stopped, 2 bad input (nothing served), 3 the
// server failed.
#include <atomic>
#include <fstream>
#include <iostream>
#include <sstream>

#include "cli.hpp"
#include "ypsrig/results/server_url.hpp"
#include "ypsrig/rig/config/config_error.hpp"
#include "ypsrig/rig/session/stop_signals.hpp"
#include "ypsrig/station/forwarder.hpp"
#include "ypsrig/station/rig_backend.hpp"
#include "ypsrig/station/server.hpp"

namespace ypsrig::cli {

namespace {

struct StationArgs {
  station::RigBackendOptions backend;
  std::string listen = "127.0.0.1:8080", token_file, push;
  double sim_speed = 1.0;
};

// A token file: one line, at least kMinTokenBytes printable characters (a
// guessable token is no protection on a factory network).
constexpr std::size_t kMinTokenBytes = 16;

rig::ConfigError bad(const std::string& option, const std::string& value,
                     const std::string& expected) {
  return rig::ConfigError({"command line", 0, 0}, option, value, expected);
}

std::string read_token(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  if (!in) throw bad("--token-file", path, "a readable file holding the token");
  std::string token = ss.str();
  while (!token.empty() && (token.back() == '\n' || token.back() == '\r')) token.pop_back();
  const bool printable =
      std::all_of(token.begin(), token.end(), [](unsigned char c) { return c > 0x20 && c < 0x7f; });
  if (token.size() < kMinTokenBytes || !printable)
    throw bad("--token-file", path,
              "one line of at least " + std::to_string(kMinTokenBytes) +
                  " printable characters without spaces (e.g. `openssl rand -hex 16`)");
  return token;
}

// "127.0.0.1:8080", "0.0.0.0:80", "[::1]:8080".
std::pair<std::string, unsigned short> parse_listen(const std::string& text) {
  const auto colon = text.rfind(':');
  std::string host = colon == std::string::npos ? "" : text.substr(0, colon);
  const std::string port = colon == std::string::npos ? "" : text.substr(colon + 1);
  if (host.size() > 2 && host.front() == '[' && host.back() == ']')
    host = host.substr(1, host.size() - 2);
  const bool digits =
      !port.empty() && port.size() <= 5 &&
      std::all_of(port.begin(), port.end(), [](char c) { return c >= '0' && c <= '9'; });
  if (host.empty() || !digits || std::stoul(port) > 65535)
    throw bad("--listen", text, "ADDRESS:PORT, e.g. 127.0.0.1:8080 or [::1]:8080");
  return {host, static_cast<unsigned short>(std::stoul(port))};
}

int station_command(StationArgs a) {
  std::atomic<station::Server*> serving{nullptr};
  std::atomic<station::RigBackend*> running{nullptr};
  std::atomic<bool> stop_early{false};
  // Once: the server stops (a run going on is stopped with teardown); twice:
  // the run aborts (safe state, no teardown).
  rig::StopSignals signals(
      [&] {
        stop_early = true;
        if (auto* s = serving.load()) s->stop();
      },
      [&] {
        if (auto* b = running.load()) b->abort();
      },
      kExitAborted);
  signals.recording();

  const auto [address, port] = parse_listen(a.listen);
  station::ServerOptions server_options;
  server_options.address = address;
  server_options.port = port;
  if (!a.token_file.empty()) server_options.token = read_token(a.token_file);
  std::optional<results::ServerUrl> push_url;
  if (!a.push.empty()) {
    auto u = results::parse_server_url(a.push);
    if (!u) throw bad("--push", a.push, u.error().message);
    push_url = *u;
  }
  a.backend.sim_clock_scale = a.sim_speed;
  auto backend = station::RigBackend::open(a.backend);
  if (!backend) {
    std::cerr << "ypsrig: " << backend.error().message << "\n";
    return kExitBadInput;
  }
  running = backend->get();
  std::optional<station::Forwarder> forwarder;
  if (push_url) forwarder.emplace((*backend)->journal_path(), *push_url);

  station::StationOptions so;
  so.station_id = a.backend.station;
  so.version = YPSRIG_VERSION;
  so.journal_path = (*backend)->journal_path();
  so.auth_required = !server_options.token.empty();
  if (forwarder) so.on_run_end = [&forwarder] { forwarder->kick(); };
  station::Station station(**backend, so);
  auto server = station::Server::open(station, server_options);
  if (!server) {
    std::cerr << "ypsrig: " << server.error().message << "\n";
    return server.error().code == ErrorCode::kInvalidArgument ? kExitBadInput : kExitAborted;
  }
  serving = server->get();
  std::cerr << "station: serving " << (*backend)->info().rig_name << " on http://"
            << (address.find(':') != std::string::npos ? "[" + address + "]" : address) << ":"
            << (*server)->port() << "/ (journal " << so.journal_path << ")" << std::endl;
  if (!stop_early) (*server)->run();
  serving = nullptr;
  std::cerr << "station: stopped\n";
  return kExitPass;
}

}  // namespace

void add_station_command(CLI::App& app, int& exit_code) {
  auto* station = app.add_subcommand("station", "The operator station: a web page for the line");
  station->require_subcommand(1);
  auto* serve = station->add_subcommand(
      "serve", "Serve one station (one rig, one run at a time) over HTTP + WebSocket");
  auto a = std::make_shared<StationArgs>();
  serve->add_option("--rig", a->backend.rig, "rig file")->required()->check(CLI::ExistingFile);
  serve->add_option("--procedure", a->backend.procedures, "procedure file offered (repeatable)")
      ->required()
      ->check(CLI::ExistingFile);
  serve
      ->add_option("--calibration", a->backend.calibration,
                   "calibration file: measure with it instead of the rig's")
      ->check(CLI::ExistingFile);
  serve->add_option("--out", a->backend.out, "folder of the records and the journal")
      ->capture_default_str();
  serve->add_option("--db", a->backend.db, "journal database (default OUT/journal.db)");
  serve->add_option("--station", a->backend.station, "station name for the records")
      ->capture_default_str();
  serve
      ->add_option("--listen", a->listen,
                   "ADDRESS:PORT to serve on; an address other than loopback needs --token-file")
      ->capture_default_str();
  serve->add_option("--token-file", a->token_file,
                    "file with the token every state-changing request must carry "
                    "(Authorization: Bearer)");
  serve->add_option("--push", a->push,
                    "forward each finished run to this results server in the background "
                    "(postgresql://USER@HOST:PORT/DB); an absent server is caught up later");
  serve
      ->add_option("--sim-speed", a->sim_speed,
                   "simulated rigs: real seconds per simulated second (0 = as fast as possible)")
      ->check(CLI::Range(0.0, 100.0))
      ->capture_default_str();
  serve->callback([a, &exit_code] { exit_code = guarded([&] { return station_command(*a); }); });
}

}  // namespace ypsrig::cli
