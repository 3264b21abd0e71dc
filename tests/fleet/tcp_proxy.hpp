// A TCP proxy on 127.0.0.1 for the fleet tests: forwards every connection to
// a target port, and drop() cuts every open connection at once (both sides
// see the socket close), as a network failure would in the middle of a
// transaction. New connections are forwarded as before.
// Thread safety: drop() and port() from any thread; the destructor joins.
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

namespace ypsrig::testing {

class TcpProxy {
 public:
  explicit TcpProxy(int target_port) : target_(target_port) {
    listen_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a = loopback(0);
    socklen_t n = sizeof a;
    if (::bind(listen_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
        ::listen(listen_, 16) != 0 ||
        ::getsockname(listen_, reinterpret_cast<sockaddr*>(&a), &n) != 0)
      throw std::runtime_error("proxy: cannot listen on 127.0.0.1");
    port_ = ntohs(a.sin_port);
    accept_thread_ = std::thread([this] { accept_loop(); });
  }
  ~TcpProxy() {
    stop_ = true;
    ::shutdown(listen_, SHUT_RDWR);
    accept_thread_.join();
    drop();
    for (auto& t : pipes_) t.join();
    ::close(listen_);
  }
  TcpProxy(const TcpProxy&) = delete;
  TcpProxy& operator=(const TcpProxy&) = delete;

  int port() const { return port_; }
  int dropped() const { return dropped_; }

  void drop() {
    std::lock_guard<std::mutex> lock(mutex_);
    for (int fd : open_) ::shutdown(fd, SHUT_RDWR);
    dropped_ += static_cast<int>(open_.size()) / 2;
  }

 private:
  static sockaddr_in loopback(int port) {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    return a;
  }
  void accept_loop() {
    while (!stop_) {
      const int client = ::accept(listen_, nullptr, nullptr);
      if (client < 0) return;  // shut down
      const int server = ::socket(AF_INET, SOCK_STREAM, 0);
      sockaddr_in a = loopback(target_);
      if (::connect(server, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
        ::close(client);
        ::close(server);
        continue;
      }
      std::lock_guard<std::mutex> lock(mutex_);
      open_.push_back(client);
      open_.push_back(server);
      pipes_.emplace_back([this, client, server] { pipe(client, server); });
    }
  }
  // Both directions until either side closes; then both are closed.
  void pipe(int a, int b) {
    char buf[16384];
    pollfd fds[2] = {{a, POLLIN, 0}, {b, POLLIN, 0}};
    for (bool open = true; open && !stop_;) {
      if (::poll(fds, 2, 200) < 0) break;
      for (int k = 0; k < 2 && open; ++k) {
        if (!(fds[k].revents & (POLLIN | POLLHUP | POLLERR))) continue;
        const ssize_t n = ::read(fds[k].fd, buf, sizeof buf);
        if (n <= 0 || ::send(fds[1 - k].fd, buf, static_cast<std::size_t>(n), MSG_NOSIGNAL) != n)
          open = false;
      }
    }
    std::lock_guard<std::mutex> lock(mutex_);
    std::erase(open_, a);
    std::erase(open_, b);
    ::close(a);
    ::close(b);
  }

  int target_, port_ = 0, listen_ = -1;
  std::atomic<bool> stop_{false};
  std::atomic<int> dropped_{0};
  std::mutex mutex_;
  std::vector<int> open_;
  std::vector<std::thread> pipes_;
  std::thread accept_thread_;
};

}  // namespace ypsrig::testing
