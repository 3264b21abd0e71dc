// SimWorld's stage: trapezoid profiles, ringing, homing, stop, alarms.
#include "sim_world_impl.hpp"

#include <algorithm>
#include <cmath>
#include <random>

namespace ypsrig::drivers::sim {

// ---------------------------------------------------------- profiles ----

// Replaces the profile with a trapezoid from rest at p0 (time t) to target.
void AxisState::plan_trapezoid(double t, double p0, double target, double vmax, double amax) {
  pieces.clear();
  const double d = target - p0;
  const double dist = std::abs(d);
  const double sgn = d >= 0 ? 1.0 : -1.0;
  if (dist == 0 || vmax <= 0 || amax <= 0) {
    rest_pos = target;
    end_time = t;
  } else {
    double vpeak = vmax, t_acc = vmax / amax;
    double t_cruise = (dist - vmax * vmax / amax) / vmax;
    if (t_cruise < 0) {
      vpeak = std::sqrt(dist * amax);
      t_acc = vpeak / amax;
      t_cruise = 0;
    }
    double tt = t, p = p0;
    pieces.push_back({tt, p, 0, sgn * amax, t_acc});
    p += sgn * 0.5 * amax * t_acc * t_acc;
    tt += t_acc;
    if (t_cruise > 0) {
      pieces.push_back({tt, p, sgn * vpeak, 0, t_cruise});
      p += sgn * vpeak * t_cruise;
      tt += t_cruise;
    }
    pieces.push_back({tt, p, sgn * vpeak, -sgn * amax, t_acc});
    rest_pos = target;
    end_time = tt + t_acc;
  }
  const double scale = dyn.ringing_reference > 0 ? std::min(1.0, dist / dyn.ringing_reference) : 1;
  set_ringing(sgn * dyn.ringing_amplitude * scale);
}
// Decelerates from the state at t to standstill.
void AxisState::plan_stop(double t, double decel) {
  if (!profile_running(t)) return;
  const auto [p, v] = profile(t);
  const double dur = decel > 0 ? std::abs(v) / decel : 0;
  const double sgn = v >= 0 ? 1.0 : -1.0;
  pieces.clear();
  pieces.push_back({t, p, v, -sgn * decel, dur});
  rest_pos = p + v * dur / 2;
  end_time = t + dur;
  const double vmax = dyn.max_velocity > 0 ? dyn.max_velocity : 1;
  set_ringing(sgn * dyn.ringing_amplitude * std::min(1.0, std::abs(v) / vmax));
}
// Freezes the axis where it is now (alarm: the drive de-energises).
void AxisState::halt(double t) {
  const double p = motor(t);
  pieces.clear();
  rest_pos = p;
  end_time = t;
  ring_amp = 0;
  settled_time = t;
  stall_time.reset();
  homing = false;
}
void AxisState::set_ringing(double amp) {
  ring_amp = amp;
  const double window = dyn.in_position_window;
  // The envelope |amp| e^{-dt/tau} drops inside the window, then the settle time.
  double dt_env = 0;
  if (std::abs(amp) > window && window > 0)
    dt_env = seconds(dyn.ringing_decay) * std::log(std::abs(amp) / window);
  settled_time = end_time + dt_env + seconds(dyn.settle_time);
}

// ---------------------------------------------------------------- stage ----

StageStatus SimWorld::stage_status() {
  std::lock_guard lock(mu_);
  const double t = seconds(clock_.now());
  impl_->update(t);
  StageStatus st;
  bool any_alarm = false, any_homing = false, any_busy = false;
  for (auto& s : impl_->axes) {
    AxisStatus a;
    a.axis = s.axis;
    a.position = s.encoder(t);
    a.homed = s.homed;
    a.moving = s.moving(t);
    a.in_position = s.in_position(t);
    a.alarm_code = s.alarm;
    st.actual[s.axis] = a.position;
    any_alarm = any_alarm || s.alarm != 0;
    any_homing = any_homing || s.homing;
    any_busy = any_busy || a.moving || !a.in_position;
    st.axes.push_back(a);
  }
  st.motion = any_alarm    ? MotionState::kAlarm
              : any_homing ? MotionState::kHoming
              : any_busy   ? MotionState::kMoving
                           : MotionState::kIdle;
  return st;
}

void SimWorld::stage_enable(bool on) {
  std::lock_guard lock(mu_);
  const double t = seconds(clock_.now());
  impl_->update(t);
  if (!on)
    for (auto& s : impl_->axes) s.plan_stop(t, s.dyn.max_acceleration);
  impl_->enabled = on;
}

bool SimWorld::stage_enabled() {
  std::lock_guard lock(mu_);
  return impl_->enabled;
}

namespace {
Error busy_error(AxisKind a) {
  return Error{ErrorCode::kState, std::string("axis ") + to_string(a) + " is still moving", true,
               "sim stage", std::string("axis ") + to_string(a)};
}
Error alarm_error(AxisKind a, std::uint32_t code) {
  return Error{ErrorCode::kDevice,
               std::string("axis ") + to_string(a) + " is in alarm " + hex(code) +
                   " (reset the alarm first)",
               false, "sim stage", std::string("axis ") + to_string(a) + " alarm " + hex(code)};
}
}  // namespace

Result<void> SimWorld::stage_home() {
  std::lock_guard lock(mu_);
  const double t = seconds(clock_.now());
  impl_->update(t);
  if (!impl_->enabled)
    return fail(Error{ErrorCode::kState, "drives are disabled", false, "sim stage", "home"});
  for (auto& s : impl_->axes) {
    if (s.alarm) return fail(alarm_error(s.axis, s.alarm));
    if (s.moving(t)) return fail(busy_error(s.axis));
  }
  for (auto& s : impl_->axes) {
    const double home = config_.stage.home[s.axis];
    s.homed = false;
    s.homing = true;
    s.plan_trapezoid(t, s.motor(t), home, s.dyn.homing_velocity, s.dyn.max_acceleration);
    if (s.stall_armed) {
      s.stall_time = t;
      s.stall_pos = s.motor(t);
      s.pending_alarm = {t + seconds(s.dyn.stall_detect_time), kAlarmStall};
    }
  }
  return {};
}

Result<void> SimWorld::stage_move(const StagePose& target) {
  std::lock_guard lock(mu_);
  const double t = seconds(clock_.now());
  impl_->update(t);
  if (!impl_->enabled)
    return fail(Error{ErrorCode::kState, "drives are disabled", false, "sim stage", "move"});
  for (auto& s : impl_->axes) {
    if (s.alarm) return fail(alarm_error(s.axis, s.alarm));
    if (s.moving(t) || s.homing) return fail(busy_error(s.axis));
  }
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::mt19937_64 rng(stream_seed(config_.seed, kStageStream, impl_->moves++));
  for (auto& s : impl_->axes) {
    double goal = target[s.axis];
    bool over_travel = false;
    if (const auto& tr = config_.stage.travel[s.axis]; tr && !tr->contains(goal)) {
      goal = std::clamp(goal, tr->min, tr->max);
      over_travel = true;
    }
    const double from = s.motor(t);
    const double travel = std::abs(goal - s.rest_pos);
    s.plan_trapezoid(t, from, goal, s.dyn.max_velocity, s.dyn.max_acceleration);
    // A new carriage error for every axis that travels (drawn for every axis,
    // so that the stream does not depend on which axes travel).
    const double draw = gauss(rng);
    if (travel > s.dyn.encoder_resolution) s.repeat_offset = s.dyn.repeatability_sigma * draw;
    if (over_travel) s.pending_alarm = {s.end_time, kAlarmOverTravel};
    if (s.stall_armed) {
      s.stall_time = t;
      s.stall_pos = from;
      s.pending_alarm = {t + seconds(s.dyn.stall_detect_time), kAlarmStall};
    }
  }
  return {};
}

Result<void> SimWorld::stage_follow(const StageTrajectory& path) {
  std::lock_guard lock(mu_);
  const double t = seconds(clock_.now());
  impl_->update(t);
  if (!impl_->enabled)
    return fail(Error{ErrorCode::kState, "drives are disabled", false, "sim stage", "follow"});
  if (path.knots.size() < 2)
    return fail(Error{ErrorCode::kInvalidArgument, "a trajectory needs at least 2 knots", false,
                      "sim stage", "follow"});
  for (auto& s : impl_->axes) {
    if (s.alarm) return fail(alarm_error(s.axis, s.alarm));
    if (s.moving(t) || s.homing) return fail(busy_error(s.axis));
    const double gap = std::abs(path.knots.front().q[s.axis] - s.motor(t));
    if (gap > s.dyn.in_position_window)
      return fail(Error{ErrorCode::kState,
                        std::string("axis ") + to_string(s.axis) + " is " + std::to_string(gap) +
                            " " + unit_of(s.axis) + " from the trajectory's start (window " +
                            std::to_string(s.dyn.in_position_window) + ")",
                        false, "sim stage", std::string("axis ") + to_string(s.axis)});
  }
  // The drive's limits, checked on every knot and segment before anything moves.
  auto limit_error = [](std::size_t k, AxisKind a, const char* what, double v, double lim,
                        const char* unit) {
    char buf[240];
    std::snprintf(buf, sizeof buf, "trajectory knot %zu: %s %s = %.6g %s exceeds the limit %.6g",
                  k, to_string(a), what, v, unit, lim);
    return fail(Error{ErrorCode::kInvalidArgument, buf, false, "sim stage",
                      "knot " + std::to_string(k) + " " + to_string(a)});
  };
  for (auto& s : impl_->axes) {
    const std::string u = unit_of(s.axis);
    const std::string vu = u + "/s", au = u + "/s^2";
    for (std::size_t k = 0; k < path.knots.size(); ++k) {
      const auto& kn = path.knots[k];
      if (std::abs(kn.v[s.axis]) > s.dyn.max_velocity * (1 + 1e-9))
        return limit_error(k, s.axis, "velocity", kn.v[s.axis], s.dyn.max_velocity, vu.c_str());
      if (const auto& tr = config_.stage.travel[s.axis]; tr && !tr->contains(kn.q[s.axis]))
        return limit_error(k, s.axis, "position (travel)", kn.q[s.axis],
                           kn.q[s.axis] < tr->min ? tr->min : tr->max, u.c_str());
      if (k == 0) continue;
      const double dt = kn.t_s - path.knots[k - 1].t_s;
      const double a = (kn.v[s.axis] - path.knots[k - 1].v[s.axis]) / dt;
      if (!(dt > 0) || std::abs(a) > s.dyn.max_acceleration * (1 + 1e-9))
        return limit_error(k, s.axis, "acceleration", a, s.dyn.max_acceleration, au.c_str());
    }
  }
  for (auto& s : impl_->axes) {
    const double from = s.motor(t);
    s.pieces.clear();
    double p = from;
    for (std::size_t k = 1; k < path.knots.size(); ++k) {
      const auto& k0 = path.knots[k - 1];
      const auto& k1 = path.knots[k];
      const double dt = k1.t_s - k0.t_s;
      const double v0 = k0.v[s.axis];
      const double a = (k1.v[s.axis] - v0) / dt;
      s.pieces.push_back({t + k0.t_s, p, v0, a, dt});
      p += v0 * dt + 0.5 * a * dt * dt;
    }
    s.rest_pos = p;
    s.end_time = t + path.duration_s();
    s.set_ringing(0);  // a contour ends at rest at its own pace: no step to ring from
    if (s.stall_armed) {
      s.stall_time = t;
      s.stall_pos = from;
      s.pending_alarm = {t + seconds(s.dyn.stall_detect_time), kAlarmStall};
    }
  }
  return {};
}

void SimWorld::stage_stop() {
  std::lock_guard lock(mu_);
  const double t = seconds(clock_.now());
  impl_->update(t);
  for (auto& s : impl_->axes) s.plan_stop(t, s.dyn.max_acceleration);
}

void SimWorld::stage_quick_stop() {
  std::lock_guard lock(mu_);
  const double t = seconds(clock_.now());
  impl_->update(t);
  for (auto& s : impl_->axes) {
    s.plan_stop(t, s.dyn.quick_stop_deceleration);
    if (s.stall_time) s.halt(t);  // nothing to decelerate; the drive gives up
    s.homing = false;
  }
}

Result<void> SimWorld::stage_reset_alarm() {
  std::lock_guard lock(mu_);
  impl_->update(seconds(clock_.now()));
  for (auto& s : impl_->axes) {
    if (s.alarm && s.alarm_cause_active) return fail(alarm_error(s.axis, s.alarm));
  }
  for (auto& s : impl_->axes) s.alarm = 0;
  return {};
}

}  // namespace ypsrig::drivers::sim
