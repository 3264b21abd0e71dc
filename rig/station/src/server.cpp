// The only translation unit with Boost.Beast in it (slow to compile: keep it
// that way). One io_context, run by one thread: sessions, the viewer list
// and the push timer are touched from that thread only; the station's
// change hook reaches it through net::post.
#include "ypsrig/station/server.hpp"

#include <algorithm>
#include <deque>
#include <mutex>
#include <optional>
#include <vector>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

namespace ypsrig::station {

namespace {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using Steady = std::chrono::steady_clock;

HttpRequest to_api(const http::request<http::string_body>& req) {
  HttpRequest r;
  r.method = std::string(req.method_string());
  r.target = std::string(req.target());
  for (const auto& field : req) {
    std::string name(field.name_string());
    std::transform(name.begin(), name.end(), name.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    r.headers[name] = std::string(field.value());
  }
  r.body = req.body();
  return r;
}

http::response<http::string_body> to_beast(const HttpResponse& res, unsigned version,
                                           bool keep_alive) {
  http::response<http::string_body> out{static_cast<http::status>(res.status), version};
  out.set(http::field::server, "ypsrig-station");
  for (const auto& [name, value] : res.headers) out.set(name, value);
  out.body() = res.body;
  out.keep_alive(keep_alive);
  out.prepare_payload();
  return out;
}

// The refusal of a request the parser gave up on, or nullopt when the
// connection just went away (or timed out: nothing is sent to a slow client).
std::optional<HttpResponse> parse_refusal(beast::error_code ec, const ServerLimits& limits) {
  if (ec == http::error::body_limit)
    return Api::error(413, "body larger than " + std::to_string(limits.max_body_bytes) + " bytes");
  if (ec == http::error::header_limit)
    return Api::error(431,
                      "headers larger than " + std::to_string(limits.max_header_bytes) + " bytes");
  if (ec == http::error::end_of_stream || ec == beast::error::timeout ||
      ec == net::error::operation_aborted || ec == net::error::connection_reset ||
      ec == net::error::eof)
    return std::nullopt;
  return Api::error(400, "malformed HTTP request (" + ec.message() + ")");
}

void configure(http::request_parser<http::string_body>& parser, const ServerLimits& limits) {
  parser.header_limit(static_cast<std::uint32_t>(limits.max_header_bytes));
  parser.body_limit(limits.max_body_bytes);
}

}  // namespace

HttpResponse answer_raw_request(const Api& api, std::string_view bytes,
                                const ServerLimits& limits) {
  http::request_parser<http::string_body> parser;
  configure(parser, limits);
  parser.eager(true);
  beast::error_code ec;
  std::size_t used = 0;
  while (!ec && used < bytes.size() && !parser.is_done()) {
    const std::size_t n = parser.put(net::buffer(bytes.data() + used, bytes.size() - used), ec);
    if (n == 0 && !ec) break;
    used += n;
  }
  if (!ec && !parser.is_done()) parser.put_eof(ec);
  if (ec || !parser.is_done())
    return parse_refusal(ec ? ec : http::error::partial_message, limits)
        .value_or(Api::error(400, "incomplete HTTP request"));
  const auto& req = parser.get();
  const HttpRequest request = to_api(req);
  if (websocket::is_upgrade(req))
    return api.refuse_upgrade(request).value_or(Api::error(101, "upgrade accepted"));
  return api.handle(request);
}

struct Server::Impl {
  // Lets the station's worker thread post to the io_context only while it
  // exists.
  struct Mailbox {
    std::mutex mutex;
    Impl* impl = nullptr;
  };
  class Viewer;
  class HttpSession;

  Impl(Station& s, const ServerLimits& l) : station(s), limits(l) {}
  ~Impl() {
    {
      std::lock_guard lock(mailbox->mutex);
      mailbox->impl = nullptr;
    }
    station.set_change_hook(nullptr);
    acceptor.reset();
    push_timer.reset();
    ioc.reset();  // destroys every session still open
  }

  void accept();
  void schedule_push();
  void push_now();
  std::shared_ptr<const std::string> state_message() const;

  Station& station;
  const ServerLimits limits;
  std::optional<Api> api;
  std::optional<net::io_context> ioc{std::in_place, 1};
  std::optional<tcp::acceptor> acceptor;
  std::optional<net::steady_timer> push_timer;
  std::shared_ptr<Mailbox> mailbox = std::make_shared<Mailbox>();
  bool push_armed = false;
  Steady::time_point last_push{};
  std::size_t connections = 0;
  std::vector<std::weak_ptr<Viewer>> viewers;
};

// A WebSocket viewer of /api/events: gets the state on connect and after
// changes; what it sends is read and dropped (a message over the limit
// closes it). At most one message in flight and one waiting (the newest).
class Server::Impl::Viewer : public std::enable_shared_from_this<Viewer> {
 public:
  Viewer(Impl& impl, beast::tcp_stream&& stream)
      : impl_(impl), ws_(std::move(stream)), write_timer_(*impl.ioc) {
    ++impl_.connections;
  }
  ~Viewer() { --impl_.connections; }

