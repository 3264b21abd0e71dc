#include "ypsrig/drivers/sim/sim_world.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace ypsrig::drivers::sim {

using solver::Rigid;
using solver::Vec3;

namespace {

double seconds(Nanoseconds t) {
  return static_cast<double>(t.count()) * 1e-9;
}

// splitmix64: turns (seed, stream, counter) into well-spread generator seeds,
// so each purpose has its own reproducible stream.
std::uint64_t mix(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}
std::uint64_t stream_seed(std::uint64_t seed, std::uint64_t stream, std::uint64_t counter) {
  return mix(mix(seed ^ mix(stream)) ^ counter);
}
enum Stream : std::uint64_t { kStageStream = 1, kFlickerStream = 2, kCcdStream = 3 };

std::string hex(std::uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%X", v);
  return buf;
}

// Constant-acceleration pieces of a motion profile.
struct Piece {
  double t0, p0, v0, a, dur;  // s, unit, unit/s, unit/s^2, s
};

// Mutable state of one axis. Times are seconds of the world's clock.
struct AxisState {
  AxisKind axis = AxisKind::kX;
  AxisDynamics dyn;
  std::vector<Piece> pieces;  // the running profile; empty = at rest at rest_pos
  double rest_pos = 0;        // where the profile ends (or the axis rests)
  double end_time = 0;        // profile end
  double ring_amp = 0;        // signed ringing amplitude from end_time
  double settled_time = 0;    // in position from here on
  double repeat_offset = 0;   // true carriage - motor position
  bool homed = false;
  bool homing = false;
  // A stall freezes the axis at stall_pos from stall_time; the drive notices at stall_alarm_time.
  bool stall_armed = false;
  std::optional<double> stall_time;
  double stall_pos = 0;
  // An alarm due at a known time (stall detection, over-travel on arrival).
  std::optional<std::pair<double, std::uint32_t>> pending_alarm;
  std::uint32_t alarm = 0;          // latched
  bool alarm_cause_active = false;  // the latched alarm's cause is still there

  // Profile position and velocity at t (before ringing).
  std::pair<double, double> profile(double t) const {
    for (const Piece& pc : pieces) {
      if (t < pc.t0 + pc.dur) {
        const double dt = std::max(0.0, t - pc.t0);
        return {pc.p0 + pc.v0 * dt + 0.5 * pc.a * dt * dt, pc.v0 + pc.a * dt};
      }
    }
    return {rest_pos, 0.0};
  }
  double ringing(double t) const {
    if (ring_amp == 0 || t < end_time) return 0;
    const double dt = t - end_time;
    return ring_amp * std::exp(-dt / seconds(dyn.ringing_decay)) *
           std::sin(2 * solver::kPi * dyn.ringing_frequency_hz * dt);
  }
  // Motor (encoder-side) position.
  double motor(double t) const {
    if (stall_time && t >= *stall_time) return stall_pos;
    return profile(t).first + ringing(t);
  }
  double encoder(double t) const {
    const double res = dyn.encoder_resolution;
    return res > 0 ? std::round(motor(t) / res) * res : motor(t);
  }
  bool profile_running(double t) const { return !pieces.empty() && t < end_time; }
  bool moving(double t) const {
    if (alarm != 0) return false;
    if (stall_time) return true;  // the drive keeps trying until it notices
    return profile_running(t);
  }
  bool in_position(double t) const {
    return alarm == 0 && !stall_time && t >= settled_time && !profile_running(t);
  }

  // Replaces the profile with a trapezoid from rest at p0 (time t) to target.
  void plan_trapezoid(double t, double p0, double target, double vmax, double amax) {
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
    const double scale =
        dyn.ringing_reference > 0 ? std::min(1.0, dist / dyn.ringing_reference) : 1;
    set_ringing(sgn * dyn.ringing_amplitude * scale);
  }
  // Decelerates from the state at t to standstill.
  void plan_stop(double t, double decel) {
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
  void halt(double t) {
    const double p = motor(t);
    pieces.clear();
    rest_pos = p;
    end_time = t;
    ring_amp = 0;
    settled_time = t;
    stall_time.reset();
    homing = false;
  }
  void set_ringing(double amp) {
    ring_amp = amp;
    const double window = dyn.in_position_window;
    // The envelope |amp| e^{-dt/tau} drops inside the window, then the settle time.
    double dt_env = 0;
    if (std::abs(amp) > window && window > 0)
      dt_env = seconds(dyn.ringing_decay) * std::log(std::abs(amp) / window);
    settled_time = end_time + dt_env + seconds(dyn.settle_time);
  }
};

}  // namespace

struct SimWorld::Impl {
  std::vector<AxisState> axes;  // in kinematic order, the stage's axes only
  bool enabled = false;
  std::uint64_t moves = 0;    // counter for the repeatability stream
  std::uint64_t renders = 0;  // counter for the noise streams
  std::vector<bool> led_on;
  std::vector<LedFault> led_fault;
  double ambient = 0;
  std::vector<StrayLight> stray;
  std::vector<MirrorReflection> mirrors;
  std::optional<solver::Reflection> lens_ghost;
  int drops_pending = 0;
  // Each unit's chip: its electronics (fixed_pattern_seed offset by the unit
  // index) and fixed pattern, computed once (constant after construction).
  std::vector<solver::Tcd1304Electronics> unit_electronics;
  std::vector<solver::FixedPattern> fixed_patterns;
  std::vector<double> expected;  // render_lines' buffer of expected electrons
  bool stage_timeout = false, led_timeout = false, ccd_timeout = false;

