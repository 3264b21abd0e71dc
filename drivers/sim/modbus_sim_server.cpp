#include "ypsrig/drivers/sim/modbus_sim_server.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <modbus/modbus.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <optional>
#include <vector>

namespace ypsrig::drivers::sim {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

namespace {

constexpr std::size_t kMbapHeader = 7;  // transaction id, protocol id, length, unit
constexpr int kMaxMbapLength = 254;     // unit + PDU of a 260-byte ADU
constexpr std::size_t kMaxAdu = 6 + kMaxMbapLength;
// Bytes a client may have queued before we stop reading from it (it waits
// for its replies; a few pipelined requests are fine).
constexpr std::size_t kMaxBuffered = 8 * kMaxAdu;
// The longest a poll() waits: bounds how late stop() is noticed.
constexpr milliseconds kPollSlice{50};
// Connections accepted per loop turn, so that a flood cannot starve clients.
constexpr int kAcceptsPerTurn = 64;

int be16(const std::vector<std::uint8_t>& b, std::size_t at) {
  return (b[at] << 8) | b[at + 1];
}

// The length of the complete frame at the front of `in`: 0 if incomplete,
// -1 if the header is malformed.
long frame_length(const std::vector<std::uint8_t>& in) {
  if (in.size() < 6) return 0;
  const int len = be16(in, 4);
  if (be16(in, 2) != 0 || len < 2 || len > kMaxMbapLength) return -1;
  return in.size() >= 6 + static_cast<std::size_t>(len) ? 6 + len : 0;
}

}  // namespace

struct ModbusSimServer::Client {
  int fd = -1;
  std::vector<std::uint8_t> in;   // received, not yet handled
  std::vector<std::uint8_t> out;  // reply bytes not yet sent
  Clock::time_point last_byte;    // idle timeout
  Clock::time_point frame_start;  // partial-frame timeout: when `in` last began a frame
  struct Pending {
    Clock::time_point due;
    std::vector<std::uint8_t> adu;
    bool drop_all = false;
  };
  std::optional<Pending> pending;  // a late reply
  bool drop_all_after_send = false;
};

ModbusSimServer::ModbusSimServer(modbus::RegisterMap map, ServedDevices& devices,
                                 ServerOptions options)
    : options_(std::move(options)),
      engine_(std::move(map), devices, options_.first_unit, options_.on_event) {}

ModbusSimServer::~ModbusSimServer() {
  stop();
}

ServerStats ModbusSimServer::stats() const {
  return {accepted_.load(), refused_.load(), timed_out_.load(), malformed_.load()};
}

Result<void> ModbusSimServer::start() {
  if (options_.max_clients < 1)
    return fail(ErrorCode::kInvalidArgument,
                "max_clients must be at least 1, not " + std::to_string(options_.max_clients));
  if (options_.rtu_device.empty()) {
    if (options_.host != "127.0.0.1" && options_.host != "localhost")
      return fail(ErrorCode::kInvalidArgument,
                  "the simulator serves 127.0.0.1 only, not '" + options_.host + "'");
    const auto io_error = [&](const char* what) {
      const std::string msg = std::string(what) + ": " + std::strerror(errno);
      if (listen_fd_ >= 0) ::close(listen_fd_);
      listen_fd_ = -1;
      return fail(Error{ErrorCode::kIo, msg, false, "sim server",
                        "127.0.0.1:" + std::to_string(options_.port)});
    };
    listen_fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (listen_fd_ < 0) return io_error("socket");
    const int yes = 1;
    ::setsockopt(listen_fd_, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(static_cast<std::uint16_t>(options_.port));
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::bind(listen_fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0)
      return io_error("cannot listen (bind)");
    if (::listen(listen_fd_, SOMAXCONN) != 0) return io_error("cannot listen");
    socklen_t len = sizeof addr;
    ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&addr), &len);
    port_ = ntohs(addr.sin_port);
  } else {
    modbus_t* ctx =
        modbus_new_rtu(options_.rtu_device.c_str(), options_.baud, options_.parity, 8, 1);
    if (!ctx) return fail(ErrorCode::kIo, std::string("modbus_new_rtu: ") + modbus_strerror(errno));
    ctx_ = ctx;
    modbus_set_slave(ctx, options_.first_unit);
    if (modbus_connect(ctx) != 0)
      return fail(Error{ErrorCode::kIo, std::string("cannot open: ") + modbus_strerror(errno),
                        false, "sim server", options_.rtu_device});
  }
  stop_ = false;
  thread_ = std::thread([this] { options_.rtu_device.empty() ? run_tcp() : run_rtu(); });
  return {};
}

