#include "ypsrig/rig/engine/measurement_path.hpp"

#include <fmt/format.h>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numeric>

#include "executor_support.hpp"
#include "ypsrig/rig/journal/run_models.hpp"
#include "ypsrig/solver/fov.hpp"
#include "ypsrig/solver/tour.hpp"

namespace ypsrig::rig::engine {

using namespace detail;

solver::Rigid RigModel::T_world_body(const drivers::StagePose& q) const {
  return T_world_base * kinematics.T_base_flange(q) * T_flange_body;
}

HardwareExecutor::HardwareExecutor(Devices devices, RigModel model, PathOptions options)
    : dev_(devices), model_(std::move(model)), opt_(std::move(options)) {}

Result<void> HardwareExecutor::bring_up() {
  for (drivers::Device* d :
       {static_cast<drivers::Device*>(&dev_.stage), static_cast<drivers::Device*>(&dev_.leds),
        static_cast<drivers::Device*>(&dev_.ccd)}) {
    if (d->state() == drivers::LifecycleState::kUnconfigured)
      if (auto r = d->configure(); !r) return r;
    if (d->state() == drivers::LifecycleState::kConfigured)
      if (auto r = d->activate(); !r) return r;
  }
  return {};
}

procedure::StageEnvelope HardwareExecutor::envelope() const {
  procedure::StageEnvelope env;
  const auto& limits = dev_.stage.soft_limits();
  for (drivers::AxisKind a : dev_.stage.axes()) {
    const auto& r = limits.range[a];
    env.soft_limits[static_cast<std::size_t>(drivers::index_of(a))] =
        r ? std::pair{r->min, r->max} : std::pair{-1e12, 1e12};
  }
  env.visible_leds = [this](const drivers::StagePose& t) {
    return static_cast<int>(
        solver::visible_leds(model_.sensor, model_.T_world_body(t), model_.leds_world_mm).size());
  };
  return env;
}

void HardwareExecutor::safe_state() noexcept {
  try {
    if (dev_.leds.state() == drivers::LifecycleState::kActive) (void)dev_.leds.all_off();
    // The stop goes out whatever a status read says: after a fault the
    // status may be stale (a lost reply, a drive that stopped answering
    // mid-move), and an idle drive ignores a stop.
    if (dev_.stage.state() != drivers::LifecycleState::kUnconfigured) {
      stop_sent_ = true;
      (void)dev_.stage.quick_stop();
    }
  } catch (...) {
    // The safe state is best effort by nature; the devices' own deactivate()
    // (called by their owner) repeats it.
  }
}

Result<std::vector<double>> HardwareExecutor::execute(StepContext& ctx) {
  auto r = execute_step(ctx);
  // Faults the devices recovered from by themselves (a late Modbus reply
  // resynchronised and re-sent) reach the run's log, hence the record.
  for (drivers::Device* d :
       {static_cast<drivers::Device*>(&dev_.stage), static_cast<drivers::Device*>(&dev_.leds),
        static_cast<drivers::Device*>(&dev_.ccd)})
    for (const std::string& line : d->take_recovered_faults())
      if (auto j = ctx.log(LogLevel::kWarning, "recovered fault: " + line); !j && r)
        return fail(j.error());
  return r;
}

Result<std::vector<double>> HardwareExecutor::execute_step(StepContext& ctx) {
  const auto& body = ctx.step.body;
  if (const auto* h = std::get_if<procedure::HomeStep>(&body)) {
    if (auto r = home(ctx, *h); !r) return fail(r.error());
    return std::vector<double>{};
  }
  if (const auto* l = std::get_if<procedure::LedsStep>(&body)) {
    if (auto r = leds(ctx, *l); !r) return fail(r.error());
    return std::vector<double>{};
  }
  if (const auto* m = std::get_if<procedure::MeasureStep>(&body)) return measure(ctx, *m);
  if (const auto* c = std::get_if<procedure::CheckStep>(&body)) return check(ctx, *c);
  if (const auto* t = std::get_if<procedure::TrackStep>(&body)) return track(ctx, *t);
  if (const auto* r = std::get_if<procedure::RegisterStep>(&body)) return register_xy(ctx, *r);
  if (const auto* c = std::get_if<procedure::CalibrateStep>(&body)) return calibrate(ctx, *c);
  if (const auto* v = std::get_if<procedure::SurveyStep>(&body)) return survey(ctx, *v);
  return fail(
      Error{ErrorCode::kState,
            fmt::format("'{}' steps are not available in this version of ypsrig", ctx.step.kind()),
            false, "", ctx.step.name});
}

Result<void> HardwareExecutor::rest_after_stop(StepContext& ctx) {
  if (!stop_sent_) return {};
  const drivers::Nanoseconds deadline = dev_.clock.now() + opt_.settle_timeout;
  for (;;) {
    if (auto e = ctx.interruption()) return fail(std::move(*e));
    auto st = dev_.stage.poll();
    if (!st) return fail(with_step(st.error(), ctx.step.name));
    if (st->motion == drivers::MotionState::kIdle) break;
    if (dev_.clock.now() >= deadline)
      return fail(Error{ErrorCode::kTimeout,
                        std::string("the stage did not come to rest after the stop (") +
                            drivers::to_string(st->motion) + ")",
                        true, dev_.stage.name(), ctx.step.name});
    dev_.clock.sleep_for(kSettlePoll);
  }
  stop_sent_ = false;
  return {};
}

// Steps 2-4 of the measurement path at one target: move, settle, dark set,
// flash each predicted LED, find the line images.
Result<HardwareExecutor::Acquired> HardwareExecutor::acquire(StepContext& ctx,
                                                             const drivers::StagePose& target,
                                                             bool keep_raw, bool moving) {
  const auto& ccd = dev_.ccd.geometry();
  const std::size_t units = model_.sensor.size();
  Acquired a;
  ctx.activity(ActivityKind::kMoving);
  if (!moving) {
    if (auto r = rest_after_stop(ctx); !r) return fail(r.error());
    if (auto r = dev_.stage.move_to(target); !r) return fail(with_step(r.error(), ctx.step.name));
  }
  auto st = drivers::wait_until_settled(dev_.stage, dev_.clock, opt_.settle_timeout, kSettlePoll,
                                        [&ctx] { return ctx.interruption(); });
  if (!st) return fail(with_step(st.error(), ctx.step.name));
  a.actual = st->actual;
  a.T_model = model_.T_world_body(st->actual);
  auto& rec = a.record;
  rec.step = ctx.step.name;
  rec.attempt = ctx.attempt;
  rec.commanded = target;
  rec.actual = st->actual;
  rec.truth = pose_values(a.T_model);
  rec.t_ns = dev_.clock.now().count();
  rec.solved.fill(kNaN);

  // Pipelined: LED k+1 integrates and reads out while LED k's lines are
  // searched (and LED 0's while the dark references are prepared). The
  // devices see the same calls in the same order as one LED at a time.
  auto dark_set = capture_dark_set(ctx, dev_, opt_);
  if (!dark_set) return fail(dark_set.error());
  const std::vector<std::size_t> leds =
      solver::visible_leds(model_.sensor, a.T_model, model_.leds_world_mm);
  LitCapture flash(dev_, opt_);
  auto begin = [&](std::size_t k) -> Result<void> {
    if (auto e = ctx.interruption()) return fail(*e);
    return flash.begin(ctx, leds[k]);
  };
  if (!leds.empty())
    if (auto r = begin(0); !r) return fail(r.error());
  if (keep_raw)
    for (std::size_t u = 0; u < dark_set->lines.size(); ++u)
      rec.raw_lines.push_back({-1, int(u), dark_set->lines[u]});
  auto dark = prepare_dark(std::move(*dark_set), ccd);
  if (!dark) return fail(dark.error());
  solver::LineScratch scratch(ccd);
  for (std::size_t k = 0; k < leds.size(); ++k) {
    const std::size_t led = leds[k];
    auto set = flash.finish();
    if (!set) return fail(set.error());
    if (k + 1 < leds.size())
      if (auto r = begin(k + 1); !r) return fail(r.error());
    auto flash_k = find_lines(std::move(*set), dev_, opt_, *dark, units, scratch);
    if (!flash_k) return fail(flash_k.error());
    solver::LedObservation o;
    o.p_world_mm = model_.leds_world_mm[led];
    o.y_mm.assign(units, std::nullopt);
    for (std::size_t u = 0; u < flash_k->peaks.size(); ++u) {
      const auto& pk = flash_k->peaks[u];
      const bool ok = pk.status == solver::PeakStatus::kOk;
      rec.observations.push_back(
          {int(led), int(u), ok ? pk.u_px : kNaN, solver::to_string(pk.status)});
      if (ok) o.y_mm[u] = ccd.y_from_u(pk.u_px);
      if (keep_raw) rec.raw_lines.push_back({int(led), int(u), std::move(flash_k->set.lines[u])});
    }
    a.seen += flash_k->complete ? 1 : 0;
    a.complete.push_back(flash_k->complete);
    a.leds.push_back(led);
    a.obs.push_back(std::move(o));
  }
  return a;
}

Result<HardwareExecutor::Acquired> HardwareExecutor::acquire_or_replay(
    StepContext& ctx, const drivers::StagePose& target, bool keep_raw, std::int64_t index,
    bool moving) {
  last_target_ = target;
  const auto it = replay_.find({ctx.step.name, ctx.attempt});
  if (it == replay_.end() || index < 0 || index >= static_cast<std::int64_t>(it->second.size()) ||
      it->second[static_cast<std::size_t>(index)].index != index)
    return acquire(ctx, target, keep_raw, moving);
  const journal::PoseRecord& r = it->second[static_cast<std::size_t>(index)];
  const auto& ccd = dev_.ccd.geometry();
  const std::size_t units = model_.sensor.size();
  Acquired a;
  a.actual = r.actual;
  a.T_model = model_.T_world_body(a.actual);
  a.record = r;
  a.record.truth = pose_values(a.T_model);
  a.record.solved.fill(kNaN);
  a.record.status.clear();
  const std::string ok = solver::to_string(solver::PeakStatus::kOk);
  std::vector<int> good;  // units read, per LED
  for (const auto& o : r.observations) {
    const auto led = static_cast<std::size_t>(o.led);
    auto pos = std::find(a.leds.begin(), a.leds.end(), led);
    if (pos == a.leds.end()) {
      a.leds.push_back(led);
      solver::LedObservation lo;
      lo.p_world_mm = model_.leds_world_mm.at(led);
      lo.y_mm.assign(units, std::nullopt);
      a.obs.push_back(std::move(lo));
      good.push_back(0);
      pos = a.leds.end() - 1;
    }
    const auto k = static_cast<std::size_t>(pos - a.leds.begin());
    if (o.status == ok && o.unit >= 0 && static_cast<std::size_t>(o.unit) < units) {
      a.obs[k].y_mm[static_cast<std::size_t>(o.unit)] = ccd.y_from_u(o.u_px);
      ++good[k];
    }
  }
  for (int g : good) {
    a.complete.push_back(static_cast<std::size_t>(g) == units);
    a.seen += a.complete.back() ? 1 : 0;
  }
  a.replayed = true;
  ++replayed_;
  // The last journaled pose of this attempt: the rig back to where it was
  // when that pose was committed, before anything touches a device again.
  const auto next = static_cast<std::size_t>(index) + 1;
  const bool last =
      next >= it->second.size() || it->second[next].index != static_cast<std::int64_t>(next);
  if (last && state_) {
    if (r.rig_state.empty()) {
      ++restore_skipped_;
    } else if (auto rs = state_->restore_state(r.rig_state); !rs) {
      Error e = rs.error();
      e.message = fmt::format("cannot re-establish the rig state of journaled pose {}: {}", index,
                              e.message);
      return fail(with_step(e, ctx.step.name));
    } else {
      ++restored_;
    }
  }
  return a;
}

Result<HardwareExecutor::Visits> HardwareExecutor::plan_visits(
    StepContext& ctx, const std::vector<procedure::PlannedPose>& plan, bool as_written,
    int repeat) {
  Visits v;
  v.started = dev_.clock.now();
  v.replayed_before = replayed_;
  v.order.resize(plan.size());
  std::iota(v.order.begin(), v.order.end(), std::size_t{0});
  StepTiming& t = v.timing;
  t.step = ctx.step.name;
  t.attempt = ctx.attempt;
  t.poses = plan.size() * static_cast<std::size_t>(repeat);
  // Line sets: the dark one and one per LED predicted visible, at every visit.
  const double frame_s =
      std::chrono::duration<double>(Nanoseconds(dev_.ccd.integration_time()) + model_.readout)
          .count();
  for (const auto& p : plan)
    t.capture_s +=
        frame_s * double(1 + solver::visible_leds(model_.sensor, model_.T_world_body(p.target),
                                                  model_.leds_world_mm)
                                 .size());
  t.capture_s *= repeat;
  if (model_.motion.axes.size() != kAllAxes.size() || plan.empty() ||
      plan.size() > kMaxOrderedPoses) {
    t.lower_bound_s = t.capture_s;
    return v;
  }
  drivers::StagePose start;
  if (last_target_) {
    start = *last_target_;
  } else {
    auto st = dev_.stage.poll();
    if (!st) return fail(with_step(st.error(), ctx.step.name));
    start = st->actual;
  }
  std::vector<std::vector<double>> poses;
  for (const auto& p : plan) poses.emplace_back(p.target.values.begin(), p.target.values.end());
  const solver::TourProblem problem{plan.size(), model_.motion.travel_matrix(start.values, poses)};
  if (!as_written) v.order = solver::order_tour(problem);
  t.ordered = !as_written;
  // Every pass after the first starts where the previous one ended; a
  // spanning tree of the poses bounds each from below.
  const solver::TourProblem poses_only{
      plan.size() - 1,
      model_.motion.travel_matrix(poses.front(), {poses.begin() + 1, poses.end()})};
  const double pass_bound = plan.size() > 1 ? solver::tour_lower_bound(poses_only) : 0.0;
  auto passes = [&](const std::vector<std::size_t>& order) {
    const double one = solver::path_cost(problem, order);
    const double back = problem.at(order.back() + 1, order.front() + 1);
    return one + double(repeat - 1) * (one - problem.at(0, order.front() + 1) + back);
  };
  std::vector<std::size_t> drawn(plan.size());
  std::iota(drawn.begin(), drawn.end(), std::size_t{0});
  t.drawn_travel_s = passes(drawn);
  t.planned_travel_s = passes(v.order);
  t.travel_bound_s = solver::tour_lower_bound(problem) + double(repeat - 1) * pass_bound;
  t.lower_bound_s = t.travel_bound_s + t.capture_s;
  std::string order;
  for (std::size_t k : v.order) order += (order.empty() ? "" : " ") + std::to_string(k);
  if (auto j =
          ctx.log(LogLevel::kInfo,
                  fmt::format("pose order ({}): {}; station time lower bound "
                              "{:.3f} s (travel + settle {:.3f} s, captures "
                              "{:.3f} s); travel {:.3f} s planned, {:.3f} s drawn",
                              as_written ? "as written" : "shortest travel", order, t.lower_bound_s,
                              t.travel_bound_s, t.capture_s, t.planned_travel_s, t.drawn_travel_s));
      !j)
    return fail(j.error());
  return v;
}

void HardwareExecutor::finish_visits(Visits& v) {
  v.timing.achieved_s = replayed_ != v.replayed_before
                            ? kNaN
                            : std::chrono::duration<double>(dev_.clock.now() - v.started).count();
  if (opt_.on_step_timing) opt_.on_step_timing(v.timing);
}

Result<void> HardwareExecutor::keep_state(Acquired& a) {
  if (!state_ || a.replayed) return {};
  auto token = state_->save_state();
  if (!token) return fail(token.error());
  a.record.rig_state = std::move(*token);
  return {};
}

Result<void> HardwareExecutor::visit_poses(StepContext& ctx,
                                           const std::vector<procedure::PlannedPose>& plan,
                                           bool as_written, int repeat, bool keep_raw,
                                           const AtPose& at_pose) {
  auto visits = plan_visits(ctx, plan, as_written, repeat);
  if (!visits) return fail(visits.error());
  const auto total = static_cast<std::int64_t>(plan.size()) * repeat;
  const std::size_t n = visits->order.size();
  PoseVisit v;
  v.index = -1;
  bool moving = false;  // the move to this visit's pose was started by the last one
  for (v.repeat = 0; v.repeat < repeat; ++v.repeat) {
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t pi = visits->order[k];
      ++v.index;
      if (v.index < ctx.first_pose) continue;
      if (auto e = ctx.interruption()) return fail(*e);
      v.plan_index = pi;
      v.position_error_mm.reset();
      v.attitude_error_deg.reset();
      auto a = acquire_or_replay(ctx, plan[pi].target, keep_raw, v.index, moving);
      if (!a) return fail(a.error());
      a->record.index = v.index;
      a->record.repeat = v.repeat;
      // The rig's state as the pose left it, before the next move changes it.
      if (ctx.journal)
        if (auto r = keep_state(*a); !r) return r;
      moving = false;
      const bool last = k + 1 == n && v.repeat + 1 == repeat;
      if (!a->replayed && !last) {
        const auto& next = plan[visits->order[(k + 1) % n]].target;
        if (auto r = dev_.stage.move_to(next); !r) return fail(with_step(r.error(), ctx.step.name));
        // One poll at once, as wait_until_settled would: a drive's busy edge
        // must be seen after its trigger (ModbusStage), and a short move can
        // be over before the solve and the commit are.
        if (auto st = dev_.stage.poll(); !st) return fail(with_step(st.error(), ctx.step.name));
        moving = true;
      }
      ctx.activity(ActivityKind::kSolving);
      if (auto r = at_pose(*a, v); !r) return r;
      // 7. Durable before the next pose is acquired (with the rig's state, for resume).
      if (ctx.journal)
        if (auto c = ctx.journal->commit_pose(ctx.run, a->record); !c) return fail(c.error());
      ctx.pose_done(v.index + 1, total, v.position_error_mm, v.attitude_error_deg);
    }
  }
  finish_visits(*visits);
  return {};
}

}  // namespace ypsrig::rig::engine