  AxisState* find(AxisKind a) {
    for (auto& s : axes)
      if (s.axis == a) return &s;
    return nullptr;
  }
  // Advances the event-driven parts (stall detection, alarms due) to t.
  void update(double t) {
    for (auto& s : axes) {
      if (s.pending_alarm && t >= s.pending_alarm->first) {
        const double ta = s.pending_alarm->first;
        const std::uint32_t code = s.pending_alarm->second;
        s.pending_alarm.reset();
        s.halt(ta);
        s.alarm = code;
        s.alarm_cause_active = code == kAlarmStall ? s.stall_armed : false;
      }
      if (s.homing && s.in_position(t)) {
        s.homing = false;
        s.homed = true;
      }
    }
  }
};

SimWorld::SimWorld(SimWorldConfig config, Clock& clock)
    : config_(std::move(config)), clock_(clock), impl_(std::make_unique<Impl>()) {
  const auto& axes = config_.stage.axes;
  if (axes.empty() || axes.size() > 6)
    throw std::invalid_argument("sim world: a stage needs 1 to 6 axes");
  for (std::size_t i = 1; i < axes.size(); ++i)
    if (index_of(axes[i - 1]) >= index_of(axes[i]))
      throw std::invalid_argument("sim world: stage axes must be in kinematic order, each once");
  if (config_.sensor_as_built.size() < 3)
    throw std::invalid_argument("sim world: the sensor needs at least 3 units");
  for (const auto& l : config_.leds) {
    if (!(l.brightness >= 0)) throw std::invalid_argument("sim world: LED brightness < 0");
    if (l.fault.weak_factor < 0 || l.fault.weak_factor > 1 || l.fault.flicker_off_probability < 0 ||
        l.fault.flicker_off_probability > 1)
      throw std::invalid_argument("sim world: LED fault factors must be in [0, 1]");
  }
  solver::RenderConditions rc;
  rc.optics = config_.optics.lens;
  if (auto v = solver::validate_render_inputs(config_.sensor_as_built.ccd, rc,
                                              config_.optics.electronics);
      !v)
    throw std::invalid_argument("sim world: " + v.error().describe());
  for (AxisKind a : axes) {
    AxisState s;
    s.axis = a;
    s.dyn = config_.stage.dynamics[a];
    s.rest_pos = config_.stage.power_on.get(a);
    impl_->axes.push_back(s);
  }
  impl_->led_on.assign(config_.leds.size(), false);
  for (const auto& l : config_.leds) impl_->led_fault.push_back(l.fault);
  impl_->ambient = config_.optics.ambient_e_per_px_per_s;
  for (std::size_t u = 0; u < config_.sensor_as_built.size(); ++u) {
    solver::Tcd1304Electronics el = config_.optics.electronics;
    el.fixed_pattern_seed = config_.optics.electronics.fixed_pattern_seed + u;  // its own chip
    impl_->fixed_patterns.push_back(solver::fixed_pattern(config_.sensor_as_built.ccd, el));
    impl_->unit_electronics.push_back(el);
  }
}

SimWorld::~SimWorld() = default;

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
    st.actual.set(s.axis, a.position);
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
    const double home = config_.stage.home.get(s.axis);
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
    double goal = target.get(s.axis);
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

// ----------------------------------------------------------------- LEDs ----

void SimWorld::set_led(std::size_t index, bool on) {
  std::lock_guard lock(mu_);
  impl_->led_on.at(index) = on;
}

void SimWorld::all_leds_off() {
  std::lock_guard lock(mu_);
  std::fill(impl_->led_on.begin(), impl_->led_on.end(), false);
}

std::vector<bool> SimWorld::led_states() {
  std::lock_guard lock(mu_);
  return impl_->led_on;
}

// ------------------------------------------------------------------ CCD ----

Nanoseconds SimWorld::readout_time() const {
  const double s = 4.0 * config_.sensor_as_built.ccd.raw_elements / config_.optics.master_clock_hz;
  return Nanoseconds(static_cast<Nanoseconds::rep>(std::llround(s * 1e9)));
}

namespace {
Rigid true_world_body(const SimWorldConfig& c, const std::vector<AxisState>& axes, double t) {
  StagePose q;
  for (const auto& s : axes) q.set(s.axis, s.motor(t) + s.repeat_offset);
  return c.T_world_base * c.stage.true_kinematics.T_base_flange(q) * c.T_flange_body;
}
Vec3 mirror(const Vec3& p, const Vec3& point, const Vec3& normal) {
  const Vec3 n = normal.normalized();
  return p - 2.0 * (p - point).dot(n) * n;
}
}  // namespace

RenderedLines SimWorld::render_lines(Microseconds integration) {
  std::lock_guard lock(mu_);
  const double t = seconds(clock_.now());
  impl_->update(t);
  const SimOptics& o = config_.optics;
  const solver::Sensor& sensor = config_.sensor_as_built;
  const Rigid T_body_world = true_world_body(config_, impl_->axes, t).inverse();
  const std::uint64_t n = impl_->renders++;

  // Which LEDs emit, and how much (flicker drawn per line set).
  std::mt19937_64 flicker(stream_seed(config_.seed, kFlickerStream, n));
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::vector<double> emit(config_.leds.size(), 0.0);
  for (std::size_t i = 0; i < config_.leds.size(); ++i) {
    const double draw = uni(flicker);  // drawn for every LED: a stable stream
    if (!impl_->led_on[i]) continue;
    const LedFault& f = impl_->led_fault[i];
    double k = config_.leds[i].brightness;
    switch (f.kind) {
      case LedFaultKind::kNone:
        break;
      case LedFaultKind::kDead:
        k = 0;
        break;
      case LedFaultKind::kWeak:
        k *= f.weak_factor;
        break;
      case LedFaultKind::kFlickering:
        if (draw < f.flicker_off_probability) k = 0;
        break;
    }
    emit[i] = k * o.led_intensity_e_per_s;
  }
  std::vector<solver::LineEmitter> emitters;
  for (std::size_t i = 0; i < emit.size(); ++i) {
    if (emit[i] <= 0) continue;
    const Vec3& p = config_.leds[i].position_world_mm;
    emitters.push_back({T_body_world.apply(p), emit[i], o.led_diameter_mm});
  }
  for (const auto& m : impl_->mirrors) {
    if (m.led >= emit.size() || emit[m.led] <= 0) continue;
    const Vec3 ghost =
        mirror(config_.leds[m.led].position_world_mm, m.plane_point_world_mm, m.plane_normal_world);
    emitters.push_back(
        {T_body_world.apply(ghost), emit[m.led] * m.relative_intensity, o.led_diameter_mm});
  }

  solver::RenderConditions rc;
  rc.integration_s = seconds(integration);
  rc.ambient_e_per_px_per_s = impl_->ambient;
  rc.optics = o.lens;
  rc.stray = impl_->lens_ghost;

  RenderedLines out;
  std::mt19937_64 rng(stream_seed(config_.seed, kCcdStream, n));
  const auto& ccd = sensor.ccd;
  for (std::size_t u = 0; u < sensor.size(); ++u) {
    const solver::Tcd1304Electronics& el = impl_->unit_electronics[u];
    std::vector<double>& e = impl_->expected;  // reused: no allocation per line
    e.resize(static_cast<std::size_t>(ccd.effective_pixels));
    solver::expected_electrons(sensor.units[u], ccd, emitters, rc, el, impl_->fixed_patterns[u],
                               e);
    for (const auto& s : impl_->stray) {
      if (s.unit != u || s.sigma_px <= 0) continue;
      for (int j = 0; j < ccd.effective_pixels; ++j) {
        const double z = (j - s.center_px) / s.sigma_px;
        e[j] += s.peak_e_per_px_per_s * rc.integration_s * std::exp(-0.5 * z * z);
      }
    }
    std::vector<std::uint16_t> raw(ccd.raw_elements);
    solver::render_raw_line_from_expected(e, ccd, rc, el, rng, raw);
    for (double v : e) out.saturated = out.saturated || v >= el.full_well_e;
    out.lines.push_back(std::move(raw));
  }
  return out;
}

// ---------------------------------------------------------------- truth ----

StagePose SimWorld::true_axis_positions() {
  std::lock_guard lock(mu_);
  const double t = seconds(clock_.now());
  impl_->update(t);
  StagePose q;
  for (const auto& s : impl_->axes) q.set(s.axis, s.motor(t) + s.repeat_offset);
  return q;
}

Rigid SimWorld::true_T_world_flange() {
  return true_T_world_body() * config_.T_flange_body.inverse();
}

Rigid SimWorld::true_T_world_body() {
  std::lock_guard lock(mu_);
  const double t = seconds(clock_.now());
  impl_->update(t);
  return true_world_body(config_, impl_->axes, t);
}

Vec3 SimWorld::true_led_in_body(std::size_t index) {
  return true_T_world_body().inverse().apply(config_.leds.at(index).position_world_mm);
}

// --------------------------------------------------------------- faults ----

void SimWorld::inject_stall(AxisKind axis) {
  std::lock_guard lock(mu_);
  const double t = seconds(clock_.now());
  impl_->update(t);
  AxisState* s = impl_->find(axis);
  if (!s) return;
  s->stall_armed = true;
  if (s->profile_running(t) && !s->stall_time) {
    s->stall_pos = s->motor(t);
    s->stall_time = t;
    s->pending_alarm = {t + seconds(s->dyn.stall_detect_time), kAlarmStall};
  }
}

void SimWorld::inject_alarm(AxisKind axis, std::uint32_t code) {
  std::lock_guard lock(mu_);
  const double t = seconds(clock_.now());
  impl_->update(t);
  AxisState* s = impl_->find(axis);
  if (!s || code == 0) return;
  s->halt(t);
  s->alarm = code;
  s->alarm_cause_active = true;
}

void SimWorld::set_stage_timeout(bool on) {
  std::lock_guard lock(mu_);
  impl_->stage_timeout = on;
}

void SimWorld::set_led_fault(std::size_t index, LedFault fault) {
  std::lock_guard lock(mu_);
  impl_->led_fault.at(index) = fault;
}

void SimWorld::set_led_timeout(bool on) {
  std::lock_guard lock(mu_);
  impl_->led_timeout = on;
}

void SimWorld::set_ambient(double e_per_px_per_s) {
  std::lock_guard lock(mu_);
  impl_->ambient = std::max(0.0, e_per_px_per_s);
}

void SimWorld::add_stray_light(const StrayLight& s) {
  std::lock_guard lock(mu_);
  impl_->stray.push_back(s);
}

void SimWorld::add_reflection(const MirrorReflection& r) {
  std::lock_guard lock(mu_);
  impl_->mirrors.push_back(r);
}

void SimWorld::set_lens_reflection(std::optional<solver::Reflection> r) {
  std::lock_guard lock(mu_);
  impl_->lens_ghost = r;
}

void SimWorld::drop_frames(int count) {
  std::lock_guard lock(mu_);
  impl_->drops_pending += std::max(0, count);
}

void SimWorld::set_ccd_timeout(bool on) {
  std::lock_guard lock(mu_);
  impl_->ccd_timeout = on;
}

void SimWorld::clear_faults() {
  std::lock_guard lock(mu_);
  const double t = seconds(clock_.now());
  impl_->update(t);
  for (auto& s : impl_->axes) {
    s.stall_armed = false;
    s.alarm_cause_active = false;
    if (s.stall_time && !s.alarm) {
      // The axis was blocked but the drive has not noticed yet: it is free
      // again where it stopped.
      s.pending_alarm.reset();
      s.halt(t);
    }
  }
  impl_->stage_timeout = impl_->led_timeout = impl_->ccd_timeout = false;
  for (std::size_t i = 0; i < config_.leds.size(); ++i) impl_->led_fault[i] = config_.leds[i].fault;
  impl_->ambient = config_.optics.ambient_e_per_px_per_s;
  impl_->stray.clear();
  impl_->mirrors.clear();
  impl_->lens_ghost.reset();
  impl_->drops_pending = 0;
}

bool SimWorld::stage_timeout() {
  std::lock_guard lock(mu_);
  return impl_->stage_timeout;
}
bool SimWorld::led_timeout() {
  std::lock_guard lock(mu_);
  return impl_->led_timeout;
}
bool SimWorld::ccd_timeout() {
  std::lock_guard lock(mu_);
  return impl_->ccd_timeout;
}
bool SimWorld::consume_dropped_frame() {
  std::lock_guard lock(mu_);
  if (impl_->drops_pending <= 0) return false;
  --impl_->drops_pending;
  return true;
}

}  // namespace ypsrig::drivers::sim
