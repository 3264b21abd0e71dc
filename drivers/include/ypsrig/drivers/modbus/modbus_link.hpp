// ModbusLink — the one client-side owner of a libmodbus context (TCP or RTU).
//
// What it adds over libmodbus 3.1.6 (HARDWARE.md, "pitfalls"):
//   - a timeout, or a reply that does not match the request (transaction id,
//     unit or function: EMBBADDATA, a late reply read as the answer to the
//     next request), resynchronises the link and re-sends the request, up to
//     `retries` times: over TCP the connection is re-opened (a stale reply
//     dies with the old connection, so it can never be taken for the answer
//     to a later request); over RTU the line is left to fall silent and
//     flushed. A request answered after a retry is a recovered fault, kept
//     for the run's log (take_recovered()); only a fault that persists
//     through every retry is returned;
//   - a dropped connection is re-opened by a bounded reconnect (close,
//     connect, back-off doubling up to a cap, give up after N attempts);
//     MODBUS_ERROR_RECOVERY_LINK (which retries forever) is never used;
//   - requests longer than the device's limits are split; an inter-frame delay
//     is kept between requests;
//   - every failure is a typed ypsrig::Error naming the device, the unit id,
//     the function code, the address, the count and libmodbus's message.
//
// Addresses are 0-based protocol addresses (as libmodbus, unlike mbpoll -r).
//
// Lifecycle: construct (no I/O) → connect() → requests → close()/destructor.
// A request on a closed link connects first (bounded by the reconnect policy).
// Time: every request is bounded by (retries + 1) × (response timeout +
// reconnect attempts × back-off), and a long read or write by that per split
// request.
// Thread safety: calls are serialised by an internal mutex, so a link may be
// shared; libmodbus contexts are not thread-safe, so there is exactly one per
// link — give each thread that needs parallelism its own link.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <variant>
#include <vector>

#include "ypsrig/foundation/result.hpp"

namespace ypsrig::drivers::modbus {

// The four Modbus data tables.
enum class Table { kCoil, kDiscreteInput, kInputRegister, kHoldingRegister };
const char* to_string(Table table);
inline bool is_bit_table(Table t) {
  return t == Table::kCoil || t == Table::kDiscreteInput;
}
inline bool is_writable(Table t) {
  return t == Table::kCoil || t == Table::kHoldingRegister;
}

struct TcpEndpoint {
  std::string host = "127.0.0.1";
  int port = 502;
};

struct RtuEndpoint {
  std::string device;  // e.g. /dev/ttyUSB0 or a pty
  int baud = 19200;
  char parity = 'E';  // 'N', 'E' or 'O'
  int data_bits = 8;
  int stop_bits = 1;
};

struct ReconnectPolicy {
  int attempts = 3;                             // connect attempts per recovery, >= 1
  std::chrono::milliseconds first_backoff{50};  // pause after the first failed attempt
  std::chrono::milliseconds max_backoff{1000};  // the back-off doubles up to this
};

struct LinkLimits {
  int max_read_registers = 125;                    // per request (fc03/fc04)
  int max_write_registers = 123;                   // per request (fc16)
  int max_read_bits = 2000;                        // per request (fc01/fc02)
  int max_write_bits = 1968;                       // per request (fc15)
  std::chrono::microseconds inter_frame_delay{0};  // minimum idle time between requests
};

struct LinkConfig {
  std::variant<TcpEndpoint, RtuEndpoint> endpoint;
  std::chrono::milliseconds response_timeout{500};
  std::chrono::milliseconds byte_timeout{500};  // between bytes of one reply; 0 = disabled
  ReconnectPolicy reconnect;
  // Re-sends of one request after a timeout or a mismatched reply (0..10).
  // Modbus reads and writes are idempotent, so a re-sent write is safe.
  int retries = 2;
  LinkLimits limits;
  std::string device = "modbus";  // names the device in errors, e.g. "stage"

  // Returns an empty string when valid, else what is wrong.
  std::string validate() const;
  std::string endpoint_text() const;  // "tcp 127.0.0.1:1502" / "rtu /dev/pts/3 19200 8E1"
};

struct LinkStats {
  std::uint64_t requests = 0;    // Modbus transactions attempted
  std::uint64_t timeouts = 0;    // replies that did not come in time
  std::uint64_t desyncs = 0;     // replies that did not match the request (flushed)
  std::uint64_t exceptions = 0;  // exception replies
  std::uint64_t reconnects = 0;  // successful re-connections after a drop
  std::uint64_t flushes = 0;
  std::uint64_t resyncs = 0;    // resynchronisations after a timeout or desync
  std::uint64_t retries = 0;    // requests re-sent after a resynchronisation
  std::uint64_t recovered = 0;  // requests answered after at least one retry
};

class ModbusLink final {
 public:
  explicit ModbusLink(LinkConfig config);
  ~ModbusLink();
  ModbusLink(const ModbusLink&) = delete;
  ModbusLink& operator=(const ModbusLink&) = delete;

  // Opens the connection (bounded by the reconnect policy). Errors:
  // kInvalidArgument (bad config), kDisconnected (could not connect).
  Result<void> connect();
  void close();
  bool is_connected() const;

  // Reads `count` registers of the holding or input table. Errors: kTimeout
  // (retryable; no reply through every retry), kProtocol (desync persisted), kDevice (exception
  // reply; retryable for "busy"), kDisconnected (reconnect exhausted), kInvalidArgument.
  Result<std::vector<std::uint16_t>> read_registers(Table table, int unit, int address, int count);
  // Reads `count` coils or discrete inputs.
  Result<std::vector<bool>> read_bits(Table table, int unit, int address, int count);
  // fc06 for one word, fc16 (split at the limit) for more.
  Result<void> write_registers(int unit, int address, std::span<const std::uint16_t> words);
  // fc05 for one coil, fc15 (split at the limit) for more.
  Result<void> write_bits(int unit, int address, const std::vector<bool>& bits);

  LinkStats stats() const;
  const LinkConfig& config() const { return config_; }
  // The faults recovered from since the last call, one line each (what
  // failed, where, on which attempt it was answered), oldest first; for the
  // run's log.
  std::vector<std::string> take_recovered();

 private:
  struct Request;
  Result<void> transact(const Request& req, int (*call)(void* ctx, const Request& req));
  Result<void> connect_locked();
  void close_locked();
  void resync_locked();

  LinkConfig config_;
  mutable std::mutex mutex_;
  void* ctx_ = nullptr;  // modbus_t*, kept opaque so libmodbus stays private to drivers
  bool connected_ = false;
  bool resync_reconnect_ = false;  // the next connect re-opens after a resync
  std::chrono::steady_clock::time_point last_end_{};
  LinkStats stats_;
  std::vector<std::string> recovered_;
};

}  // namespace ypsrig::drivers::modbus
