// ModbusSimServer — a real libmodbus server (TCP on 127.0.0.1, or RTU on a
// serial device / pty) in front of a simulated stage and LED bank, speaking
// any register map (RegisterMap). For protocol-level tests and manual trials
// (`ypsrig sim serve`); never used by a real driver.
//
// How it emulates a map: the status bits named busy, in_position, alarm,
// ready, homed, enabled and the position / alarm-code fields are refreshed
// from the simulated axes before every reply; after a write, the trigger of a
// command (the last write or pulse of its step list: a field reaching a value,
// or a bit set) starts that command on the axis, reading $target/$speed/...
// back from the fields the map's step list writes them to.
//
// Addressing: a TCP server answers every unit id. With AxisAddressing::kStride
// every unit shows all axes; with kUnitPerAxis unit `first_unit + i` is axis i
// and other units show no axis. Coils 0..led_count-1 are the LEDs on every
// unit.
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
// Requests to addresses >= 9000 are exempt from injected faults.
//
// Threads: start() spawns one service thread (select() over the listener and
// every client, so several clients are served at once); the register image is
// guarded by a mutex. inject() and the accessors are thread-safe. stop() (or
// the destructor) joins within ~100 ms.
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "ypsrig/drivers/modbus/register_map.hpp"
#include "ypsrig/drivers/sim/sim_world.hpp"
#include "ypsrig/solver/result.hpp"

namespace ypsrig::drivers::sim {

// What the server needs from the simulated stage and LEDs. Positions in mm
// or degrees as the map's fields, speeds per second.
class ServedDevices {
 public:
  virtual ~ServedDevices() = default;
  struct AxisState {
    double position = 0;       // as the encoder reports it
    double true_position = 0;  // simulator truth
    bool moving = false;
    bool in_position = true;
    bool alarm = false;
    int alarm_code = 0;
    bool homed = false;
    bool enabled = true;
  };
  virtual int axis_count() const = 0;
  virtual int led_count() const = 0;
  virtual AxisState axis(int i) = 0;
  virtual void move(int i, double target, double speed) = 0;
  virtual void home(int i) = 0;
  virtual void stop(int i) = 0;
  virtual void reset_alarm(int i) = 0;
  virtual void enable(int i) = 0;
  virtual void set_led(int i, bool on) = 0;
  virtual bool led(int i) = 0;
  // Faults the server forwards to the simulated drive.
  virtual void arm_alarm(int i, std::chrono::milliseconds after, int code) = 0;
  virtual void arm_stall(int i) = 0;
  virtual void clear_faults() = 0;  // armed faults and stalls go; latched alarms stay
  // Called before a read is answered: commands given since the last read take
  // effect together (per-axis triggers of one move start one coordinated move).
  virtual void commit() = 0;
  // Simulator truth: the sensor body's pose in the world, [x, y, z] mm and
  // quaternion [w, x, y, z]; nullopt when the devices have no sensor.
  virtual std::optional<std::array<double, 7>> true_body_pose() = 0;
};

// A self-contained simulated drive set: constant-speed axes in real time with
// a minimum busy time (so the busy edge is always visible to a poller), LED
// states, alarm and stall faults. Thread-safe.
class KinematicDevices final : public ServedDevices {
 public:
  KinematicDevices(int axes, int leds,
                   std::chrono::milliseconds min_busy = std::chrono::milliseconds(100));
  int axis_count() const override { return static_cast<int>(axes_.size()); }
  int led_count() const override { return static_cast<int>(leds_.size()); }
  AxisState axis(int i) override;
  void move(int i, double target, double speed) override;
  void home(int i) override;
  void stop(int i) override;
  void reset_alarm(int i) override;
  void enable(int i) override;
  void set_led(int i, bool on) override;
  bool led(int i) override;
  void arm_alarm(int i, std::chrono::milliseconds after, int code) override;
  void arm_stall(int i) override;
  void clear_faults() override;
  void commit() override {}
  std::optional<std::array<double, 7>> true_body_pose() override { return std::nullopt; }

