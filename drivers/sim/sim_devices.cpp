#include "ypsrig/drivers/sim/sim_devices.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace ypsrig::drivers::sim {

namespace {

Error timeout_error(const std::string& device, const char* call) {
  return Error{ErrorCode::kTimeout,
               "no answer within " + std::to_string(kSimDeviceTimeout.count() / 1000000) + " ms",
               true, device, call};
}

bool configured_or_active(LifecycleState s) {
  return s == LifecycleState::kConfigured || s == LifecycleState::kActive;
}

}  // namespace

// ---------------------------------------------------------------- stage ----

SimStage::SimStage(SimWorld& world) : world_(world) {}

Result<void> SimStage::require(LifecycleState s, const char* call) const {
  if (state() == s) return {};
  return fail(state_error(name(), call, state(), to_string(s)));
}

Result<void> SimStage::answer() {
  if (!world_.stage_timeout()) return {};
  world_.clock().sleep_for(kSimDeviceTimeout);
  return fail(timeout_error(name(), "stage"));
}

// The stage answers (or times out) where the drive would see I/O.
Result<void> SimStage::on_configure() {
  return answer();
}

Result<void> SimStage::on_activate() {
  if (auto a = answer(); !a) return a;
  world_.stage_enable(true);
  return {};
}

Result<void> SimStage::on_deactivate() {
  if (auto a = answer(); !a) return a;
  world_.stage_enable(false);  // decelerates, then holds disabled
  return {};
}

Result<void> SimStage::on_cleanup() {
  return {};
}

const std::vector<AxisKind>& SimStage::axes() const {
  return world_.config().stage.axes;
}
const SoftLimits& SimStage::soft_limits() const {
  return world_.config().stage.soft_limits;
}

Result<StageStatus> SimStage::poll() {
  if (!configured_or_active(state()))
    return fail(state_error(name(), "poll", state(), "configured or active"));
  if (auto a = answer(); !a) return fail(a.error());
  return world_.stage_status();
}

Result<void> SimStage::home() {
  if (auto r = require(LifecycleState::kActive, "home"); !r) return r;
  if (auto a = answer(); !a) return a;
  return world_.stage_home();
}

std::optional<StagePose> SimStage::home_position() const { return world_.config().stage.home; }

Result<void> SimStage::ready_to_move(const char* call, const Result<void>& valid) {
  if (auto r = require(LifecycleState::kActive, call); !r) return r;
  if (!valid) return valid;
  if (auto a = answer(); !a) return a;
  if (!world_.stage_status().homed())
    return fail(Error{ErrorCode::kState, "the stage is not homed (home() first)", false, name(),
                      call});
  return {};
}

Result<void> SimStage::move_to(const StagePose& target) {
  if (auto r = ready_to_move("move_to", validate_target(name(), target, axes(), soft_limits())); !r)
    return r;
  return world_.stage_move(target);
}

Result<void> SimStage::follow(const StageTrajectory& path) {
  if (auto r = ready_to_move("follow", validate_trajectory(name(), path, axes(), soft_limits()));
      !r)
    return r;
  return world_.stage_follow(path);
}

Result<void> SimStage::stop() {
  if (auto r = require(LifecycleState::kActive, "stop"); !r) return r;
  if (auto a = answer(); !a) return a;
  world_.stage_stop();
  return {};
}

Result<void> SimStage::quick_stop() {
  if (!configured_or_active(state()))
    return fail(state_error(name(), "quick_stop", state(), "configured or active"));
  if (auto a = answer(); !a) return a;
  world_.stage_quick_stop();
  return {};
}

Result<void> SimStage::reset_alarm() {
  if (auto r = require(LifecycleState::kActive, "reset_alarm"); !r) return r;
  if (auto a = answer(); !a) return a;
  return world_.stage_reset_alarm();
}

// ----------------------------------------------------------------- LEDs ----

SimLedBank::SimLedBank(SimWorld& world) : world_(world) {
  for (const auto& l : world_.config().leds) names_.push_back(l.name);
}

Result<void> SimLedBank::answer() {
  if (!world_.led_timeout()) return {};
  world_.clock().sleep_for(kSimDeviceTimeout);
  return fail(timeout_error(name(), "leds"));
}

Result<void> SimLedBank::on_configure() {
  return answer();
}

Result<void> SimLedBank::on_activate() {
  return answer();
}

Result<void> SimLedBank::on_deactivate() {
  if (auto a = answer(); !a) return a;
  world_.all_leds_off();
  return {};
}

Result<void> SimLedBank::on_cleanup() {
  return {};
}

