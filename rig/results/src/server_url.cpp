#include "ypsrig/results/server_url.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cctype>

namespace ypsrig::results {

namespace {

constexpr std::string_view kExpected = "expected postgresql://USER@HOST:PORT/DB";
constexpr std::array<std::string_view, 5> kParams = {"sslmode", "connect_timeout",
                                                     "application_name", "host", "passfile"};
constexpr std::size_t kMaxUrl = 4096;  // far above any real address; bounds every message

Unexpected<Error> bad(const std::string& what) {
  return fail(Error{ErrorCode::kInvalidArgument,
                    fmt::format("bad server URL: {} ({})", what, kExpected), false,
                    "results server", "URL"});
}

int hex_digit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// %XX -> byte; false for a bad escape or an escaped NUL.
bool percent_decode(std::string_view in, std::string& out) {
  out.clear();
  for (std::size_t i = 0; i < in.size(); ++i) {
    if (in[i] != '%') {
      out += in[i];
      continue;
    }
    if (i + 2 >= in.size()) return false;
    const int hi = hex_digit(in[i + 1]), lo = hex_digit(in[i + 2]);
    if (hi < 0 || lo < 0) return false;
    out += static_cast<char>(hi * 16 + lo);
    i += 2;
  }
  return out.find('\0') == std::string::npos;
}

// Only text that cannot be (part of) a password is quoted in a message: a
// scheme token, a port's digits, a parameter keyword. A misplaced password
// (an unescaped '@', ':' or '/') may land in any other part.
bool only(std::string_view s, std::string_view extra, bool digits_only = false) {
  return !s.empty() && s.size() <= 16 && std::all_of(s.begin(), s.end(), [&](char c) {
    const auto u = static_cast<unsigned char>(c);
    return digits_only
               ? std::isdigit(u) != 0
               : std::islower(u) || std::isdigit(u) || extra.find(c) != std::string_view::npos;
  });
}

// Printable text of a non-secret field for messages, bounded.
std::string shown(std::string_view s) {
  std::string out;
  for (char c : s.substr(0, 64)) out += std::isprint(static_cast<unsigned char>(c)) ? c : '?';
  if (s.size() > 64) out += "...";
  return "'" + out + "'";
}

bool valid_host(const std::string& h) {
  if (h.size() >= 2 && h.front() == '[' && h.back() == ']')
    return std::all_of(h.begin() + 1, h.end() - 1, [](char c) {
      return std::isxdigit(static_cast<unsigned char>(c)) || c == ':' || c == '.';
    });
  return std::all_of(h.begin(), h.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '.' || c == '_';
  });
}

}  // namespace

std::string ServerUrl::redacted() const {
  std::string s = fmt::format("postgresql://{}@{}:{}/{}", user, host, port, dbname);
  if (auto h = params.find("host"); h != params.end()) s += "?host=" + h->second;
  return s;
}

std::string ServerUrl::outbox_key() const {
  auto h = params.find("host");
  return fmt::format("{}:{}/{}", h != params.end() ? h->second : host, port, dbname);
}

Result<ServerUrl> parse_server_url(std::string_view text) {
  if (text.size() > kMaxUrl)
    return bad(fmt::format("{} characters, at most {}", text.size(), kMaxUrl));
  std::string_view rest;
  for (std::string_view scheme : {"postgresql://", "postgres://"})
    if (text.substr(0, scheme.size()) == scheme) rest = text.substr(scheme.size());
  if (rest.data() == nullptr) {
    const auto colon = text.find("://");
    return bad(colon != std::string_view::npos && only(text.substr(0, colon), "+.-")
                   ? fmt::format("scheme {}", shown(text.substr(0, colon)))
                   : std::string("no postgresql:// scheme"));
  }
  for (char c : rest)
    if (static_cast<unsigned char>(c) < 0x21 || static_cast<unsigned char>(c) == 0x7f)
      return bad("a space or control character (percent-encode it)");

  ServerUrl u;
  const auto slash = rest.find('/');
  if (slash == std::string_view::npos) return bad("no /DB after the host");
  const std::string_view authority = rest.substr(0, slash);
  std::string_view path = rest.substr(slash + 1), query;
  if (const auto q = path.find('?'); q != std::string_view::npos) {
    query = path.substr(q + 1);
    path = path.substr(0, q);
  }

  // USER[:PASSWORD]@ — split at the last '@' so that a stray '@' in a password
  // never leaks into the host (and so into a message).
  const auto at = authority.rfind('@');
  if (at == std::string_view::npos) return bad("no USER@ before the host");
  const std::string_view userinfo = authority.substr(0, at), hostport = authority.substr(at + 1);
  const auto colon = userinfo.find(':');
  if (!percent_decode(userinfo.substr(0, colon), u.user)) return bad("a bad %-escape in USER");
  if (u.user.empty()) return bad("an empty USER");
  if (colon != std::string_view::npos && !percent_decode(userinfo.substr(colon + 1), u.password))
    return bad("a bad %-escape in the password");

  std::string_view host = hostport, port;
  const auto close = hostport.find(']');
  const auto port_colon = hostport.find(':', close == std::string_view::npos ? 0 : close);
  if (port_colon != std::string_view::npos) {
    host = hostport.substr(0, port_colon);
    port = hostport.substr(port_colon + 1);
  }
  if (!percent_decode(host, u.host) || !valid_host(u.host))
    return bad(
        "HOST is not a host name or address (a password with '@', ':' or '/' must be "
        "percent-encoded)");
  if (port_colon != std::string_view::npos) {
    if (!only(port, "", true) || port.size() > 5)
      return bad(port.empty() || !only(port, "", true)
                     ? std::string("PORT is not a number 1..65535")
                     : fmt::format("PORT {} is not a number 1..65535", shown(port)));
    u.port = std::stoi(std::string(port));
    if (u.port < 1 || u.port > 65535)
      return bad(fmt::format("PORT {} is not a number 1..65535", shown(port)));
  }
  if (!percent_decode(path, u.dbname)) return bad("a bad %-escape in DB");
  if (u.dbname.empty()) return bad("an empty DB");
  if (u.dbname.find('/') != std::string::npos) return bad("a '/' in DB");

  while (!query.empty()) {
    const auto amp = query.find('&');
    const std::string_view pair = query.substr(0, amp);
    query = amp == std::string_view::npos ? std::string_view{} : query.substr(amp + 1);
    const auto eq = pair.find('=');
    std::string key, value;
    if (eq == std::string_view::npos || !percent_decode(pair.substr(0, eq), key) ||
        !percent_decode(pair.substr(eq + 1), value))
      return bad("a parameter that is not KEY=VALUE");
    if (key == "password") return bad("a password parameter (use ~/.pgpass or PGPASSWORD)");
    if (std::find(kParams.begin(), kParams.end(), key) == kParams.end())
      return bad(
          fmt::format("unknown parameter {}(accepted: sslmode, connect_timeout, "
                      "application_name, host, passfile)",
                      only(key, "_") ? shown(key) + " " : std::string()));
    u.params[key] = value;
  }
  if (u.host.empty() && !u.params.count("host"))
    return bad("an empty HOST (a socket directory goes in ?host=/dir)");
  return u;
}

}  // namespace ypsrig::results