void ModbusSimServer::stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  if (listen_fd_ >= 0) ::close(listen_fd_);
  listen_fd_ = -1;
  if (ctx_) {
    modbus_t* ctx = static_cast<modbus_t*>(ctx_);
    modbus_close(ctx);
    modbus_free(ctx);
    ctx_ = nullptr;
  }
}

bool ModbusSimServer::wait_until(Clock::time_point until) const {
  while (!stop_) {
    const auto now = Clock::now();
    if (now >= until) return true;
    std::this_thread::sleep_for(std::min<Clock::duration>(until - now, kPollSlice));
  }
  return false;
}

void ModbusSimServer::run_rtu() {
  modbus_t* ctx = static_cast<modbus_t*>(ctx_);
  pollfd p{modbus_get_socket(ctx), POLLIN, 0};
  std::uint8_t query[MODBUS_RTU_MAX_ADU_LENGTH];
  while (!stop_) {
    p.revents = 0;
    if (::poll(&p, 1, static_cast<int>(kPollSlice.count())) <= 0) continue;
    const int rc = modbus_receive(ctx, query);
    if (rc < 0) {  // a garbled frame on a serial line is not a disconnection
      modbus_flush(ctx);
      continue;
    }
    if (rc < 4) continue;  // a request for another unit (0), or no PDU
    const int unit = query[0];
    const auto received = Clock::now();
    // unit, PDU, CRC (2 bytes)
    const EngineReply r = engine_.handle(
        unit, std::span<const std::uint8_t>(query + 1, static_cast<std::size_t>(rc - 3)), received);
    if (unit == 0) continue;  // a broadcast is acted on, never answered
    if (!wait_until(received + r.delay)) break;
    std::vector<std::uint8_t> raw;
    raw.push_back(static_cast<std::uint8_t>(unit));
    raw.insert(raw.end(), r.pdu.begin(), r.pdu.end());
    modbus_send_raw_request(ctx, raw.data(), static_cast<int>(raw.size()));
  }
}

