#include "ypsrig/drivers/sim/served_devices.hpp"

#include <algorithm>
#include <cmath>
#include <thread>

namespace ypsrig::drivers::sim {

using std::chrono::milliseconds;

// ---------------------------------------------------------------------------
// ScaledRealClock

ScaledRealClock::ScaledRealClock(double speedup)
    : speedup_(speedup > 0 ? speedup : 1.0), epoch_(std::chrono::steady_clock::now()) {}

Nanoseconds ScaledRealClock::now() const {
  const auto real = std::chrono::steady_clock::now() - epoch_;
  return Nanoseconds(static_cast<Nanoseconds::rep>(
      static_cast<double>(std::chrono::duration_cast<Nanoseconds>(real).count()) * speedup_));
}

void ScaledRealClock::sleep_for(Nanoseconds d) {
  if (d.count() <= 0) return;
  std::this_thread::sleep_for(
      Nanoseconds(static_cast<Nanoseconds::rep>(static_cast<double>(d.count()) / speedup_)));
}

// ---------------------------------------------------------------------------
// SimWorldDevices

namespace {
// Real time. Long enough for a poller behind per-axis pulses (20 ms each on
// AZ) on a loaded machine; real homing sequences take longer still.
constexpr milliseconds kMinBusy{150};
}  // namespace

SimWorldDevices::SimWorldDevices(SimWorld& world)
    : world_(world), axes_(world.config().stage.axes) {
  const std::size_t n = axes_.size();
  pending_.assign(n, false);
  stall_armed_.assign(n, false);
  alarm_after_.assign(n, std::nullopt);
  alarm_code_.assign(n, 0);
  alarm_due_.assign(n, std::nullopt);
  busy_until_.assign(n, {});
  // Drives without an enable command (AZ, Leadshine) hold position at power-on.
  world_.stage_enable(true);
  target_ = world_.stage_status().actual;
}

int SimWorldDevices::led_count() const {
  return static_cast<int>(world_.led_count());
}

ServedDevices::AxisState SimWorldDevices::axis(int i) {
  const AxisKind kind = axes_.at(static_cast<std::size_t>(i));
  const double k = is_prismatic(kind) ? 1.0 : kDegPerRad;
  {
    std::lock_guard lock(mutex_);
    auto& due = alarm_due_[static_cast<std::size_t>(i)];
    if (due && std::chrono::steady_clock::now() >= due->at) {
      world_.inject_alarm(kind, due->code);
      due.reset();
    }
  }
  const StageStatus st = world_.stage_status();
  AxisState s;
  for (const auto& ax : st.axes) {
    if (ax.axis != kind) continue;
    s.position = ax.position * k;
    s.moving = ax.moving;
    s.in_position = ax.in_position && !ax.moving;
    s.alarm = ax.alarm_code != 0;
    s.alarm_code = static_cast<int>(ax.alarm_code);
    s.homed = ax.homed;
  }
  s.true_position = world_.true_axis_positions()[kind] * k;
  s.enabled = world_.stage_enabled();
  std::lock_guard lock(mutex_);
  // The drive has taken the command: busy until it starts, and for a minimum
  // time (as drives hold their busy output), so a poller over a slow line
  // sees the edge even for a zero-length move.
  if (pending_[static_cast<std::size_t>(i)] || home_pending_ ||
      std::chrono::steady_clock::now() < busy_until_[static_cast<std::size_t>(i)]) {
    s.moving = true;
    s.in_position = false;
  }
  return s;
}

void SimWorldDevices::move(int i, double target, double) {
  std::lock_guard lock(mutex_);
  const AxisKind kind = axes_.at(static_cast<std::size_t>(i));
  target_[kind] = is_prismatic(kind) ? target : target / kDegPerRad;
  pending_[static_cast<std::size_t>(i)] = true;
}

void SimWorldDevices::home(int i) {
  std::lock_guard lock(mutex_);
  home_pending_ = true;  // the world homes every axis at once
  busy_until_.at(static_cast<std::size_t>(i)) = std::chrono::steady_clock::now() + kMinBusy;
}

void SimWorldDevices::stop(int) {
  std::lock_guard lock(mutex_);
  std::fill(busy_until_.begin(), busy_until_.end(), std::chrono::steady_clock::time_point{});
  std::fill(pending_.begin(), pending_.end(), false);
  home_pending_ = false;
  world_.stage_stop();
}

void SimWorldDevices::reset_alarm(int) {
  (void)world_.stage_reset_alarm();
}

void SimWorldDevices::enable(int) {
  world_.stage_enable(true);
}

void SimWorldDevices::set_led(int i, bool on) {
  world_.set_led(static_cast<std::size_t>(i), on);
}

bool SimWorldDevices::led(int i) {
  const auto s = world_.led_states();
  return s.at(static_cast<std::size_t>(i));
}

void SimWorldDevices::arm_alarm(int i, milliseconds after, int code) {
  std::lock_guard lock(mutex_);
  if (after.count() == 0) {
    world_.inject_alarm(axes_.at(static_cast<std::size_t>(i)), static_cast<std::uint32_t>(code));
    return;
  }
  alarm_after_.at(static_cast<std::size_t>(i)) = after;
  alarm_code_.at(static_cast<std::size_t>(i)) = static_cast<std::uint32_t>(code);
}

void SimWorldDevices::arm_stall(int i) {
  std::lock_guard lock(mutex_);
  stall_armed_.at(static_cast<std::size_t>(i)) = true;
}

void SimWorldDevices::clear_faults() {
  std::lock_guard lock(mutex_);
  std::fill(stall_armed_.begin(), stall_armed_.end(), false);
  for (auto& a : alarm_after_) a.reset();
  for (auto& a : alarm_due_) a.reset();
  world_.clear_faults();
}

void SimWorldDevices::commit() {
  std::lock_guard lock(mutex_);
  const auto busy_until = std::chrono::steady_clock::now() + kMinBusy;
  if (home_pending_) {
    // Every axis' trigger asks for the same all-axes homing: start it once;
    // a refusal (already homing, alarm) shows in the status.
    if (world_.stage_home()) std::fill(busy_until_.begin(), busy_until_.end(), busy_until);
    home_pending_ = false;
    std::fill(pending_.begin(), pending_.end(), false);
    return;
  }
  if (std::none_of(pending_.begin(), pending_.end(), [](bool b) { return b; })) return;
  auto r = world_.stage_move(target_);
  if (!r && r.error().code == ErrorCode::kState && r.error().retryable) return;  // busy: later
  if (r)
    for (std::size_t i = 0; i < axes_.size(); ++i)
      if (pending_[i]) busy_until_[i] = busy_until;
  std::fill(pending_.begin(), pending_.end(), false);
  if (!r) return;  // alarm or disabled: the status shows it
  const auto now = std::chrono::steady_clock::now();
  for (std::size_t i = 0; i < axes_.size(); ++i) {
    if (stall_armed_[i]) {
      world_.inject_stall(axes_[i]);
      stall_armed_[i] = false;
    }
    if (alarm_after_[i]) {
      alarm_due_[i] = ArmedAlarm{now + *alarm_after_[i], alarm_code_[i]};
      alarm_after_[i].reset();
    }
  }
}

std::optional<std::array<double, 7>> SimWorldDevices::true_body_pose() {
  const solver::Rigid T = world_.true_T_world_body();
  const auto q = solver::canonical_quaternion(T.R);
  return std::array<double, 7>{T.t.x(), T.t.y(), T.t.z(), q.w(), q.x(), q.y(), q.z()};
}

}  // namespace ypsrig::drivers::sim