  void start(http::request<http::string_body> req) {
    beast::get_lowest_layer(ws_).expires_never();  // the websocket's own timeouts from here
    websocket::stream_base::timeout t{};
    t.handshake_timeout = impl_.limits.request_timeout;
    t.idle_timeout = impl_.limits.idle_timeout;
    t.keep_alive_pings = true;
    ws_.set_option(t);
    ws_.read_message_max(impl_.limits.max_ws_message_bytes);
    ws_.async_accept(req, [self = shared_from_this()](beast::error_code ec) {
      if (ec) return;
      self->impl_.viewers.push_back(self);
      self->send(self->impl_.state_message());
      self->read();
    });
  }

  void send(std::shared_ptr<const std::string> message) {
    if (writing_) {
      waiting_ = std::move(message);  // an older waiting one is superseded
      return;
    }
    writing_ = std::move(message);
    write_timer_.expires_after(impl_.limits.write_timeout);
    write_timer_.async_wait([weak = weak_from_this()](beast::error_code ec) {
      if (auto self = weak.lock(); self && !ec) beast::get_lowest_layer(self->ws_).close();
    });
    ws_.text(true);
    ws_.async_write(net::buffer(*writing_),
                    [self = shared_from_this()](beast::error_code ec, std::size_t) {
                      self->write_timer_.cancel();
                      self->writing_.reset();
                      if (ec) return;
                      if (self->waiting_) self->send(std::exchange(self->waiting_, nullptr));
                    });
  }

 private:
  void read() {
    ws_.async_read(buffer_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) return;  // closed, too big, timed out: the viewer goes
      self->buffer_.clear();
      self->read();
    });
  }

  Impl& impl_;
  websocket::stream<beast::tcp_stream> ws_;
  net::steady_timer write_timer_;
  beast::flat_buffer buffer_;
  std::shared_ptr<const std::string> writing_, waiting_;
};

// One HTTP connection: requests one after the other (keep-alive), each within
// the request timeout, at the allowed rate; a WebSocket upgrade hands the
// connection to a Viewer.
class Server::Impl::HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(Impl& impl, tcp::socket&& socket)
      : impl_(impl), stream_(std::move(socket)), tokens_(impl.limits.request_burst) {
    ++impl_.connections;
  }
  ~HttpSession() { --impl_.connections; }

  void read() {
    parser_.emplace();
    configure(*parser_, impl_.limits);
    // The first request of a connection may take request_timeout; between
    // keep-alive requests the connection may idle for idle_timeout.
    stream_.expires_after(first_ ? impl_.limits.request_timeout : impl_.limits.idle_timeout);
    first_ = false;
    http::async_read_header(
        stream_, buffer_, *parser_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
          if (ec) return self->refuse_parse(ec);
          self->stream_.expires_after(self->impl_.limits.request_timeout);
          http::async_read(self->stream_, self->buffer_, *self->parser_,
                           [self](beast::error_code ec2, std::size_t) { self->on_request(ec2); });
        });
  }

 private:
  void refuse_parse(beast::error_code ec) {
    if (auto refusal = parse_refusal(ec, impl_.limits)) return write(*refusal, 11, false);
    close();
  }

  // Token bucket: `request_burst` at once, then `requests_per_second`.
  bool within_rate() {
    const auto now = Steady::now();
    if (last_ != Steady::time_point{})
      tokens_ = std::min(impl_.limits.request_burst,
                         tokens_ + std::chrono::duration<double>(now - last_).count() *
                                       impl_.limits.requests_per_second);
    last_ = now;
    if (tokens_ < 1) return false;
    tokens_ -= 1;
    return true;
  }

  void on_request(beast::error_code ec) {
    if (ec) return refuse_parse(ec);
    auto req = parser_->release();
    if (!within_rate())
      return write(Api::error(429, "too many requests on this connection"), req.version(), false);
    const HttpRequest request = to_api(req);
    if (websocket::is_upgrade(req)) {
      if (auto refusal = impl_.api->refuse_upgrade(request))
        return write(*refusal, req.version(), false);
      std::make_shared<Viewer>(impl_, std::move(stream_))->start(std::move(req));
      return;
    }
    write(impl_.api->handle(request), req.version(), req.keep_alive());
  }

  void write(const HttpResponse& res, unsigned version, bool keep_alive) {
    response_ = to_beast(res, version, keep_alive);
    stream_.expires_after(impl_.limits.write_timeout);
    http::async_write(stream_, response_,
                      [self = shared_from_this(), keep_alive](beast::error_code ec, std::size_t) {
                        if (ec || !keep_alive) return self->close();
                        self->read();
                      });
  }

  void close() {
    beast::error_code ignored;
    stream_.socket().shutdown(tcp::socket::shutdown_both, ignored);
    stream_.close();
  }

  Impl& impl_;
  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
  http::response<http::string_body> response_;
  double tokens_;
  Steady::time_point last_{};
  bool first_ = true;
};

