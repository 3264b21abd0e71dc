#include "ypsrig/station/api.hpp"

#include <openssl/crypto.h>

#include <algorithm>
#include <charconv>

#include "ypsrig/rig/operator_text.hpp"
#include "ypsrig/station/assets.hpp"

namespace ypsrig::station {

namespace {

using json = nlohmann::json;

constexpr const char* kPageCsp =
    "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data:; "
    "connect-src 'self'; base-uri 'none'; form-action 'self'; frame-ancestors 'none'";
// A report is self-contained HTML with inline styles and no script; it runs
// sandboxed (no script, no same-origin access to the API).
constexpr const char* kArtifactCsp =
    "default-src 'none'; style-src 'unsafe-inline'; img-src data:; base-uri 'none'; "
    "form-action 'none'; frame-ancestors 'none'; sandbox";

HttpResponse respond(int status, std::string content_type, std::string body,
                     const char* csp = kPageCsp) {
  HttpResponse r;
  r.status = status;
  r.headers = {{"Content-Type", std::move(content_type)},
               {"Content-Security-Policy", csp},
               {"X-Content-Type-Options", "nosniff"},
               {"Referrer-Policy", "no-referrer"},
               {"X-Frame-Options", "DENY"},
               {"Cross-Origin-Opener-Policy", "same-origin"},
               {"Cross-Origin-Resource-Policy", "same-origin"}};
  r.body = std::move(body);
  return r;
}

HttpResponse respond_json(int status, const json& body) {
  auto r = respond(status, "application/json",
                   body.dump(-1, ' ', false, json::error_handler_t::replace));
  r.headers.emplace_back("Cache-Control", "no-store");
  return r;
}

// Constant-time comparison: the token's bytes must not leak through timing.
bool same_secret(const std::string& a, const std::string& b) {
  return a.size() == b.size() && CRYPTO_memcmp(a.data(), b.data(), a.size()) == 0;
}

int hex_digit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// "/artifacts/12/report.html" -> {12, "report.html"}; a run id is 1 to 18
// decimal digits, nothing else.
std::optional<std::pair<std::int64_t, std::string>> artifact_route(std::string_view path) {
  constexpr std::string_view kPrefix = "/artifacts/";
  if (!path.starts_with(kPrefix)) return std::nullopt;
  path.remove_prefix(kPrefix.size());
  const auto slash = path.find('/');
  if (slash == std::string_view::npos || slash == 0 || slash > 18) return std::nullopt;
  const auto digits = path.substr(0, slash);
  if (!std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; }))
    return std::nullopt;
  std::int64_t run = 0;
  std::from_chars(digits.data(), digits.data() + digits.size(), run);
  return std::pair{run, std::string(path.substr(slash + 1))};
}

}  // namespace

std::string HttpRequest::header(const std::string& lower_name) const {
  const auto it = headers.find(lower_name);
  return it == headers.end() ? "" : it->second;
}

std::optional<std::string> decode_path(std::string_view target) {
  if (target.empty() || target.front() != '/') return std::nullopt;
  target = target.substr(0, target.find_first_of("?#"));
  std::string out;
  for (std::size_t i = 0; i < target.size(); ++i) {
    char c = target[i];
    if (c == '%') {
      if (i + 2 >= target.size()) return std::nullopt;
      const int hi = hex_digit(target[i + 1]), lo = hex_digit(target[i + 2]);
      if (hi < 0 || lo < 0) return std::nullopt;
      c = static_cast<char>(hi * 16 + lo);
      i += 2;
    }
    if (c == '\0') return std::nullopt;
    out += c;
  }
  return out;
}

Api::Api(Station& station, ApiOptions options) : station_(station), options_(std::move(options)) {}

HttpResponse Api::error(int status, const std::string& message) {
  return respond_json(status, {{"error", message}});
}

std::optional<HttpResponse> Api::refuse_host(const HttpRequest& request) const {
  const std::string host = request.header("host");
  if (!options_.allowed_hosts.empty() &&
      std::find(options_.allowed_hosts.begin(), options_.allowed_hosts.end(), host) ==
          options_.allowed_hosts.end())
    return error(403, "Host '" + rig::printable(host) + "' is not this station's");
  return std::nullopt;
}

