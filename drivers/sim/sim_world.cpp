// SimWorld: construction, LEDs and the truth (the rest: sim_world_impl.hpp).
#include "sim_world_impl.hpp"

#include <algorithm>
#include <stdexcept>

namespace ypsrig::drivers::sim {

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
    s.rest_pos = config_.stage.power_on[a];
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

SimWorld::~SimWorld() {
  // A render still running reads the world, a worker may be drawing noise
  // into it: the pool goes first, after the render.
  if (!impl_->pool) return;
  Impl& m = *impl_;
  if (m.render_busy) m.pool->help_until([&m] { return m.render_unfinished == 0; });
  m.pool.reset();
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

// ---------------------------------------------------------------- truth ----

StagePose SimWorld::true_axis_positions() {
  std::lock_guard lock(mu_);
  const double t = seconds(clock_.now());
  impl_->update(t);
  StagePose q;
  for (const auto& s : impl_->axes) q[s.axis] = s.motor(t) + s.repeat_offset;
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

}  // namespace ypsrig::drivers::sim