 private:
  using Clock = std::chrono::steady_clock;
  struct Axis {
    double start = 0, target = 0, speed = 1, stall_at = 0;
    Clock::time_point t0{}, busy_until{};
    bool moving = false, alarm = false, homed = false, enabled = true, stalled = false;
    int alarm_code = 0;
    std::optional<std::chrono::milliseconds> alarm_after;
    int armed_code = 0;
    bool stall_armed = false;
    double pos = 0;
  };
  void advance(Axis& a, Clock::time_point now);
  std::mutex mutex_;
  std::chrono::milliseconds min_busy_;
  std::vector<Axis> axes_;
  std::vector<bool> leds_;
};

// The simulated world's stage and LEDs (SimWorld) as served devices: axis i
// is the world's stage axis `axes[i]`; revolute positions in degrees (the
// maps' unit). Per-axis move triggers are gathered and started as one world
// move at the next read (commit()); speeds come from the world's dynamics.
// Thread-safe (the world is; the adapter's own state has a mutex).
class SimWorldDevices final : public ServedDevices {
 public:
  explicit SimWorldDevices(SimWorld& world);
  int axis_count() const override { return static_cast<int>(axes_.size()); }
  int led_count() const override;
  AxisState axis(int i) override;
  void move(int i, double target, double speed) override;
  void home(int i) override;
  void stop(int i) override;
  void reset_alarm(int i) override;
  void enable(int i) override;
  void set_led(int i, bool on) override;
  bool led(int i) override;
  void arm_alarm(int i, std::chrono::milliseconds after, int code) override;
  void arm_stall(int i) override;
  void clear_faults() override;
  void commit() override;
  std::optional<std::array<double, 7>> true_body_pose() override;

 private:
  SimWorld& world_;
  std::vector<AxisKind> axes_;
  std::mutex mutex_;
  StagePose target_;
  std::vector<bool> pending_;  // per axis: a move given, not yet started
  bool home_pending_ = false;
  std::vector<bool> stall_armed_;
  struct ArmedAlarm {
    std::chrono::steady_clock::time_point at;
    std::uint32_t code;
  };
  std::vector<std::optional<std::chrono::milliseconds>> alarm_after_;
  std::vector<std::uint32_t> alarm_code_;
  std::vector<std::optional<ArmedAlarm>> alarm_due_;
  std::vector<std::chrono::steady_clock::time_point> busy_until_;
};

// The simulator server's world clock: real time, optionally faster
// (speedup 5 = five simulated seconds per real second), so the world moves
// while nobody waits on it. sleep_for sleeps d / speedup of real time.
class ScaledRealClock final : public Clock {
 public:
  explicit ScaledRealClock(double speedup = 1.0);
  Nanoseconds now() const override;
  void sleep_for(Nanoseconds d) override;

 private:
  double speedup_;
  std::chrono::steady_clock::time_point epoch_;
};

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

struct ServerOptions {
  std::string host = "127.0.0.1";  // TCP: loopback only
  int port = 0;                    // 0: pick a free port (see port())
  std::string rtu_device;          // non-empty: serve RTU on this device instead of TCP
  int baud = 19200;
  char parity = 'N';
  int first_unit = 1;  // unit of axis 0 (kUnitPerAxis); the RTU server's own id
  // Called for every move/home/stop command and every coil write, on the
  // service thread with the register image locked, before the reply is sent:
  // keep it short (no Modbus calls, no waiting). Empty: no events.
  std::function<void(const ServerEvent&)> on_event;
};

struct FaultPlan {
  int late_reply_ms = 0, late_reply_count = 0;
  int exception_code = 0, exception_count = 0;
  bool drop_connections = false;
  int alarm_axis = -1, alarm_after_ms = 0, alarm_code = 0;
  int stall_axis = -1;
};

class ModbusSimServer final {
 public:
  ModbusSimServer(modbus::RegisterMap map, ServedDevices& devices, ServerOptions options);
  ~ModbusSimServer();
  ModbusSimServer(const ModbusSimServer&) = delete;
  ModbusSimServer& operator=(const ModbusSimServer&) = delete;

  // Binds and starts the service thread. Errors: kIo (bind/open failed),
  // kInvalidArgument (a non-loopback host).
  Result<void> start();
  void stop();
  int port() const { return port_; }  // the bound TCP port (after start)
  void inject(const FaultPlan& faults);
  std::uint64_t requests_served() const { return served_.load(); }

 private:
  struct Image;
  void run();
  enum class Outcome { kServed, kClosed, kDropAll };
  Outcome serve_one(void* ctx);
  Image& image_for(int unit);
  void refresh(Image& img, int unit);
  void react(Image& img, int unit, const std::uint8_t* req, int header);
  void apply_fault_registers(Image& img);

  modbus::RegisterMap map_;
  ServedDevices& devices_;
  ServerOptions options_;
  int port_ = 0;
  int listen_fd_ = -1;
  void* ctx_ = nullptr;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> served_{0};
  std::mutex mutex_;
  std::vector<std::unique_ptr<Image>> images_;  // by unit id (0..247), created on demand
  FaultPlan faults_;
};

}  // namespace ypsrig::drivers::sim