Result<void> SimLedBank::set_only(std::size_t index) {
  if (state() != LifecycleState::kActive)
    return fail(state_error(name(), "set_only", state(), "active"));
  if (index >= size())
    return fail(Error{ErrorCode::kInvalidArgument,
                      "LED index " + std::to_string(index) + " out of range (the bank has " +
                          std::to_string(size()) + ")",
                      false, name(), "set_only"});
  if (auto a = answer(); !a) return a;
  world_.all_leds_off();
  world_.set_led(index, true);
  return {};
}

Result<void> SimLedBank::all_off() {
  if (state() != LifecycleState::kActive)
    return fail(state_error(name(), "all_off", state(), "active"));
  if (auto a = answer(); !a) return a;
  world_.all_leds_off();
  return {};
}

Result<std::vector<bool>> SimLedBank::read_states() {
  if (!configured_or_active(state()))
    return fail(state_error(name(), "read_states", state(), "configured or active"));
  if (auto a = answer(); !a) return fail(a.error());
  return world_.led_states();
}

// ------------------------------------------------------------------ CCD ----

SimCcdArray::SimCcdArray(SimWorld& world) : world_(world) {}

std::size_t SimCcdArray::unit_count() const {
  return world_.config().sensor_as_built.size();
}
const solver::CcdGeometry& SimCcdArray::geometry() const {
  return world_.config().sensor_as_built.ccd;
}
std::uint16_t SimCcdArray::full_scale() const {
  return static_cast<std::uint16_t>(world_.config().optics.electronics.adc_max());
}

Result<void> SimCcdArray::set_integration_time(Microseconds t) {
  if (!configured_or_active(state()))
    return fail(state_error(name(), "set_integration_time", state(), "configured or active"));
  const IntegrationLimits lim = integration_limits();
  if (t < lim.min || t > lim.max)
    return fail(Error{ErrorCode::kInvalidArgument,
                      "integration time " + std::to_string(t.count()) + " us outside [" +
                          std::to_string(lim.min.count()) + ", " + std::to_string(lim.max.count()) +
                          "] us",
                      false, name(), "integration_time"});
  integration_ = t;
  return {};
}

SimCcdArray::~SimCcdArray() {
  if (capture_begun()) (void)finish_capture();
}

Result<LineSet> SimCcdArray::capture(Nanoseconds timeout) {
  if (auto r = begin_capture(timeout); !r) return fail(r.error());
  return finish_capture();
}

// One exposure of a capture begun at `start`: integration from now, unless
// the board cannot deliver a set within `timeout` of `start` (then the whole
// timeout passes and kTimeout, retryable).
Result<void> SimCcdArray::expose(Nanoseconds start, Nanoseconds timeout) {
  Clock& clock = world_.clock();
  const Nanoseconds frame = Nanoseconds(integration_) + world_.readout_time();
  if (world_.ccd_timeout() || clock.now() - start + frame > timeout) {
    clock.sleep_for(timeout - (clock.now() - start));
    return fail(
        Error{ErrorCode::kTimeout,
              "no complete line set within " + std::to_string(timeout.count() / 1000) + " us",
              true, name(), "capture"});
  }
  clock.sleep_for(Nanoseconds(integration_));
  end_of_integration_ = clock.now();
  return {};
}

Result<void> SimCcdArray::on_begin_capture(Nanoseconds timeout) {
  begun_at_ = world_.clock().now();
  // Integration starts now (after the call); the lines render from its end
  // while the caller computes, and are read out after it.
  if (auto r = expose(begun_at_, timeout); !r) return r;
  world_.start_render(integration_, end_of_integration_);
  return {};
}

Result<LineSet> SimCcdArray::on_finish_capture(Nanoseconds timeout) {
  RenderedLines r = world_.collect_render();
  for (;;) {
    world_.clock().sleep_for(world_.readout_time());
    const std::uint64_t seq = sequence_++;
    if (!world_.consume_dropped_frame()) {
      LineSet s;
      s.sequence = seq;
      s.timestamp = end_of_integration_ + world_.config().optics.timestamp_skew;
      s.integration = integration_;
      if (r.saturated) s.flags |= kLineSetSaturated;
      if (delivered_any_ && seq != last_delivered_ + 1) s.flags |= kLineSetSequenceGap;
      s.lines = std::move(r.lines);
      last_delivered_ = seq;
      delivered_any_ = true;
      return s;
    }
    // Lost in transport (the board counted it): the next set, in the time left.
    if (auto e = expose(begun_at_, timeout); !e) return fail(e.error());
    r = world_.render_lines(integration_, end_of_integration_);
  }
}

}  // namespace ypsrig::drivers::sim
