// SimWorld's fault injection and the devices' "is anybody there" checks.
#include "sim_world_impl.hpp"

#include <algorithm>

namespace ypsrig::drivers::sim {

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
