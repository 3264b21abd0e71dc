#include "ypsrig/drivers/sim/sim_world.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <functional>
#include <limits>
#include <stdexcept>
#include <thread>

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
enum Stream : std::uint64_t { kStageStream = 1, kFlickerStream = 2 };
// Unit u's CCD noise of a line set comes from stream kCcdUnitStream + u (its
// own, so that the units render in any order, on any thread).
constexpr std::uint64_t kCcdUnitStream = 0x100;

// A small persistent pool for the per-unit work of one line set: jobs
// 0..count-1 are taken by the workers and by the caller, run() returns when
// all are done. One run() at a time (the world's mutex); the jobs must not
// share mutable data.
class RenderPool {
 public:
  explicit RenderPool(std::size_t workers) {
    for (std::size_t i = 0; i < workers; ++i) threads_.emplace_back([this] { work(); });
  }
  ~RenderPool() {
    {
      std::lock_guard lock(m_);
      stop_ = true;
    }
    wake_.notify_all();
    for (auto& t : threads_) t.join();
  }
  RenderPool(const RenderPool&) = delete;
  RenderPool& operator=(const RenderPool&) = delete;

  void run(std::size_t count, const std::function<void(std::size_t)>& job) {
    if (threads_.empty() || count < 2) {
      for (std::size_t i = 0; i < count; ++i) job(i);
      return;
    }
    {
      std::lock_guard lock(m_);
      job_ = &job;
      count_ = count;
      next_ = 0;
      unfinished_ = count;
      ++generation_;
    }
    wake_.notify_all();
    drain();
    std::unique_lock lock(m_);
    done_.wait(lock, [this] { return unfinished_ == 0; });
    job_ = nullptr;
  }

 private:
  void drain() {
    for (;;) {
      const std::function<void(std::size_t)>* job;
      std::size_t i;
      {
        std::lock_guard lock(m_);
        if (next_ >= count_) return;
        i = next_++;
        job = job_;
      }
      (*job)(i);
      std::lock_guard lock(m_);
      if (--unfinished_ == 0) done_.notify_all();
    }
  }
  void work() {
    std::uint64_t seen = 0;
    for (;;) {
      {
        std::unique_lock lock(m_);
        wake_.wait(lock, [&] { return stop_ || generation_ != seen; });
        if (stop_) return;
        seen = generation_;
      }
      drain();
    }
  }

  std::mutex m_;
  std::condition_variable wake_, done_;
  const std::function<void(std::size_t)>* job_ = nullptr;
  std::size_t count_ = 0, next_ = 0, unfinished_ = 0;
  std::uint64_t generation_ = 0;
  bool stop_ = false;
  std::vector<std::thread> threads_;  // last: started after the state above exists
};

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
  // render_lines' buffers of expected electrons, one per unit (reused).
  std::vector<std::vector<double>> expected;
  std::unique_ptr<RenderPool> pool;  // started at the first render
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

  const auto& ccd = sensor.ccd;
  const std::size_t units = sensor.size();
  RenderedLines out;
  out.lines.assign(units, std::vector<std::uint16_t>(static_cast<std::size_t>(ccd.raw_elements)));
  impl_->expected.resize(units);
  std::vector<char> saturated(units, 0);
  // One job per unit, each on its own buffers and noise stream.
  auto render_unit = [&](std::size_t u) {
    const solver::Tcd1304Electronics& el = impl_->unit_electronics[u];
    std::vector<double>& e = impl_->expected[u];  // reused: no allocation per line
    e.resize(static_cast<std::size_t>(ccd.effective_pixels));
    solver::expected_electrons(sensor.units[u], ccd, emitters, rc, el, impl_->fixed_patterns[u], e);
    for (const auto& s : impl_->stray) {
      if (s.unit != u || s.sigma_px <= 0) continue;
      for (int j = 0; j < ccd.effective_pixels; ++j) {
        const double z = (j - s.center_px) / s.sigma_px;
        e[j] += s.peak_e_per_px_per_s * rc.integration_s * std::exp(-0.5 * z * z);
      }
    }
    std::mt19937_64 rng(stream_seed(config_.seed, kCcdUnitStream + u, n));
    solver::render_raw_line_from_expected(e, ccd, rc, el, rng, out.lines[u]);
    for (double v : e)
      if (v >= el.full_well_e) {
        saturated[u] = 1;
        break;
      }
  };
  if (!impl_->pool) {
    const std::size_t cores = std::max(1u, std::thread::hardware_concurrency());
    const std::size_t threads =
        std::min(units, config_.render_threads > 0 ? config_.render_threads : cores);
    impl_->pool = std::make_unique<RenderPool>(threads > 0 ? threads - 1 : 0);
  }
  impl_->pool->run(units, render_unit);
  out.saturated = std::any_of(saturated.begin(), saturated.end(), [](char c) { return c != 0; });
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