void ModbusSimServer::run_tcp() {
  std::vector<Client> clients;
  std::vector<pollfd> fds;
  Clock::time_point listen_paused_until{};
  const auto close_client = [](Client& c) {
    ::close(c.fd);
    c.fd = -1;
  };
  while (!stop_) {
    auto now = Clock::now();
    bool drop_all = false;
    // Answer what is due and what is complete; send what we can.
    for (Client& c : clients) {
      if (c.pending && now >= c.pending->due) {
        c.out.insert(c.out.end(), c.pending->adu.begin(), c.pending->adu.end());
        c.drop_all_after_send = c.drop_all_after_send || c.pending->drop_all;
        c.pending.reset();
      }
      while (!c.pending && c.out.empty()) {
        const long n = frame_length(c.in);
        if (n == 0) break;
        if (n < 0) {
          ++malformed_;
          close_client(c);
          break;
        }
        const auto len = static_cast<std::size_t>(n);
        const std::span<const std::uint8_t> pdu(c.in.data() + kMbapHeader, len - kMbapHeader);
        EngineReply r = engine_.handle(c.in[6], pdu, now);
        std::vector<std::uint8_t> adu(c.in.begin(), c.in.begin() + 7);  // tid, protocol, -, unit
        const std::size_t mbap_len = 1 + r.pdu.size();
        adu[4] = static_cast<std::uint8_t>(mbap_len >> 8);
        adu[5] = static_cast<std::uint8_t>(mbap_len & 0xFF);
        adu.insert(adu.end(), r.pdu.begin(), r.pdu.end());
        c.in.erase(c.in.begin(), c.in.begin() + n);
        c.frame_start = now;
        if (r.delay.count() > 0)
          c.pending = Client::Pending{now + r.delay, std::move(adu), r.drop_all};
        else {
          c.out = std::move(adu);
          c.drop_all_after_send = c.drop_all_after_send || r.drop_all;
        }
      }
      if (c.fd < 0 || c.out.empty()) continue;
      const ssize_t sent = ::send(c.fd, c.out.data(), c.out.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
      if (sent < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
        close_client(c);
        continue;
      }
      if (sent > 0) c.out.erase(c.out.begin(), c.out.begin() + sent);
      if (c.out.empty() && c.drop_all_after_send) drop_all = true;
    }
    // Timeouts: a frame begun and not finished, or silence.
    for (Client& c : clients) {
      if (c.fd < 0 || c.pending || !c.out.empty()) continue;
      const bool partial = !c.in.empty() && frame_length(c.in) == 0;
      const bool idle = options_.idle_timeout.count() > 0 && c.in.empty() &&
                        now - c.last_byte > options_.idle_timeout;
      if ((partial && now - c.frame_start > options_.partial_frame_timeout) || idle) {
        ++timed_out_;
        close_client(c);
      }
    }
    if (drop_all)
      for (Client& c : clients)
        if (c.fd >= 0) close_client(c);
    std::erase_if(clients, [](const Client& c) { return c.fd < 0; });

    // Wait for the next byte, the next due reply or the next timeout.
    auto wake = now + kPollSlice;
    for (const Client& c : clients) {
      if (c.pending) wake = std::min(wake, c.pending->due);
      if (!c.in.empty()) wake = std::min(wake, c.frame_start + options_.partial_frame_timeout);
    }
    fds.clear();
    const bool listening = now >= listen_paused_until;
    fds.push_back({listening ? listen_fd_ : -1, POLLIN, 0});
    for (const Client& c : clients) {
      short ev = c.in.size() < kMaxBuffered ? POLLIN : 0;
      if (!c.out.empty()) ev = static_cast<short>(ev | POLLOUT);
      fds.push_back({c.fd, ev, 0});
    }
    const auto wait = std::chrono::ceil<milliseconds>(std::max(wake - now, Clock::duration{}));
    if (::poll(fds.data(), fds.size(), static_cast<int>(wait.count())) < 0 && errno != EINTR) break;
    now = Clock::now();
    for (std::size_t i = 0; i < clients.size(); ++i) {
      Client& c = clients[i];
      if (!(fds[i + 1].revents & (POLLIN | POLLHUP | POLLERR))) continue;
      std::uint8_t buf[kMaxAdu];
      const ssize_t got = ::recv(c.fd, buf, std::min(sizeof buf, kMaxBuffered - c.in.size()), 0);
      if (got == 0 || (got < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) {
        close_client(c);
        continue;
      }
      if (got < 0) continue;
      if (c.in.empty()) c.frame_start = now;
      c.in.insert(c.in.end(), buf, buf + got);
      c.last_byte = now;
    }
    std::erase_if(clients, [](const Client& c) { return c.fd < 0; });
    if (!(fds[0].revents & POLLIN)) continue;
    for (int k = 0; k < kAcceptsPerTurn; ++k) {
      const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
      if (fd < 0) {
        // Out of descriptors: the pending connection stays queued; look again later.
        if (errno == EMFILE || errno == ENFILE) listen_paused_until = now + kPollSlice;
        break;
      }
      if (static_cast<int>(clients.size()) >= options_.max_clients) {
        ++refused_;
        ::close(fd);  // polite: the peer sees an orderly close
        continue;
      }
      ++accepted_;
      Client c;
      c.fd = fd;
      c.last_byte = c.frame_start = now;
      clients.push_back(std::move(c));
    }
  }
  for (Client& c : clients) close_client(c);
}

}  // namespace ypsrig::drivers::sim
