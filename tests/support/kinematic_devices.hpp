// KinematicDevices: ServedDevices for tests and benchmarks (see the class).
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <mutex>
#include <optional>
#include <vector>

#include "ypsrig/drivers/sim/served_devices.hpp"

namespace ypsrig::drivers::sim {

// A self-contained simulated drive set for the Modbus server tests, the
// fuzzer and the Modbus benchmark: constant-speed axes in REAL time
// (steady_clock: the server, its clients and their timeouts run on it) with a
// minimum busy time (so the busy edge is always visible to a poller), LED
// states, alarm and stall faults. Not the simulator (that is SimWorld, behind
// SimWorldDevices). Thread-safe. Header-only.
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

inline KinematicDevices::KinematicDevices(int axes, int leds, std::chrono::milliseconds min_busy)
    : min_busy_(min_busy),
      axes_(static_cast<std::size_t>(std::max(axes, 0))),
      leds_(static_cast<std::size_t>(std::max(leds, 0)), false) {}

inline void KinematicDevices::advance(Axis& a, Clock::time_point now) {
  if (!a.moving) return;
  const double dt = std::chrono::duration<double>(now - a.t0).count();
  const double dist = a.target - a.start;
  const double travelled = std::min(std::fabs(dist), a.speed * dt);
  double pos = a.start + std::copysign(travelled, dist);
  if (a.stalled && std::fabs(pos - a.start) >= std::fabs(a.stall_at - a.start)) pos = a.stall_at;
  a.pos = pos;
  if (a.alarm_after && now - a.t0 >= *a.alarm_after) {
    a.moving = false;
    a.alarm = true;
    a.alarm_code = a.armed_code;
    a.alarm_after.reset();
    return;
  }
  if (!a.stalled && travelled >= std::fabs(dist) && now >= a.busy_until) {
    a.pos = a.target;
    a.moving = false;
  }
}

inline ServedDevices::AxisState KinematicDevices::axis(int i) {
  std::lock_guard lock(mutex_);
  Axis& a = axes_.at(static_cast<std::size_t>(i));
  advance(a, Clock::now());
  AxisState s;
  s.position = a.pos;
  s.true_position = a.pos;
  s.moving = a.moving;
  s.in_position = !a.moving && !a.alarm && std::fabs(a.pos - a.target) < 1e-9;
  s.alarm = a.alarm;
  s.alarm_code = a.alarm_code;
  s.homed = a.homed;
  s.enabled = a.enabled;
  return s;
}

inline void KinematicDevices::move(int i, double target, double speed) {
  std::lock_guard lock(mutex_);
  Axis& a = axes_.at(static_cast<std::size_t>(i));
  const auto now = Clock::now();
  advance(a, now);
  if (a.alarm || !a.enabled) return;  // a drive in alarm ignores motion commands
  a.start = a.pos;
  a.target = target;
  a.speed = speed > 0 ? speed : 1.0;
  a.t0 = now;
  a.busy_until = now + min_busy_;
  a.moving = true;
  a.stalled = a.stall_armed;
  a.stall_at = a.start + (target - a.start) * 0.5;
  a.stall_armed = false;
  if (a.armed_code != 0 && !a.alarm_after) a.armed_code = 0;
}

inline void KinematicDevices::home(int i) {
  move(i, 0.0, 100.0);
  std::lock_guard lock(mutex_);
  Axis& a = axes_.at(static_cast<std::size_t>(i));
  if (!a.moving) return;
  a.homed = true;
  // A homing sequence (search, back-off, index) takes a while even at 0.
  a.busy_until = std::max(a.busy_until, Clock::now() + std::chrono::milliseconds(200));
}

inline void KinematicDevices::stop(int i) {
  std::lock_guard lock(mutex_);
  Axis& a = axes_.at(static_cast<std::size_t>(i));
  advance(a, Clock::now());
  a.moving = false;
  a.stalled = false;
  a.target = a.pos;  // a stopped axis is where it stopped
}

inline void KinematicDevices::reset_alarm(int i) {
  std::lock_guard lock(mutex_);
  Axis& a = axes_.at(static_cast<std::size_t>(i));
  a.alarm = false;
  a.alarm_code = 0;
  a.target = a.pos;
}

inline void KinematicDevices::enable(int i) {
  std::lock_guard lock(mutex_);
  axes_.at(static_cast<std::size_t>(i)).enabled = true;
}

inline void KinematicDevices::set_led(int i, bool on) {
  std::lock_guard lock(mutex_);
  leds_.at(static_cast<std::size_t>(i)) = on;
}

inline bool KinematicDevices::led(int i) {
  std::lock_guard lock(mutex_);
  return leds_.at(static_cast<std::size_t>(i));
}

inline void KinematicDevices::arm_alarm(int i, std::chrono::milliseconds after, int code) {
  std::lock_guard lock(mutex_);
  Axis& a = axes_.at(static_cast<std::size_t>(i));
  if (after.count() == 0) {  // at once, moving or not
    advance(a, Clock::now());
    a.moving = false;
    a.target = a.pos;
    a.alarm = true;
    a.alarm_code = code;
    return;
  }
  a.alarm_after = after;
  a.armed_code = code;
}

inline void KinematicDevices::arm_stall(int i) {
  std::lock_guard lock(mutex_);
  axes_.at(static_cast<std::size_t>(i)).stall_armed = true;
}

inline void KinematicDevices::clear_faults() {
  std::lock_guard lock(mutex_);
  for (auto& a : axes_) {
    a.stall_armed = false;
    a.alarm_after.reset();
    if (a.stalled) {
      a.stalled = false;
      a.moving = false;
      a.target = a.pos;
    }
  }
}

}  // namespace ypsrig::drivers::sim