// ------------------------------------------------------ state snapshot ----

namespace {

constexpr std::uint32_t kStateMagic = 0x57535059;  // "YPSW", little-endian

// Little-endian writer/reader of the snapshot; doubles by their bit pattern
// (exact round trip, NaN included).
struct StateWriter {
  std::vector<std::uint8_t> out;
  void u64(std::uint64_t v) {
    for (int i = 0; i < 8; ++i) out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  void u32(std::uint32_t v) {
    for (int i = 0; i < 4; ++i) out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  void u8(std::uint8_t v) { out.push_back(v); }
  void b(bool v) { u8(v ? 1 : 0); }
  void i64(std::int64_t v) { u64(static_cast<std::uint64_t>(v)); }
  void f64(double v) { u64(std::bit_cast<std::uint64_t>(v)); }
  void vec3(const Vec3& v) {
    for (int i = 0; i < 3; ++i) f64(v[i]);
  }
};

struct StateReader {
  std::span<const std::uint8_t> in;
  std::size_t pos = 0;
  bool ok = true;
  bool take(std::size_t n) {
    if (!ok || in.size() - pos < n) ok = false;
    return ok;
  }
  std::uint64_t u64() {
    if (!take(8)) return 0;
    std::uint64_t v = 0;
    for (int i = 0; i < 8; ++i) v |= std::uint64_t(in[pos++]) << (8 * i);
    return v;
  }
  std::uint32_t u32() {
    if (!take(4)) return 0;
    std::uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v |= std::uint32_t(in[pos++]) << (8 * i);
    return v;
  }
  std::uint8_t u8() { return take(1) ? in[pos++] : 0; }
  bool b() {
    const std::uint8_t v = u8();
    if (v > 1) ok = false;
    return v == 1;
  }
  std::int64_t i64() { return static_cast<std::int64_t>(u64()); }
  double f64() { return std::bit_cast<double>(u64()); }
  Vec3 vec3() {
    Vec3 v;
    for (int i = 0; i < 3; ++i) v[i] = f64();
    return v;
  }
  // A count of elements of at least `min_bytes` each that must fit in the rest.
  std::size_t count(std::size_t min_bytes) {
    const std::uint32_t n = u32();
    if (ok && static_cast<std::size_t>(n) * min_bytes > in.size() - pos) ok = false;
    return ok ? n : 0;
  }
};

// What a snapshot must match: the parts of the config its layout depends on.
std::uint64_t config_fingerprint(const SimWorldConfig& c) {
  std::uint64_t h = mix(c.seed);
  for (AxisKind a : c.stage.axes) h = mix(h ^ static_cast<std::uint64_t>(index_of(a)));
  h = mix(h ^ c.leds.size());
  h = mix(h ^ c.sensor_as_built.size());
  // And a few of its numbers, so that another world of the same shape is
  // told apart too (LED survey, true mount and base).
  auto add = [&h](const Vec3& v) {
    for (int i = 0; i < 3; ++i) h = mix(h ^ std::bit_cast<std::uint64_t>(v[i]));
  };
  for (const auto& l : c.leds) add(l.position_world_mm);
  add(c.T_flange_body.t);
  add(c.T_world_base.t);
  return h;
}

}  // namespace

std::vector<std::uint8_t> SimWorld::save_state() {
  std::lock_guard lock(mu_);
  const Impl& m = *impl_;
  StateWriter w;
  w.u32(kStateMagic);
  w.u32(kStateVersion);
  w.u64(config_fingerprint(config_));
  w.i64(clock_.now().count());  // the reading every time below refers to
  w.b(m.enabled);
  w.u64(m.moves);
  w.u64(m.renders);
  w.u32(static_cast<std::uint32_t>(m.axes.size()));
  for (const AxisState& s : m.axes) {
    w.u8(static_cast<std::uint8_t>(index_of(s.axis)));
    w.u32(static_cast<std::uint32_t>(s.pieces.size()));
    for (const Piece& pc : s.pieces) {
      w.f64(pc.t0);
      w.f64(pc.p0);
      w.f64(pc.v0);
      w.f64(pc.a);
      w.f64(pc.dur);
    }
    w.f64(s.rest_pos);
    w.f64(s.end_time);
    w.f64(s.ring_amp);
    w.f64(s.settled_time);
    w.f64(s.repeat_offset);
    w.b(s.homed);
    w.b(s.homing);
    w.b(s.stall_armed);
    w.b(s.stall_time.has_value());
    w.f64(s.stall_time.value_or(0));
    w.f64(s.stall_pos);
    w.b(s.pending_alarm.has_value());
    w.f64(s.pending_alarm ? s.pending_alarm->first : 0);
    w.u32(s.pending_alarm ? s.pending_alarm->second : 0);
    w.u32(s.alarm);
    w.b(s.alarm_cause_active);
  }
  w.u32(static_cast<std::uint32_t>(m.led_on.size()));
  for (std::size_t i = 0; i < m.led_on.size(); ++i) {
    w.b(m.led_on[i]);
    w.u8(static_cast<std::uint8_t>(m.led_fault[i].kind));
    w.f64(m.led_fault[i].weak_factor);
    w.f64(m.led_fault[i].flicker_off_probability);
  }
  w.f64(m.ambient);
  w.u32(static_cast<std::uint32_t>(m.stray.size()));
  for (const StrayLight& s : m.stray) {
    w.u64(s.unit);
    w.f64(s.center_px);
    w.f64(s.sigma_px);
    w.f64(s.peak_e_per_px_per_s);
  }
  w.u32(static_cast<std::uint32_t>(m.mirrors.size()));
  for (const MirrorReflection& r : m.mirrors) {
    w.u64(r.led);
    w.vec3(r.plane_point_world_mm);
    w.vec3(r.plane_normal_world);
    w.f64(r.relative_intensity);
  }
  w.b(m.lens_ghost.has_value());
  const solver::Reflection ghost = m.lens_ghost.value_or(solver::Reflection{});
  w.f64(ghost.fraction);
  w.f64(ghost.shift_px);
  w.f64(ghost.extra_sigma_px);
  w.i64(m.drops_pending);
  w.b(m.stage_timeout);
  w.b(m.led_timeout);
  w.b(m.ccd_timeout);
  return std::move(w.out);
}

Result<void> SimWorld::restore_state(std::span<const std::uint8_t> state) {
  auto bad = [](const std::string& why) -> Result<void> {
    return fail(Error{ErrorCode::kInvalidArgument, "sim world state: " + why, false, "sim world",
                      "restore_state"});
  };
  StateReader r{state};
  if (r.u32() != kStateMagic || !r.ok) return bad("not a sim world snapshot");
  if (const std::uint32_t v = r.u32(); v != kStateVersion)
    return bad("snapshot version " + std::to_string(v) + ", this build reads version " +
               std::to_string(kStateVersion));
  if (r.u64() != config_fingerprint(config_))
    return bad("the snapshot is of another world (seed, axes, LEDs or units differ)");
  const std::int64_t saved_ns = r.i64();

  std::lock_guard lock(mu_);
  // Every time moves with the clock: the same distance from now as from the
  // reading at save (and unchanged, bit for bit, when the clock shows it).
  const std::int64_t now_ns = clock_.now().count();
  const double shift =
      now_ns == saved_ns ? 0.0 : seconds(Nanoseconds(now_ns)) - seconds(Nanoseconds(saved_ns));
  auto shifted = [&](double t) { return shift == 0.0 ? t : t + shift; };

  Impl m;  // the parsed state; copied into impl_ only when all of it parsed
  m.enabled = r.b();
  m.moves = r.u64();
  m.renders = r.u64();
  const std::size_t n_axes = r.count(1);
  if (r.ok && n_axes != config_.stage.axes.size()) return bad("axis count differs");
  for (std::size_t i = 0; i < n_axes && r.ok; ++i) {
    AxisState s;
    s.axis = config_.stage.axes[i];
    s.dyn = config_.stage.dynamics[s.axis];
    if (r.u8() != static_cast<std::uint8_t>(index_of(s.axis))) return bad("axis order differs");
    const std::size_t n_pieces = r.count(40);
    for (std::size_t k = 0; k < n_pieces && r.ok; ++k) {
      Piece pc{};
      pc.t0 = shifted(r.f64());
      pc.p0 = r.f64();
      pc.v0 = r.f64();
      pc.a = r.f64();
      pc.dur = r.f64();
      s.pieces.push_back(pc);
    }
    s.rest_pos = r.f64();
    s.end_time = shifted(r.f64());
    s.ring_amp = r.f64();
    s.settled_time = shifted(r.f64());
    s.repeat_offset = r.f64();
    s.homed = r.b();
    s.homing = r.b();
    s.stall_armed = r.b();
    const bool stalled = r.b();
    const double stall_time = shifted(r.f64());
    if (stalled) s.stall_time = stall_time;
    s.stall_pos = r.f64();
    const bool pending = r.b();
    const double due = shifted(r.f64());
    const std::uint32_t code = r.u32();
    if (pending) s.pending_alarm = {due, code};
    s.alarm = r.u32();
    s.alarm_cause_active = r.b();
    m.axes.push_back(std::move(s));
  }
  const std::size_t n_leds = r.count(18);
  if (r.ok && n_leds != config_.leds.size()) return bad("LED count differs");
  for (std::size_t i = 0; i < n_leds && r.ok; ++i) {
    m.led_on.push_back(r.b());
    LedFault f;
    const std::uint8_t kind = r.u8();
    if (kind > static_cast<std::uint8_t>(LedFaultKind::kFlickering)) return bad("LED fault kind");
    f.kind = static_cast<LedFaultKind>(kind);
    f.weak_factor = r.f64();
    f.flicker_off_probability = r.f64();
    m.led_fault.push_back(f);
  }
  m.ambient = r.f64();
  const std::size_t n_stray = r.count(32);
  for (std::size_t i = 0; i < n_stray && r.ok; ++i) {
    StrayLight s;
    s.unit = r.u64();
    s.center_px = r.f64();
    s.sigma_px = r.f64();
    s.peak_e_per_px_per_s = r.f64();
    m.stray.push_back(s);
  }
  const std::size_t n_mirrors = r.count(64);
  for (std::size_t i = 0; i < n_mirrors && r.ok; ++i) {
    MirrorReflection mr;
    mr.led = r.u64();
    mr.plane_point_world_mm = r.vec3();
    mr.plane_normal_world = r.vec3();
    mr.relative_intensity = r.f64();
    m.mirrors.push_back(mr);
  }
  const bool has_ghost = r.b();
  solver::Reflection ghost;
  ghost.fraction = r.f64();
  ghost.shift_px = r.f64();
  ghost.extra_sigma_px = r.f64();
  if (has_ghost) m.lens_ghost = ghost;
  const std::int64_t drops = r.i64();
  if (drops < 0 || drops > std::numeric_limits<int>::max()) r.ok = false;
  m.drops_pending = static_cast<int>(drops);
  m.stage_timeout = r.b();
  m.led_timeout = r.b();
  m.ccd_timeout = r.b();
  if (!r.ok) return bad("truncated or corrupt snapshot");
  if (r.pos != state.size()) return bad("trailing bytes after the snapshot");
  // Field by field: members of Impl that are not state (caches) stay.
  Impl& dst = *impl_;
  dst.axes = std::move(m.axes);
  dst.enabled = m.enabled;
  dst.moves = m.moves;
  dst.renders = m.renders;
  dst.led_on = std::move(m.led_on);
  dst.led_fault = std::move(m.led_fault);
  dst.ambient = m.ambient;
  dst.stray = std::move(m.stray);
  dst.mirrors = std::move(m.mirrors);
  dst.lens_ghost = m.lens_ghost;
  dst.drops_pending = m.drops_pending;
  dst.stage_timeout = m.stage_timeout;
  dst.led_timeout = m.led_timeout;
  dst.ccd_timeout = m.ccd_timeout;
  return {};
}

}  // namespace ypsrig::drivers::sim
