// ModbusSimServer — a Modbus server (TCP on 127.0.0.1, or RTU on a serial
// device / pty) in front of a simulated stage and LED bank, speaking any
// register map (RegisterMap). For protocol-level tests and manual trials
// (`ypsrig sim serve`); never used by a real driver. What a request does and
// what it is answered is RegisterEngine's (modbus_register_engine.hpp: map
// emulation, strict request checks, the simulator-only fault and truth
// registers); this class frames requests and moves bytes.
//
// TCP: one service thread runs a poll() loop over the listener and every
// client, with non-blocking sockets and a buffer per client, so no client can
// hold up another:
//   - at most `max_clients` connections (default 64); a connection beyond the
//     cap is accepted and closed at once, and serving goes on;
//   - a partial frame (MBAP header + PDU) not completed within
//     `partial_frame_timeout` (default 1 s) closes that client; so does no
//     byte at all for `idle_timeout` (default 60 s; 0 = never);
//   - a malformed MBAP header (protocol id not 0, length outside 2..254)
//     closes that client, as libmodbus does;
//   - requests of one client are answered in order; a late-reply fault delays
//     only the client it hits (its next requests wait in its buffer).
// RTU: libmodbus frames the requests (CRC, unit filter) on the service
// thread; a broadcast (unit 0) is acted on and not answered.
//
// Threads: start() spawns the service thread; inject() and the accessors are
// thread-safe. stop() (or the destructor) joins within ~50 ms, even while a
// late reply is pending.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <thread>

#include "ypsrig/drivers/modbus/register_map.hpp"
#include "ypsrig/drivers/sim/modbus_register_engine.hpp"
#include "ypsrig/drivers/sim/served_devices.hpp"
#include "ypsrig/foundation/result.hpp"

namespace ypsrig::drivers::sim {

struct ServerOptions {
  std::string host = "127.0.0.1";  // TCP: loopback only
  int port = 0;                    // 0: pick a free port (see port())
  std::string rtu_device;          // non-empty: serve RTU on this device instead of TCP
  int baud = 19200;
  char parity = 'N';
  int first_unit = 1;  // unit of axis 0 (kUnitPerAxis); the RTU server's own id
  // TCP limits (see above). max_clients >= 1.
  int max_clients = 64;
  std::chrono::milliseconds partial_frame_timeout{1000};
  std::chrono::milliseconds idle_timeout{60000};  // 0: never
  // Called for every move/home/stop command and every coil write, on the
  // service thread with the register image locked, before the reply is sent:
  // keep it short (no Modbus calls, no waiting). Empty: no events.
  std::function<void(const ServerEvent&)> on_event;
};

// What the TCP loop has seen, for tests and `sim serve`'s summary.
struct ServerStats {
  std::uint64_t accepted = 0;   // connections served
  std::uint64_t refused = 0;    // connections closed at once (max_clients reached)
  std::uint64_t timed_out = 0;  // clients closed by the partial-frame or idle timeout
  std::uint64_t malformed = 0;  // clients closed for a malformed frame
};

class ModbusSimServer final {
 public:
  ModbusSimServer(modbus::RegisterMap map, ServedDevices& devices, ServerOptions options);
  ~ModbusSimServer();
  ModbusSimServer(const ModbusSimServer&) = delete;
  ModbusSimServer& operator=(const ModbusSimServer&) = delete;

  // Binds and starts the service thread. Errors: kIo (bind/open failed),
  // kInvalidArgument (a non-loopback host, max_clients < 1).
  Result<void> start();
  void stop();
  int port() const { return port_; }  // the bound TCP port (after start)
  void inject(const FaultPlan& faults) { engine_.inject(faults); }
  std::uint64_t requests_served() const { return engine_.requests(); }
  ServerStats stats() const;
  RegisterEngine& engine() { return engine_; }

 private:
  struct Client;
  void run_tcp();
  void run_rtu();
  // Sleeps until `until` in short slices; false when stopped meanwhile.
  bool wait_until(std::chrono::steady_clock::time_point until) const;

  ServerOptions options_;
  RegisterEngine engine_;
  int port_ = 0;
  int listen_fd_ = -1;
  void* ctx_ = nullptr;  // RTU: modbus_t*
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> accepted_{0}, refused_{0}, timed_out_{0}, malformed_{0};
};

}  // namespace ypsrig::drivers::sim
