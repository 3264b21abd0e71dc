#include "ypsrig/drivers/modbus/modbus_link.hpp"

#include <fmt/format.h>
#include <modbus/modbus.h>

#include <algorithm>
#include <cerrno>
#include <thread>
#include <utility>

namespace ypsrig::drivers::modbus {

namespace {

modbus_t* as_ctx(void* p) {
  return static_cast<modbus_t*>(p);
}

void set_timeout(modbus_t* ctx, std::chrono::milliseconds t,
                 int (*setter)(modbus_t*, uint32_t, uint32_t)) {
  const auto us = std::chrono::duration_cast<std::chrono::microseconds>(t).count();
  setter(ctx, static_cast<uint32_t>(us / 1000000), static_cast<uint32_t>(us % 1000000));
}

enum class Kind { kTimeout, kDesync, kException, kBusy, kDisconnect };

Kind classify(int err) {
  switch (err) {
    case ETIMEDOUT:
      return Kind::kTimeout;
    case EMBBADDATA:
    case EMBBADCRC:
    case EMBBADSLAVE:
    case EMBUNKEXC:
    case EMBMDATA:
      return Kind::kDesync;
    case EMBXSBUSY:
    case EMBXACK:
      return Kind::kBusy;
    case EMBXILFUN:
    case EMBXILADD:
    case EMBXILVAL:
    case EMBXSFAIL:
    case EMBXMEMPAR:
    case EMBXGPATH:
    case EMBXGTAR:
      return Kind::kException;
    default:
      return Kind::kDisconnect;  // ECONNRESET, EPIPE, EBADF, ECONNREFUSED, ...
  }
}

}  // namespace

const char* to_string(Table table) {
  switch (table) {
    case Table::kCoil:
      return "coil";
    case Table::kDiscreteInput:
      return "discrete input";
    case Table::kInputRegister:
      return "input register";
    case Table::kHoldingRegister:
      return "holding register";
  }
  return "?";
}

std::string LinkConfig::validate() const {
  if (const auto* tcp = std::get_if<TcpEndpoint>(&endpoint)) {
    if (tcp->host.empty()) return "a TCP host";
    if (tcp->port < 1 || tcp->port > 65535) return "a TCP port from 1 to 65535";
  } else {
    const auto& rtu = std::get<RtuEndpoint>(endpoint);
    if (rtu.device.empty()) return "a serial device path";
    if (rtu.baud <= 0) return "a positive baud rate";
    if (rtu.parity != 'N' && rtu.parity != 'E' && rtu.parity != 'O') return "parity N, E or O";
    if (rtu.data_bits < 5 || rtu.data_bits > 8) return "5 to 8 data bits";
    if (rtu.stop_bits < 1 || rtu.stop_bits > 2) return "1 or 2 stop bits";
  }
  if (response_timeout.count() <= 0) return "a positive response timeout";
  if (byte_timeout.count() < 0) return "a byte timeout >= 0";
  if (reconnect.attempts < 1) return "at least one connect attempt";
  if (retries < 0 || retries > 10) return "retries from 0 to 10";
  if (limits.max_read_registers < 1 || limits.max_read_registers > MODBUS_MAX_READ_REGISTERS)
    return "max_read_registers from 1 to 125";
  if (limits.max_write_registers < 1 || limits.max_write_registers > MODBUS_MAX_WRITE_REGISTERS)
    return "max_write_registers from 1 to 123";
  if (limits.max_read_bits < 1 || limits.max_read_bits > MODBUS_MAX_READ_BITS)
    return "max_read_bits from 1 to 2000";
  if (limits.max_write_bits < 1 || limits.max_write_bits > MODBUS_MAX_WRITE_BITS)
    return "max_write_bits from 1 to 1968";
  return {};
}

std::string LinkConfig::endpoint_text() const {
  if (const auto* tcp = std::get_if<TcpEndpoint>(&endpoint))
    return fmt::format("tcp {}:{}", tcp->host, tcp->port);
  const auto& rtu = std::get<RtuEndpoint>(endpoint);
  return fmt::format("rtu {} {} {}{}{}", rtu.device, rtu.baud, rtu.data_bits, rtu.parity,
                     rtu.stop_bits);
}

struct ModbusLink::Request {
  int function = 0;  // Modbus function code, for messages
  int unit = 0;
  int address = 0;
  int count = 0;
  std::uint16_t* regs_out = nullptr;
  std::uint8_t* bits_out = nullptr;
  const std::uint16_t* regs_in = nullptr;
  const std::uint8_t* bits_in = nullptr;

