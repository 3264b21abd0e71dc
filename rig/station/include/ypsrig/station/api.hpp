// The station's HTTP API (notes: station-api.md) as a pure function from a
// parsed request to a response: routing, the security checks and the headers
// every response carries. No sockets here: server.hpp parses the bytes and
// writes the answer; the fuzzer and the unit tests call handle() directly.
//
// Order of the checks (the first that fails answers; none of them touches
// the rig): Host allowed (403) → path decodes (400: bad %-escape, NUL) →
// route (404) → method (405) → token (401, state-changing requests, when one
// is configured) → CSRF header and Origin (403) → Content-Type (415) → body
// size (413) → JSON (400) → the command (station.hpp). Routes match the
// decoded path exactly; nothing from the URL ever becomes a file-system
// path (assets are compiled in, artifacts are rendered from the journal).
//
// Thread safety: handle() is const and may run on any thread (the Station
// is thread-safe).
#pragma once

#include <cstddef>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "ypsrig/station/station.hpp"

namespace ypsrig::station {

struct HttpRequest {
  std::string method;                          // "GET", "POST", ... as sent
  std::string target;                          // origin-form: "/api/state?x=1"
  std::map<std::string, std::string> headers;  // names lower-case; a repeated header: the last
  std::string body;
  std::string header(const std::string& lower_name) const;
};

struct HttpResponse {
  int status = 200;
  std::vector<std::pair<std::string, std::string>> headers;  // Content-Type among them
  std::string body;
};

struct ApiOptions {
  std::string token;  // bearer token of state-changing requests; "" = none needed
  // Host header values accepted, e.g. {"127.0.0.1:8080", "localhost:8080"}
  // (a DNS-rebinding page names its own host); empty = any host.
  std::vector<std::string> allowed_hosts;
  std::size_t max_body_bytes = 64 * 1024;
};

class Api {
 public:
  Api(Station& station, ApiOptions options);
  HttpResponse handle(const HttpRequest& request) const;
  // A WebSocket upgrade of GET /api/events: nullopt when it may proceed,
  // else the refusal (bad Host, foreign Origin, wrong path).
  std::optional<HttpResponse> refuse_upgrade(const HttpRequest& request) const;
  // The one live-updates path.
  static constexpr std::string_view kEventsPath = "/api/events";
  // A response with the security headers and `status` (an error body is
  // {"error": message}); for the server's own refusals (413, 429, 503, ...).
  static HttpResponse error(int status, const std::string& message);

 private:
  std::optional<HttpResponse> refuse_host(const HttpRequest& request) const;
  std::optional<HttpResponse> refuse_origin(const HttpRequest& request) const;
  Station& station_;
  const ApiOptions options_;
};

// The path of `target` %-decoded (the query dropped); nullopt for a bad
// escape, an encoded NUL or a target not starting with '/'.
std::optional<std::string> decode_path(std::string_view target);

}  // namespace ypsrig::station
