// The simulator server as a hostile peer would meet it: `ypsrig sim serve`
// as a separate process on loopback, reached with raw sockets (requests a
// real client never sends) and with ModbusLink. What is checked: malformed
// requests are refused with a drive's exception and change nothing; the
// client cap refuses politely and the server keeps serving; a slow, silent
// or delayed client holds up no other client; --listen is parsed strictly;
// a stop is prompt while a reply is being delayed. The request handler on
// its own (RegisterEngine, no sockets) is checked at the end.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/socket.h>

#include <arpa/inet.h>
#include <netinet/in.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "../support/kinematic_devices.hpp"
#include "sim_serve_process.hpp"
#include "ypsrig/drivers/sim/modbus_register_engine.hpp"
#include "ypsrig/rig/config/register_map_file.hpp"

namespace sim = ypsrig::drivers::sim;
using namespace std::chrono_literals;
using sim_serve::control_link;
using sim_serve::kRig;
using sim_serve::kSource;
namespace mb = ypsrig::drivers::modbus;
using sim_serve::Serve;
using Steady = std::chrono::steady_clock;

namespace {

// A reply on loopback takes well under a millisecond; this bound leaves room
// for a loaded 2-core CI machine (sanitizers, other tests) and is still far
// below the 300 ms to seconds a stalled server would take.
constexpr auto kNormalReply = 150ms;
// The target for a stop request: well under a second.
constexpr auto kPromptStop = 500ms;

using Bytes = std::vector<std::uint8_t>;

// A plain TCP connection to the server, for requests ModbusLink never sends.
class RawClient {
 public:
  explicit RawClient(int port) {
    fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
      ::close(fd_);
      fd_ = -1;
    }
  }
  ~RawClient() {
    if (fd_ >= 0) ::close(fd_);
  }
  RawClient(const RawClient&) = delete;
  RawClient& operator=(const RawClient&) = delete;
  bool ok() const { return fd_ >= 0; }

  bool send(const Bytes& b) {
    return ::send(fd_, b.data(), b.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(b.size());
  }
  // A whole MBAP frame, or empty after `timeout` or on EOF (see closed()).
  Bytes receive(std::chrono::milliseconds timeout) {
    Bytes got;
    const auto deadline = Steady::now() + timeout;
    while (Steady::now() < deadline) {
      if (got.size() >= 6 && got.size() >= 6u + static_cast<unsigned>((got[4] << 8) | got[5]))
        return got;
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 10) <= 0) continue;
      std::uint8_t buf[300];
      const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
      if (n <= 0) {
        closed_ = true;
        return {};
      }
      got.insert(got.end(), buf, buf + n);
    }
    return {};
  }
  // True when the server closed the connection within `timeout`.
  bool closed_within(std::chrono::milliseconds timeout) {
    (void)receive(timeout);
    return closed_;
  }

 private:
  int fd_ = -1;
  bool closed_ = false;
};

// An MBAP frame for unit 1 carrying `pdu`.
Bytes frame(const Bytes& pdu, std::uint16_t tid = 1) {
  const auto len = static_cast<std::uint16_t>(pdu.size() + 1);
  Bytes f(7 + pdu.size());
  f[0] = static_cast<std::uint8_t>(tid >> 8);
  f[1] = static_cast<std::uint8_t>(tid);
  f[4] = static_cast<std::uint8_t>(len >> 8);
  f[5] = static_cast<std::uint8_t>(len);
  f[6] = 1;  // unit
  std::copy(pdu.begin(), pdu.end(), f.begin() + 7);
  return f;
}

Bytes pdu_of(const Bytes& reply) {
  return reply.size() > 7 ? Bytes(reply.begin() + 7, reply.end()) : Bytes{};
}

mb::LinkConfig quick_link(int port) {
  mb::LinkConfig c = control_link(port);
  c.response_timeout = 1000ms;
  c.device = "probe";
  return c;
}