std::optional<HttpResponse> Api::refuse_origin(const HttpRequest& request) const {
  if (auto refused = refuse_host(request)) return refused;
  const std::string host = request.header("host");
  if (request.headers.count("origin") && request.header("origin") != "http://" + host)
    return error(403,
                 "Origin '" + rig::printable(request.header("origin")) + "' is not this station's");
  return std::nullopt;
}

std::optional<HttpResponse> Api::refuse_upgrade(const HttpRequest& request) const {
  if (decode_path(request.target) != std::string(kEventsPath))
    return error(404, "no WebSocket here (only " + std::string(kEventsPath) + ")");
  return refuse_origin(request);
}

HttpResponse Api::handle(const HttpRequest& request) const {
  if (auto refused = refuse_host(request)) return *refused;
  const auto path = decode_path(request.target);
  if (!path) return error(400, "malformed request target");

  const bool read = request.method == "GET" || request.method == "HEAD";
  auto only = [&](const char* allowed) {
    auto r = error(405, std::string("method not allowed (") + allowed + ")");
    r.headers.emplace_back("Allow", allowed);
    return r;
  };

  // Read-only routes.
  const Asset* asset = nullptr;
  if (*path == "/" || *path == "/index.html")
    asset = find_asset("index.html");
  else if (path->starts_with("/static/"))
    asset = find_asset(std::string_view(*path).substr(8));
  if (asset || *path == "/api/state" || *path == kEventsPath || artifact_route(*path)) {
    if (!read) return only("GET, HEAD");
    HttpResponse r;
    if (asset) {
      r = respond(200, std::string(asset->content_type), std::string(asset->body));
      r.headers.emplace_back("Cache-Control", "no-cache");
    } else if (*path == "/api/state") {
      r = respond_json(200, station_.state());
    } else if (*path == kEventsPath) {
      r = error(426, "GET /api/events is a WebSocket: send an Upgrade request");
      r.headers.emplace_back("Upgrade", "websocket");
    } else {
      const auto [run, name] = *artifact_route(*path);
      const auto artifact = station_.artifact(run, name);
      if (!artifact) return error(404, "no such artifact of this journal's runs");
      r = respond(200, artifact->content_type, artifact->body, kArtifactCsp);
      r.headers.emplace_back("Cache-Control", "no-store");
      r.headers.emplace_back("Content-Disposition",
                             std::string(name.ends_with(".html") ? "inline" : "attachment") +
                                 "; filename=\"run-" + std::to_string(run) + "-" + name + "\"");
    }
    if (request.method == "HEAD") r.body.clear();
    return r;
  }

  // State-changing routes.
  static const std::vector<std::string> kCommands = {"/api/start", "/api/stop", "/api/abort",
                                                     "/api/prompt"};
  if (std::find(kCommands.begin(), kCommands.end(), *path) == kCommands.end())
    return error(404, "not found");
  if (request.method != "POST") return only("POST");
  if (!options_.token.empty()) {
    const std::string auth = request.header("authorization");
    constexpr std::string_view kBearer = "Bearer ";
    if (!auth.starts_with(kBearer) || !same_secret(auth.substr(kBearer.size()), options_.token)) {
      auto r = error(401, "a valid token is required (Authorization: Bearer ...)");
      r.headers.emplace_back("WWW-Authenticate", "Bearer");
      return r;
    }
  }
  if (!same_secret(request.header("x-ypsrig-csrf"), station_.csrf()))
    return error(403, "missing or wrong X-Ypsrig-Csrf header (reload the page)");
  if (auto refused = refuse_origin(request)) return *refused;
  const std::string type = request.header("content-type");
  if (type.substr(0, type.find(';')) != "application/json")
    return error(415, "Content-Type must be application/json");
  if (request.body.size() > options_.max_body_bytes)
    return error(413, "body larger than " + std::to_string(options_.max_body_bytes) + " bytes");
  json body = json::object();
  if (!request.body.empty()) {
    body = json::parse(request.body, nullptr, false);
    if (body.is_discarded()) return error(400, "the body is not JSON");
  }
  CommandResult result;
  if (*path == "/api/start")
    result = station_.start(body);
  else if (*path == "/api/stop")
    result = station_.stop();
  else if (*path == "/api/abort")
    result = station_.abort(body);
  else
    result = station_.answer(body);
  return respond_json(result.status, result.body);
}

}  // namespace ypsrig::station