  std::string where() const {
    return fmt::format("unit {} fc{:02d} address {} (0x{:04X}) count {}", unit, function, address,
                       address, count);
  }
};

ModbusLink::ModbusLink(LinkConfig config) : config_(std::move(config)) {}

ModbusLink::~ModbusLink() {
  close();
}

bool ModbusLink::is_connected() const {
  std::lock_guard lock(mutex_);
  return connected_;
}

LinkStats ModbusLink::stats() const {
  std::lock_guard lock(mutex_);
  return stats_;
}

void ModbusLink::close() {
  std::lock_guard lock(mutex_);
  close_locked();
  if (ctx_) {
    modbus_free(as_ctx(ctx_));
    ctx_ = nullptr;
  }
}

std::vector<std::string> ModbusLink::take_recovered() {
  std::lock_guard lock(mutex_);
  return std::exchange(recovered_, {});
}

// After a timeout or a mismatched reply the stream may still carry a stale
// reply, and libmodbus 3.1.6 cannot skip one (it takes the next frame as the
// answer). TCP: drop the connection; the next request opens a fresh one, so
// nothing stale can reach it. RTU: no connection to drop; let the late reply
// land (up to one response timeout, capped) and flush it.
void ModbusLink::resync_locked() {
  ++stats_.resyncs;
  if (std::holds_alternative<TcpEndpoint>(config_.endpoint)) {
    close_locked();
    resync_reconnect_ = true;
    return;
  }
  modbus_t* ctx = as_ctx(ctx_);
  constexpr auto kRtuSilenceCap = std::chrono::milliseconds(200);
  std::this_thread::sleep_for(std::min(config_.response_timeout, kRtuSilenceCap));
  modbus_flush(ctx);
  ++stats_.flushes;
}

void ModbusLink::close_locked() {
  if (ctx_ && connected_) modbus_close(as_ctx(ctx_));
  connected_ = false;
}

Result<void> ModbusLink::connect() {
  std::lock_guard lock(mutex_);
  return connect_locked();
}

Result<void> ModbusLink::connect_locked() {
  if (const std::string bad = config_.validate(); !bad.empty())
    return fail(Error{ErrorCode::kInvalidArgument, "invalid link configuration: expected " + bad,
                      false, config_.device, config_.endpoint_text()});
  close_locked();
  if (!ctx_) {
    modbus_t* ctx = nullptr;
    if (const auto* tcp = std::get_if<TcpEndpoint>(&config_.endpoint)) {
      ctx = modbus_new_tcp(tcp->host.c_str(), tcp->port);
    } else {
      const auto& rtu = std::get<RtuEndpoint>(config_.endpoint);
      ctx = modbus_new_rtu(rtu.device.c_str(), rtu.baud, rtu.parity, rtu.data_bits, rtu.stop_bits);
    }
    if (!ctx)
      return fail(Error{ErrorCode::kInvalidArgument,
                        std::string("libmodbus refused the endpoint: ") + modbus_strerror(errno),
                        false, config_.device, config_.endpoint_text()});
    // Never MODBUS_ERROR_RECOVERY_LINK: it retries forever (HARDWARE.md, 2).
    modbus_set_error_recovery(ctx, MODBUS_ERROR_RECOVERY_NONE);
    set_timeout(ctx, config_.response_timeout, modbus_set_response_timeout);
    set_timeout(ctx, config_.byte_timeout, modbus_set_byte_timeout);
    ctx_ = ctx;
  }
  auto backoff = config_.reconnect.first_backoff;
  std::string last;
  for (int attempt = 1; attempt <= config_.reconnect.attempts; ++attempt) {
    if (modbus_connect(as_ctx(ctx_)) == 0) {
      connected_ = true;
      return {};
    }
    last = modbus_strerror(errno);
    if (attempt < config_.reconnect.attempts) {
      std::this_thread::sleep_for(backoff);
      backoff = std::min(backoff * 2, config_.reconnect.max_backoff);
    }
  }
  return fail(Error{ErrorCode::kDisconnected,
                    fmt::format("cannot connect to {} after {} attempt(s): {}",
                                config_.endpoint_text(), config_.reconnect.attempts, last),
                    true, config_.device, config_.endpoint_text()});
}

Result<void> ModbusLink::transact(const Request& req, int (*call)(void*, const Request&)) {
  std::lock_guard lock(mutex_);
  bool reconnected = false;
  int attempt = 1;    // sends of this request
  std::string fault;  // what the last failed attempt ran into
  for (;;) {
    if (!connected_) {
      const bool was_open = ctx_ != nullptr;
      if (auto r = connect_locked(); !r) {
        Error e = r.error();
        e.where = req.where() + " on " + config_.endpoint_text();
        return fail(e);
      }
      // A resynchronisation's re-open is not a lost connection.
      if (was_open && !std::exchange(resync_reconnect_, false)) ++stats_.reconnects;
    }
    modbus_t* ctx = as_ctx(ctx_);
    if (config_.limits.inter_frame_delay.count() > 0) {
      const auto ready = last_end_ + config_.limits.inter_frame_delay;
      if (std::chrono::steady_clock::now() < ready) std::this_thread::sleep_until(ready);
    }
    modbus_set_slave(ctx, req.unit);
    ++stats_.requests;
    errno = 0;
    const int rc = call(ctx_, req);
    const int err = errno;  // only meaningful because rc == -1 (HARDWARE.md, 3)
    last_end_ = std::chrono::steady_clock::now();
    if (rc != -1) {
      if (attempt > 1) {
        ++stats_.recovered;
        recovered_.push_back(
            fmt::format("{} ({}): {}; resynchronised, answered on attempt {} of {}", config_.device,
                        req.where(), fault, attempt, config_.retries + 1));
      }
      return {};
    }

    const std::string lib = modbus_strerror(err);
    const auto error = [&](ErrorCode code, const std::string& what, bool retryable) {
      return fail(Error{code, what + ": " + lib, retryable, config_.device,
                        req.where() + " on " + config_.endpoint_text()});
    };
    const Kind kind = classify(err);
    switch (kind) {
      case Kind::kTimeout:
      case Kind::kDesync: {
        const bool timeout = kind == Kind::kTimeout;
        ++(timeout ? stats_.timeouts : stats_.desyncs);
        fault = timeout ? fmt::format("no reply within {} ms", config_.response_timeout.count())
                        : std::string("reply does not match the request");
        resync_locked();
        if (attempt <= config_.retries) {
          ++attempt;
          ++stats_.retries;
          continue;
        }
        return error(timeout ? ErrorCode::kTimeout : ErrorCode::kProtocol,
                     fmt::format("{} ({} attempt(s))", fault, attempt), true);
      }
      case Kind::kBusy:
        ++stats_.exceptions;
        return error(ErrorCode::kDevice, "exception reply (device busy)", true);
      case Kind::kException:
        ++stats_.exceptions;
        return error(ErrorCode::kDevice, "exception reply", false);
      case Kind::kDisconnect:
        close_locked();
        if (!reconnected) {
          reconnected = true;
          continue;  // bounded: one recovery per request, itself bounded by the policy
        }
        return error(ErrorCode::kDisconnected, "connection lost", true);
    }
  }
}

Result<std::vector<std::uint16_t>> ModbusLink::read_registers(Table table, int unit, int address,
                                                              int count) {
  if (table != Table::kHoldingRegister && table != Table::kInputRegister)
    return fail(ErrorCode::kInvalidArgument, "read_registers needs a register table");
  if (count < 1 || address < 0 || address + count > 65536)
    return fail(Error{ErrorCode::kInvalidArgument, "register range outside 0..65535", false,
                      config_.device, fmt::format("address {} count {}", address, count)});
  std::vector<std::uint16_t> out(static_cast<std::size_t>(count));
  const int step = config_.limits.max_read_registers;
  for (int off = 0; off < count; off += step) {
    Request req;
    req.function = table == Table::kHoldingRegister ? 3 : 4;
    req.unit = unit;
    req.address = address + off;
    req.count = std::min(step, count - off);
    req.regs_out = out.data() + off;
    auto r = transact(req, [](void* c, const Request& q) {
      const int n = q.function == 3
                        ? modbus_read_registers(as_ctx(c), q.address, q.count, q.regs_out)
                        : modbus_read_input_registers(as_ctx(c), q.address, q.count, q.regs_out);
      return n == q.count || n == -1 ? n : (errno = EMBBADDATA, -1);
    });
    if (!r) return fail(r.error());
  }
  return out;
}

Result<std::vector<bool>> ModbusLink::read_bits(Table table, int unit, int address, int count) {
  if (!is_bit_table(table))
    return fail(ErrorCode::kInvalidArgument, "read_bits needs the coil or discrete-input table");
  if (count < 1 || address < 0 || address + count > 65536)
    return fail(Error{ErrorCode::kInvalidArgument, "bit range outside 0..65535", false,
                      config_.device, fmt::format("address {} count {}", address, count)});
  std::vector<std::uint8_t> raw(static_cast<std::size_t>(count));
  const int step = config_.limits.max_read_bits;
  for (int off = 0; off < count; off += step) {
    Request req;
    req.function = table == Table::kCoil ? 1 : 2;
    req.unit = unit;
    req.address = address + off;
    req.count = std::min(step, count - off);
    req.bits_out = raw.data() + off;
    auto r = transact(req, [](void* c, const Request& q) {
      const int n = q.function == 1
                        ? modbus_read_bits(as_ctx(c), q.address, q.count, q.bits_out)
                        : modbus_read_input_bits(as_ctx(c), q.address, q.count, q.bits_out);
      return n == q.count || n == -1 ? n : (errno = EMBBADDATA, -1);
    });
    if (!r) return fail(r.error());
  }
  return std::vector<bool>(raw.begin(), raw.end());
}

Result<void> ModbusLink::write_registers(int unit, int address,
                                         std::span<const std::uint16_t> words) {
  const int count = static_cast<int>(words.size());
  if (count < 1 || address < 0 || address + count > 65536)
    return fail(Error{ErrorCode::kInvalidArgument, "register range outside 0..65535", false,
                      config_.device, fmt::format("address {} count {}", address, count)});
  const int step = config_.limits.max_write_registers;
  for (int off = 0; off < count; off += step) {
    Request req;
    req.unit = unit;
    req.address = address + off;
    req.count = std::min(step, count - off);
    req.function = count == 1 ? 6 : 16;
    req.regs_in = words.data() + off;
    auto r = transact(req, [](void* c, const Request& q) {
      if (q.function == 6) return modbus_write_register(as_ctx(c), q.address, q.regs_in[0]);
      return modbus_write_registers(as_ctx(c), q.address, q.count, q.regs_in);
    });
    if (!r) return r;
  }
  return {};
}

Result<void> ModbusLink::write_bits(int unit, int address, const std::vector<bool>& bits) {
  const int count = static_cast<int>(bits.size());
  if (count < 1 || address < 0 || address + count > 65536)
    return fail(Error{ErrorCode::kInvalidArgument, "bit range outside 0..65535", false,
                      config_.device, fmt::format("address {} count {}", address, count)});
  std::vector<std::uint8_t> raw(bits.begin(), bits.end());
  const int step = config_.limits.max_write_bits;
  for (int off = 0; off < count; off += step) {
    Request req;
    req.unit = unit;
    req.address = address + off;
    req.count = std::min(step, count - off);
    req.function = count == 1 ? 5 : 15;
    req.bits_in = raw.data() + off;
    auto r = transact(req, [](void* c, const Request& q) {
      if (q.function == 5) return modbus_write_bit(as_ctx(c), q.address, q.bits_in[0]);
      return modbus_write_bits(as_ctx(c), q.address, q.count, q.bits_in);
    });
    if (!r) return r;
  }
  return {};
}

}  // namespace ypsrig::drivers::modbus