// The slowest of `n` single-register reads through `link`.
Steady::duration slowest_read(mb::ModbusLink& link, int n) {
  Steady::duration worst{};
  for (int k = 0; k < n; ++k) {
    const auto t0 = Steady::now();
    auto r = link.read_registers(mb::Table::kHoldingRegister, 1, 0, 1);
    EXPECT_TRUE(r) << r.error().describe();
    worst = std::max(worst, Steady::now() - t0);
  }
  return worst;
}

long ms(Steady::duration d) {
  return static_cast<long>(std::chrono::duration_cast<std::chrono::milliseconds>(d).count());
}

// ---------------------------------------------------------------- strict requests

TEST(SimServeStrict, Fc15QuantityBeyondItsDataIsRefusedAndLightsNothing) {
  Serve s("sim");
  ASSERT_GT(s.port, 0);
  RawClient c(s.port);
  ASSERT_TRUE(c.ok());
  // 1968 coils announced, one data byte sent.
  ASSERT_TRUE(c.send(frame({15, 0x00, 0x00, 0x07, 0xB0, 0x01, 0xFF})));
  EXPECT_EQ(pdu_of(c.receive(1000ms)), (Bytes{0x8F, 0x03})) << "illegal data value";
  mb::ModbusLink link(quick_link(s.port));
  auto coils = link.read_bits(mb::Table::kCoil, 1, 0, 8);
  ASSERT_TRUE(coils) << coils.error().describe();
  EXPECT_EQ(std::count(coils->begin(), coils->end(), true), 0) << "a rejected fc15 lit LEDs";
}

TEST(SimServeStrict, Fc16ShortOfItsDataArmsNoDelayAndWritesNothing) {
  Serve s("sim");
  ASSERT_GT(s.port, 0);
  RawClient c(s.port);
  ASSERT_TRUE(c.ok());
  // A valid write of 0xFFFF words first: a server that reads past the data
  // of the next request finds them there.
  Bytes fill = {16, 0x03, 0x20, 0x00, 0x7B, 0xF6};
  fill.insert(fill.end(), 0xF6, 0xFF);
  ASSERT_TRUE(c.send(frame(fill)));
  ASSERT_EQ(pdu_of(c.receive(1000ms)), (Bytes{16, 0x03, 0x20, 0x00, 0x7B}));
  // Two registers at the late-reply control announced, one word (3000 ms) sent.
  ASSERT_TRUE(c.send(frame({16, 0x23, 0x28, 0x00, 0x02, 0x02, 0x0B, 0xB8})));
  EXPECT_EQ(pdu_of(c.receive(1000ms)), (Bytes{0x90, 0x03}));
  mb::ModbusLink link(quick_link(s.port));
  EXPECT_LT(slowest_read(link, 3), kNormalReply) << "a rejected fc16 armed a late reply";
  // Quantity and byte count agree, but the frame ends early.
  ASSERT_TRUE(c.send(frame({16, 0x00, 0x64, 0x00, 0x03, 0x06, 0x12, 0x34})));
  EXPECT_EQ(pdu_of(c.receive(1000ms)), (Bytes{0x90, 0x03}));
  auto regs = link.read_registers(mb::Table::kHoldingRegister, 1, 100, 3);
  ASSERT_TRUE(regs) << regs.error().describe();
  EXPECT_EQ(*regs, (std::vector<std::uint16_t>{0, 0, 0})) << "a rejected fc16 wrote";
}

