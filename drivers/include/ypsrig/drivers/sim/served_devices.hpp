// The simulated drives and LEDs behind the Modbus simulator server
// (ModbusSimServer, RegisterEngine): the ServedDevices interface, the
// SimWorld adapter, and the server's scaled real-time clock (the tests' own
// kinematic drive set is tests/support/kinematic_devices.hpp). Simulation
// only; never used by a real driver.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <optional>
#include <vector>

#include "ypsrig/drivers/clock.hpp"
#include "ypsrig/drivers/sim/sim_world.hpp"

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

}  // namespace ypsrig::drivers::sim