void Server::Impl::accept() {
  acceptor->async_accept([this](beast::error_code ec, tcp::socket socket) {
    if (ec == net::error::operation_aborted) return;  // closed: stop()
    if (!ec) {
      if (connections >= limits.max_connections) {
        // Over the limit: a short refusal, written without waiting for a
        // client that may not read.
        const auto res = to_beast(Api::error(503, "too many connections"), 11, false);
        std::ostringstream text;
        text << res;
        beast::error_code ignored;
        socket.non_blocking(true, ignored);
        socket.write_some(net::buffer(text.str()), ignored);
        socket.close(ignored);
      } else {
        std::make_shared<HttpSession>(*this, std::move(socket))->read();
      }
    }
    accept();
  });
}

std::shared_ptr<const std::string> Server::Impl::state_message() const {
  nlohmann::json doc = station.state();
  nlohmann::json message = {{"type", "state"}, {"seq", doc["seq"]}, {"state", std::move(doc)}};
  return std::make_shared<const std::string>(
      message.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
}

void Server::Impl::schedule_push() {
  if (push_armed) return;
  push_armed = true;
  const auto due = last_push + limits.push_interval;
  push_timer->expires_at(std::max(due, Steady::now()));
  push_timer->async_wait([this](beast::error_code ec) {
    if (!ec) push_now();
  });
}

void Server::Impl::push_now() {
  push_armed = false;
  last_push = Steady::now();
  std::erase_if(viewers, [](const std::weak_ptr<Viewer>& v) { return v.expired(); });
  if (viewers.empty()) return;
  const auto message = state_message();
  for (const auto& weak : viewers)
    if (auto v = weak.lock()) v->send(message);
}

Result<std::unique_ptr<Server>> Server::open(Station& station, const ServerOptions& options) {
  beast::error_code ec;
  const auto address = net::ip::make_address(options.address, ec);
  if (ec)
    return fail(ErrorCode::kInvalidArgument, "listen address '" + options.address +
                                                 "' is not an IP address (" + ec.message() + ")");
  if (!address.is_loopback() && options.token.empty())
    return fail(ErrorCode::kInvalidArgument,
                "listening on " + options.address +
                    " (not a loopback address) needs a token (--token-file): every "
                    "state-changing request must carry it");
  auto impl = std::make_unique<Impl>(station, options.limits);
  impl->acceptor.emplace(*impl->ioc);
  impl->push_timer.emplace(*impl->ioc);
  const tcp::endpoint endpoint{address, options.port};
  auto& acc = *impl->acceptor;
  if (acc.open(endpoint.protocol(), ec); !ec)
    if (acc.set_option(net::socket_base::reuse_address(true), ec); !ec)
      if (acc.bind(endpoint, ec); !ec) acc.listen(net::socket_base::max_listen_connections, ec);
  if (ec)
    return fail(ErrorCode::kIo, "cannot listen on " + options.address + ":" +
                                    std::to_string(options.port) + " (" + ec.message() + ")");
  const auto port = acc.local_endpoint().port();
  ApiOptions api;
  api.token = options.token;
  api.max_body_bytes = options.limits.max_body_bytes;
  if (address.is_loopback()) {
    // A page from another site that rebinds its name to 127.0.0.1 sends its
    // own name as Host: only the station's names are answered.
    const std::string p = ":" + std::to_string(port);
    const std::string host = address.is_v6() ? "[" + options.address + "]" : options.address;
    api.allowed_hosts = {host + p, "localhost" + p};
  }
  impl->api.emplace(station, api);
  impl->mailbox->impl = impl.get();
  station.set_change_hook([mailbox = impl->mailbox] {
    std::lock_guard lock(mailbox->mutex);
    if (Impl* i = mailbox->impl) net::post(*i->ioc, [i] { i->schedule_push(); });
  });
  return std::unique_ptr<Server>(new Server(std::move(impl)));
}

Server::Server(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Server::~Server() = default;

unsigned short Server::port() const {
  return impl_->acceptor->local_endpoint().port();
}

void Server::run() {
  impl_->accept();
  impl_->ioc->run();
}

void Server::stop() {
  impl_->ioc->stop();
}

}  // namespace ypsrig::station