TEST(SimServeStrict, MalformedRequestsGetTheDrivesExceptions) {
  Serve s("sim");
  ASSERT_GT(s.port, 0);
  RawClient c(s.port);
  ASSERT_TRUE(c.ok());
  const struct {
    Bytes pdu, reply;
    const char* what;
  } cases[] = {
      {{43, 0x0E, 0x01, 0x00}, {0xAB, 0x01}, "an unsupported function"},
      {{3, 0x00, 0x00, 0x00, 0x7E}, {0x83, 0x03}, "fc03 reading 126 registers"},
      {{3, 0x00, 0x00, 0x00, 0x00}, {0x83, 0x03}, "fc03 reading 0 registers"},
      {{3, 0xFF, 0xFF, 0x00, 0x02}, {0x83, 0x02}, "fc03 past address 65535"},
      {{1, 0x00, 0x00, 0x07, 0xD1}, {0x81, 0x03}, "fc01 reading 2001 coils"},
      {{5, 0x00, 0x00, 0x12, 0x34}, {0x85, 0x03}, "fc05 with a value not 0x0000/0xFF00"},
      {{6, 0x00, 0x00}, {0x86, 0x03}, "fc06 cut short"},
      {{15, 0x00, 0x00, 0x00, 0x09, 0x01, 0xFF}, {0x8F, 0x03}, "fc15 9 coils in 1 byte"},
      {{16, 0xFF, 0xFF, 0x00, 0x02, 0x04, 0, 1, 0, 2}, {0x90, 0x02}, "fc16 past 65535"},
  };
  for (const auto& k : cases) {
    ASSERT_TRUE(c.send(frame(k.pdu)));
    EXPECT_EQ(pdu_of(c.receive(1000ms)), k.reply) << k.what;
  }
  // Still a working server for this client.
  ASSERT_TRUE(c.send(frame({3, 0x00, 0x00, 0x00, 0x01})));
  EXPECT_EQ(pdu_of(c.receive(1000ms)).size(), 4u);
}

// ---------------------------------------------------------------- many and slow clients

TEST(SimServeClients, MoreConnectionsThanFdSetsizeAreServedUpToTheCap) {
  constexpr int kCap = 1100;  // above FD_SETSIZE (1024): select() could not hold them
  rlimit lim{};
  ASSERT_EQ(getrlimit(RLIMIT_NOFILE, &lim), 0);
  if (lim.rlim_max != RLIM_INFINITY && lim.rlim_max < 2 * kCap + 100)
    GTEST_SKIP() << "the hard fd limit (" << lim.rlim_max << ") is too low for this test";
  const rlim_t old = lim.rlim_cur;
  lim.rlim_cur = std::max<rlim_t>(lim.rlim_cur, 2 * kCap + 100);
  ASSERT_EQ(setrlimit(RLIMIT_NOFILE, &lim), 0);  // inherited by the server
  {
    Serve s("sim", 0, {"--max-clients", std::to_string(kCap)});
    ASSERT_GT(s.port, 0);
    std::vector<std::unique_ptr<RawClient>> conns;
    for (int i = 0; i < kCap; ++i) {
      conns.push_back(std::make_unique<RawClient>(s.port));
      ASSERT_TRUE(conns.back()->ok()) << "connection " << i;
    }
    RawClient extra(s.port);  // one over the cap: accepted and closed
    EXPECT_TRUE(extra.closed_within(2000ms)) << "a connection over the cap was kept";
    for (int i : {0, kCap / 2, kCap - 1}) {
      ASSERT_TRUE(conns[static_cast<std::size_t>(i)]->send(frame({3, 0, 0, 0, 1})));
      EXPECT_EQ(pdu_of(conns[static_cast<std::size_t>(i)]->receive(2000ms)).size(), 4u)
          << "connection " << i;
    }
    conns.pop_back();  // a slot frees up: a new client is served again
    std::this_thread::sleep_for(100ms);
    // (Raw sockets only here: libmodbus' client select()s, and our fds are past 1024.)
    RawClient again(s.port);
    ASSERT_TRUE(again.send(frame({3, 0, 0, 0, 1})));
    EXPECT_EQ(pdu_of(again.receive(2000ms)).size(), 4u) << "a freed slot is not served";
  }
  lim.rlim_cur = old;
  setrlimit(RLIMIT_NOFILE, &lim);
}

