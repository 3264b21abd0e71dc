// Test clients of a station served on loopback: raw HTTP over a POSIX socket
// (so a test can send exactly the bytes it wants, hostile ones included) and
// a WebSocket viewer (Boost.Beast, on a thread of its own collecting the
// state messages).
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

namespace ypsrig::station::testing {

// How long a test waits for something that takes milliseconds on an idle
// machine (CI runs the suite under sanitizers on two shared cores).
inline constexpr std::chrono::seconds kPatience{10};

struct Reply {
  int status = 0;                              // 0: the connection closed without a response
  std::map<std::string, std::string> headers;  // names lower-case
  std::string body;
  nlohmann::json json() const { return nlohmann::json::parse(body, nullptr, false); }
};

// A connected TCP socket to 127.0.0.1:port (fd < 0 on failure).
class Connection {
 public:
  explicit Connection(unsigned short port) {
    fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(port);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
      ::close(fd_);
      fd_ = -1;
    }
    timeval tv{static_cast<time_t>(kPatience.count()), 0};
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  }
  ~Connection() {
    if (fd_ >= 0) ::close(fd_);
  }
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  bool send(const std::string& bytes) {
    return fd_ >= 0 && ::send(fd_, bytes.data(), bytes.size(), MSG_NOSIGNAL) ==
                           static_cast<ssize_t>(bytes.size());
  }
  // Everything until the server closes (or the receive timeout).
  std::string read_all() {
    std::string out;
    char buf[65536];
    for (;;) {
      const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
      if (n <= 0) break;
      out.append(buf, static_cast<std::size_t>(n));
    }
    return out;
  }
  // What one recv() gets (a whole small response on loopback).
  std::string read_some() {
    char buf[65536];
    const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
    return n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : "";
  }
  // True when the server closed the connection (recv sees EOF or a reset).
  bool closed_by_server() {
    char c;
    const ssize_t n = ::recv(fd_, &c, 1, 0);
    return n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK);
  }

 private:
  int fd_ = -1;
};

// The first response in `raw` (status line, headers, body by Content-Length).
inline Reply parse_reply(const std::string& raw) {
  Reply r;
  const auto end = raw.find("\r\n\r\n");
  if (raw.rfind("HTTP/1.", 0) != 0 || end == std::string::npos) return r;
  r.status = std::stoi(raw.substr(9, 3));
  std::size_t line = raw.find("\r\n") + 2;
  while (line < end) {
    const auto eol = raw.find("\r\n", line);
    const auto colon = raw.find(':', line);
    std::string name = raw.substr(line, colon - line);
    std::transform(name.begin(), name.end(), name.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    std::string value = raw.substr(colon + 1, eol - colon - 1);
    value.erase(0, value.find_first_not_of(' '));
    r.headers[name] = value;
    line = eol + 2;
  }
  std::size_t length = raw.size() - end - 4;
  if (r.headers.count("content-length")) length = std::stoul(r.headers["content-length"]);
  r.body = raw.substr(end + 4, length);
  return r;
}

// Sends `request` on a new connection, returns the reply.
inline Reply send_request(unsigned short port, const std::string& request) {
  Connection c(port);
  if (!c.send(request)) return {};
  return parse_reply(c.read_all());
}

}  // namespace ypsrig::station::testing
