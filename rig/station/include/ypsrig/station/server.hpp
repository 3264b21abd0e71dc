// The station's HTTP + WebSocket server (Boost.Beast on Boost.Asio): serves
// the Api on one listening socket from one I/O thread (run()), and pushes
// the station's state to every WebSocket viewer of /api/events, coalesced
// (at most one message per ServerLimits::push_interval; a viewer that is
// still busy with an older message gets only the newest one next).
//
// Hostile clients are bounded (ServerLimits): header and body size (431,
// 413), the time a request may take to arrive (slow clients are closed),
// requests per second per connection (429, then closed), connections at
// once (503 to the one over), WebSocket message size (closed), and the time
// a viewer may take to read (closed). None of that touches the rig.
//
// Lifecycle: open() binds and listens (nothing is served yet); run() serves
// on the calling thread until stop() (thread-safe, from any thread); the
// destructor closes everything. The Station must outlive the Server.
#pragma once

#include <chrono>
#include <cstddef>
#include <memory>
#include <string>
#include <string_view>

#include "ypsrig/foundation/result.hpp"
#include "ypsrig/station/api.hpp"

namespace ypsrig::station {

struct ServerLimits {
  std::size_t max_header_bytes = 8 * 1024;
  std::size_t max_body_bytes = 64 * 1024;
  std::chrono::milliseconds request_timeout{10'000};  // whole request, first byte to last
  std::chrono::milliseconds idle_timeout{30'000};     // keep-alive and WebSocket silence
  std::chrono::milliseconds write_timeout{10'000};    // a client that does not read
  double requests_per_second = 50;                    // per connection, sustained ...
  double request_burst = 100;                         // ... after a burst of this many
  std::size_t max_connections = 64;
  std::size_t max_ws_message_bytes = 4 * 1024;
  std::chrono::milliseconds push_interval{50};
};

struct ServerOptions {
  std::string address = "127.0.0.1";
  unsigned short port = 8080;  // 0 = any free port (tests): port() tells which
  std::string token;           // required when address is not a loopback address
  ServerLimits limits;
};

class Server {
 public:
  // Errors: kInvalidArgument for an address that does not parse or a
  // non-loopback address without a token; kIo when it cannot listen there.
  static Result<std::unique_ptr<Server>> open(Station& station, const ServerOptions& options);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  unsigned short port() const;
  void run();
  void stop();

 private:
  struct Impl;
  explicit Server(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// One request's bytes parsed as the server parses them (same limits) and
// answered by `api`: the fuzzer's entry point. A request the parser refuses
// gets the status the server would send (400, 413, 431).
HttpResponse answer_raw_request(const Api& api, std::string_view bytes,
                                const ServerLimits& limits = {});

}  // namespace ypsrig::station