TEST(SimServeClients, ASmallCapRefusesPolitelyAndKeepsServing) {
  Serve s("sim", 0, {"--max-clients", "2"});
  ASSERT_GT(s.port, 0);
  mb::ModbusLink a(quick_link(s.port)), b(quick_link(s.port));
  ASSERT_TRUE(a.connect());
  ASSERT_TRUE(b.connect());
  ASSERT_TRUE(a.read_registers(mb::Table::kHoldingRegister, 1, 0, 1));
  ASSERT_TRUE(b.read_registers(mb::Table::kHoldingRegister, 1, 0, 1));
  for (int i = 0; i < 5; ++i) {
    RawClient over(s.port);
    EXPECT_TRUE(over.closed_within(1000ms)) << "attempt " << i << " over the cap";
  }
  EXPECT_LT(slowest_read(a, 3), kNormalReply);
  EXPECT_LT(slowest_read(b, 3), kNormalReply);
}

TEST(SimServeClients, OneByteEvery300MsHoldsUpNobody) {
  Serve s("sim");
  ASSERT_GT(s.port, 0);
  RawClient slow(s.port);
  ASSERT_TRUE(slow.ok());
  std::atomic<bool> done{false};
  std::thread dribble([&] {
    const Bytes f = frame({3, 0, 0, 0, 1});
    for (std::size_t i = 0; i < f.size() && !done; ++i) {
      if (!slow.send({f[i]})) return;
      std::this_thread::sleep_for(300ms);
    }
  });
  mb::ModbusLink link(quick_link(s.port));
  const auto worst = slowest_read(link, 20);
  done = true;
  dribble.join();
  EXPECT_LT(worst, kNormalReply) << "slowest reply " << ms(worst) << " ms";
}

TEST(SimServeClients, HalfAFrameThenSilenceHoldsUpNobodyAndIsClosed) {
  Serve s("sim", 0, {"--partial-frame-timeout-ms", "300"});
  ASSERT_GT(s.port, 0);
  RawClient silent(s.port);
  ASSERT_TRUE(silent.ok());
  const Bytes f = frame({3, 0, 0, 0, 1});
  ASSERT_TRUE(silent.send(Bytes(f.begin(), f.begin() + 6)));
  const auto t0 = Steady::now();
  mb::ModbusLink link(quick_link(s.port));
  const auto worst = slowest_read(link, 10);
  EXPECT_LT(worst, kNormalReply) << "slowest reply " << ms(worst) << " ms";
  EXPECT_TRUE(silent.closed_within(2000ms)) << "the partial frame was kept";
  EXPECT_GE(Steady::now() - t0, 300ms) << "closed before its partial-frame timeout";
}

TEST(SimServeClients, ALateReplyToOneClientHoldsUpNoOther) {
  Serve s("sim");
  ASSERT_GT(s.port, 0);
  mb::ModbusLink control(quick_link(s.port));
  const std::uint16_t late[2] = {800, 1};  // the next request is answered 800 ms late
  ASSERT_TRUE(control.write_registers(1, sim::kFaultRegisterBase, late));
  RawClient delayed(s.port);
  ASSERT_TRUE(delayed.send(frame({3, 0, 0, 0, 1})));
  std::this_thread::sleep_for(20ms);  // its request is being delayed now
  mb::ModbusLink other(quick_link(s.port));
  const auto worst = slowest_read(other, 10);
  EXPECT_LT(worst, kNormalReply) << "slowest reply " << ms(worst) << " ms";
  EXPECT_EQ(pdu_of(delayed.receive(2000ms)).size(), 4u) << "the late reply came";
}

// ---------------------------------------------------------------- command line and stop

