// RegisterEngine — the Modbus simulator's request handler, without sockets:
// request PDU bytes + state in, reply PDU bytes + state out. ModbusSimServer
// (TCP and RTU) frames requests and sends what this returns; the fuzzer
// (tests/fuzz/fuzz_modbus_server.cpp) calls it directly.
//
// How it emulates a map: the status bits named busy, in_position, alarm,
// ready, homed, enabled and the position / alarm-code fields are refreshed
// from the simulated axes before every reply; after a write, the trigger of a
// command (the last write or pulse of its step list: a field reaching a value,
// or a bit set) starts that command on the axis, reading $target/$speed/...
// back from the fields the map's step list writes them to. The device acts
// before the reply acknowledges the write, as a drive does.
//
// Addressing: every unit id is answered. With AxisAddressing::kStride every
// unit shows all axes; with kUnitPerAxis unit `first_unit + i` is axis i and
// other units show no axis. Coils 0..led_count-1 are the LEDs on every unit.
// Every address 0..65535 of the four tables exists (a register image per
// unit), so any map can be served.
//
// Strictness (as a drive): a request is checked completely before anything
// takes effect; a rejected request changes nothing (no register, no LED, no
// fault register, no command) and is answered with the exception a drive
// gives:
//   01 illegal function  — a function code other than 1, 2, 3, 4, 5, 6, 15, 16
//   02 illegal address   — address + quantity past 65536
//   03 illegal value     — a PDU length that does not fit the function, a
//                          quantity out of the spec's range (bits 1..2000 read,
//                          1..1968 write; registers 1..125 read, 1..123 write),
//                          a byte count that does not match the quantity, fc05
//                          with a value other than 0x0000 / 0xFF00
//
// Simulator-only registers (never present on real hardware; addresses chosen
// clear of every shipped map):
//   holding 9000  late reply: delay in ms for the next N requests (N at 9001)
//   holding 9002  exception code for the next N requests (N at 9003)
//   holding 9004  write 1: drop every client connection after this reply
//   holding 9005  alarm: axis + 1 (0 = off); code at 9007; after 9006 ms of the
//                next move (0: at once)
//   holding 9008  stall: axis + 1 (0 = off): the next move stops short, busy forever
//   holding 9009  write 1: clear every pending fault (latched alarms stay)
//   input 9100+   truth: per axis i, f32 true carriage position at 9100 + 2 i
//                 (mm or deg, high word first)
//   input 9200+   truth: the sensor body's true pose in the world, 7 f32 (high
//                 word first): x, y, z (mm), qw, qx, qy, qz — when served from
//                 a SimWorld
// Requests to addresses >= 9000 are exempt from injected faults. A late reply
// is computed when the request arrives (the drive acted) and sent `delay`
// later (the reply is late on the wire).
//
// Thread safety: every member is thread-safe (one internal mutex).
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <span>
#include <vector>

#include "ypsrig/drivers/modbus/register_map.hpp"
#include "ypsrig/drivers/sim/served_devices.hpp"

namespace ypsrig::drivers::sim {

inline constexpr int kFaultRegisterBase = 9000;  // holding 9000..9009
inline constexpr int kFaultRegisterCount = 10;
inline constexpr int kTruthRegisterBase = 9100;      // input, f32 per axis
inline constexpr int kBodyTruthRegisterBase = 9200;  // input, 7 f32

// A command the server received, for timing the rig's reactions from the
// hardware's side (`ypsrig sim serve --events FILE`, tests/signals).
struct ServerEvent {
  enum class Kind { kMove, kHome, kStop, kLeds };
  Kind kind = Kind::kLeds;
  // When the request was received (steady_clock = CLOCK_MONOTONIC on Linux,
  // comparable between processes of one machine).
  std::chrono::steady_clock::time_point at;
  int axis = -1;    // kMove, kHome, kStop: the axis the command is for
  int leds_on = 0;  // kLeds: LEDs lit after this coil write
};
const char* to_string(ServerEvent::Kind kind);

struct FaultPlan {
  int late_reply_ms = 0, late_reply_count = 0;
  int exception_code = 0, exception_count = 0;
  bool drop_connections = false;
  int alarm_axis = -1, alarm_after_ms = 0, alarm_code = 0;
  int stall_axis = -1;
};

// The answer to one request.
struct EngineReply {
  // Function code + data; an exception is {function | 0x80, code}.
  std::vector<std::uint8_t> pdu;
  std::chrono::milliseconds delay{0};  // send this much later (late-reply fault)
  bool drop_all = false;               // close every client connection after sending
};

class RegisterEngine final {
 public:
  // `on_event` is called for every move/home/stop command and every coil
  // write, with the engine locked, before the reply exists: keep it short.
  RegisterEngine(modbus::RegisterMap map, ServedDevices& devices, int first_unit,
                 std::function<void(const ServerEvent&)> on_event = {});
  ~RegisterEngine();
  RegisterEngine(const RegisterEngine&) = delete;
  RegisterEngine& operator=(const RegisterEngine&) = delete;

  // Handles one request PDU (function code first) addressed to `unit`
  // (0..255), received at `received`. Always returns a reply PDU (the caller
  // decides whether a broadcast is answered).
  EngineReply handle(int unit, std::span<const std::uint8_t> pdu,
                     std::chrono::steady_clock::time_point received);

  // Arms faults (ServerOptions / `sim serve --faults`); alarm and stall are
  // forwarded to the devices at once.
  void inject(const FaultPlan& faults);
  FaultPlan faults() const;

  // The unit's register image as last served (0 for an address never
  // written or refreshed), for tests and the fuzzer's invariants.
  std::uint16_t word(int unit, modbus::Table table, int address) const;
  std::uint64_t requests() const;  // requests answered (exceptions included)

  struct Image;  // one unit's four tables (opaque)

 private:
  struct Trigger;
  Image& image_for(int unit);
  void refresh(Image& img, int unit);
  void apply_write(Image& img, std::span<const std::uint8_t> pdu);
  void react(Image& img, int unit, int fc, int addr, int count,
             std::chrono::steady_clock::time_point received);
  void apply_fault_registers(Image& img);
  std::vector<int> axes_of(int unit) const;

  modbus::RegisterMap map_;
  ServedDevices& devices_;
  int first_unit_;
  std::function<void(const ServerEvent&)> on_event_;
  std::vector<Trigger> triggers_;
  int target_field_ = -1, speed_field_ = -1;
  mutable std::mutex mutex_;
  std::vector<std::unique_ptr<Image>> images_;  // by unit id (0..255), created on demand
  FaultPlan faults_;
  std::uint64_t requests_ = 0;
};

}  // namespace ypsrig::drivers::sim