int run_status(const std::string& args) {
  const std::string cmd =
      std::string(YPSRIG_EXE) + " sim serve --rig " + kRig + " " + args + " > /dev/null 2>&1";
  const int st = std::system(cmd.c_str());
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

TEST(SimServeCli, ListenIsParsedStrictly) {
  for (const char* bad : {"127.0.0.1:1502junk", "127.0.0.1:+1502", "127.0.0.1: 1502",
                          "127.0.0.1:", "127.0.0.1:70000", "127.0.0.1:15.02", "localhost:1502"})
    EXPECT_EQ(run_status(std::string("--listen '") + bad + "'"), 2) << bad;
}

TEST(SimServeCli, StopIsPromptWhileAReplyIsDelayed) {
  for (int sig : {SIGINT, SIGTERM}) {
    Serve s("sim");
    ASSERT_GT(s.port, 0);
    mb::ModbusLink control(quick_link(s.port));
    const std::uint16_t late[2] = {30000, 1};
    ASSERT_TRUE(control.write_registers(1, sim::kFaultRegisterBase, late));
    RawClient delayed(s.port);
    ASSERT_TRUE(delayed.send(frame({3, 0, 0, 0, 1})));
    std::this_thread::sleep_for(100ms);
    const auto t0 = Steady::now();
    EXPECT_EQ(s.child->stop(sig), 0) << strsignal(sig);
    const auto took = Steady::now() - t0;
    std::printf("stop on %s while delaying a reply: %ld ms\n", strsignal(sig), ms(took));
    EXPECT_LT(took, kPromptStop) << strsignal(sig) << " took " << ms(took) << " ms";
  }
}

// ---------------------------------------------------------------- the handler alone

struct Engine {
  Engine()
      : devices(2, 8, 0ms),
        engine(ypsrig::rig::load_register_map_file(kSource + "/fixtures/stages/sim.yaml"), devices,
               1) {}
  sim::EngineReply handle(const Bytes& pdu) { return engine.handle(1, pdu, Steady::now()); }
  sim::KinematicDevices devices;
  sim::RegisterEngine engine;
};

TEST(RegisterEngine, ARejectedWriteChangesNothing) {
  Engine e;
  // fc16: 2 registers at 9000 announced with a 4-byte count, 2 bytes sent.
  EXPECT_EQ(e.handle({16, 0x23, 0x28, 0x00, 0x02, 0x04, 0x0B, 0xB8}).pdu, (Bytes{0x90, 0x03}));
  EXPECT_EQ(e.engine.faults().late_reply_count, 0);
  EXPECT_EQ(e.engine.word(1, mb::Table::kHoldingRegister, 9000), 0);
  // fc15: 16 coils in 2 bytes announced, 1 sent.
  EXPECT_EQ(e.handle({15, 0x00, 0x00, 0x00, 0x10, 0x02, 0xFF}).pdu, (Bytes{0x8F, 0x03}));
  for (int i = 0; i < 8; ++i) EXPECT_FALSE(e.devices.led(i)) << "LED " << i;
}

TEST(RegisterEngine, AValidWriteAtTheFaultRegistersArmsALateReply) {
  Engine e;
  EXPECT_EQ(e.handle({16, 0x23, 0x28, 0x00, 0x02, 0x04, 0x02, 0x58, 0x00, 0x01}).pdu,
            (Bytes{16, 0x23, 0x28, 0x00, 0x02}));
  const auto r = e.handle({3, 0, 0, 0, 1});
  EXPECT_EQ(r.delay, 600ms);
  EXPECT_EQ(r.pdu, (Bytes{3, 2, 0, 0}));
  EXPECT_EQ(e.handle({3, 0, 0, 0, 1}).delay, 0ms) << "one late reply only";
}

TEST(RegisterEngine, CoilWritesSwitchTheLeds) {
  Engine e;
  EXPECT_EQ(e.handle({15, 0x00, 0x00, 0x00, 0x08, 0x01, 0x05}).pdu,
            (Bytes{15, 0x00, 0x00, 0x00, 0x08}));
  EXPECT_TRUE(e.devices.led(0));
  EXPECT_FALSE(e.devices.led(1));
  EXPECT_TRUE(e.devices.led(2));
  EXPECT_EQ(e.handle({1, 0x00, 0x00, 0x00, 0x08}).pdu, (Bytes{1, 1, 0x05}));
  EXPECT_EQ(e.handle({5, 0x00, 0x00, 0x00, 0x00}).pdu, (Bytes{5, 0x00, 0x00, 0x00, 0x00}));
  EXPECT_FALSE(e.devices.led(0));
}

}  // namespace
