#include "ypsrig/rig/engine/measurement_path.hpp"

#include <fmt/format.h>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>

#include <filesystem>

#include "ypsrig/rig/config/calibration_file.hpp"
#include "ypsrig/rig/config/csv.hpp"
#include "ypsrig/rig/engine/statistics.hpp"
#include "ypsrig/rig/journal/run_models.hpp"
#include "ypsrig/solver/fov.hpp"
#include "ypsrig/solver/pose.hpp"
#include "ypsrig/solver/reconstruction.hpp"
#include "ypsrig/solver/tour.hpp"

namespace ypsrig::rig::engine {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Stage polls while settling; a stop request is seen within one period.
constexpr drivers::Nanoseconds kSettlePoll = std::chrono::milliseconds(10);

journal::PoseValues pose_values(const solver::Rigid& T) {
  Eigen::Quaterniond q(T.R);
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  return {T.t.x(), T.t.y(), T.t.z(), q.w(), q.x(), q.y(), q.z()};
}

journal::AxisValues axis_values(const drivers::StagePose& q) {
  return {q.x_mm, q.y_mm, q.z_mm, q.yaw_rad, q.pitch_rad, q.roll_rad};
}

// One line set; a retryable capture error (no frame in time, a streak of
// corrupt frames) is retried up to opt.capture_retries times with the LEDs as
// they are, so one lost frame does not end a run. A disconnect is not
// retryable and ends the step at once.
Result<drivers::LineSet> capture_set(drivers::LinearCcdArray& ccd, const PathOptions& opt) {
  auto set = ccd.capture(opt.capture_timeout);
  for (int k = 0; k < opt.capture_retries && !set && set.error().retryable; ++k)
    set = ccd.capture(opt.capture_timeout);
  return set;
}

solver::LengthUncertainty in_degrees(solver::LengthUncertainty u) {
  const double k = 180.0 / M_PI;
  u.standard *= k;
  u.expanded *= k;
  for (auto& b : u.budget) b.standard *= k;
  return u;
}

Error with_step(Error e, const std::string& step) {
  if (e.where.empty()) e.where = "step " + step;
  return e;
}

}  // namespace

solver::Rigid RigModel::T_world_body(const drivers::StagePose& q) const {
  return T_world_base * kinematics.T_base_flange(q) * T_flange_body;
}

drivers::StagePose to_stage_pose(const procedure::StageTarget& t) {
  drivers::StagePose q;
  for (std::size_t i = 0; i < procedure::kAxisCount; ++i)
    q.set(static_cast<drivers::AxisKind>(i), t.q[i]);
  return q;
}

procedure::StageTarget to_target(const drivers::StagePose& q) {
  procedure::StageTarget t;
  for (std::size_t i = 0; i < procedure::kAxisCount; ++i)
    t.q[i] = q.get(static_cast<drivers::AxisKind>(i));
  return t;
}

// Per-metric statistics of one step attempt, streamed (bounded memory).
struct HardwareExecutor::Samples {
  std::map<std::string, StreamingStat> by_metric;
  // Repeatability (repeat >= 2 only): per plan pose, a running mean and sum
  // of squared deviations (Welford) of each LED's body point and of the
  // solved position over the repeats.
  struct Spread {
    int n = 0;
    solver::Vec3 mean = solver::Vec3::Zero();
    double m2 = 0;
    void add(const solver::Vec3& p) {
      ++n;
      const solver::Vec3 d = p - mean;
      mean += d / double(n);
      m2 += d.dot(p - mean);
    }
    double rms() const { return std::sqrt(m2 / double(n)); }
  };
  std::map<std::pair<std::size_t, int>, Spread> led_points;
  std::map<std::size_t, Spread> positions;

  void add(const char* metric, double v) { by_metric[metric].add(v); }
  // A sample with its uncertainty (accuracy metrics).
  std::map<std::string, solver::StatisticUncertainty> u_by_metric;
  void add(const char* metric, double v, const solver::LengthUncertainty& u) {
    add(metric, v);
    u_by_metric[metric].add(v, u);
  }
  std::vector<std::optional<solver::LengthUncertainty>> uncertainties(
      const std::vector<procedure::MeasurementSpec>& specs) const {
    std::vector<std::optional<solver::LengthUncertainty>> out;
    for (const auto& sp : specs) {
      auto it = u_by_metric.find(sp.metric);
      out.push_back(it == u_by_metric.end() ? std::nullopt
                                            : it->second.of(procedure::to_string(sp.stat)));
    }
    return out;
  }

  void finish_repeatability() {
    for (const auto& [k, sp] : led_points)
      if (sp.n >= 2) add("point_repeatability_mm", sp.rms());
    for (const auto& [k, sp] : positions)
      if (sp.n >= 2) add("position_repeatability_mm", sp.rms());
  }
  std::vector<double> values(const std::vector<procedure::MeasurementSpec>& specs) const {
    std::vector<double> out;
    for (const auto& s : specs) {
      auto it = by_metric.find(s.metric);
      out.push_back(it == by_metric.end() ? StreamingStat{}.value(s.stat)
                                          : it->second.value(s.stat));
    }
    return out;
  }
};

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
  env.visible_leds = [this](const procedure::StageTarget& t) {
    return static_cast<int>(solver::visible_leds(model_.sensor,
                                                 model_.T_world_body(to_stage_pose(t)),
                                                 model_.leds_world_mm)
                                .size());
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
      if (auto j = ctx.log("WARNING", "recovered fault: " + line); !j && r) return fail(j.error());
  return r;
}

Result<std::vector<double>> HardwareExecutor::execute_step(StepContext& ctx) {
  const auto& body = ctx.step.body;
  if (const auto* h = std::get_if<procedure::HomeStep>(&body)) {
    if (auto r = home(ctx, *h); !r) return fail(r.error());
    return std::vector<double>{};
  }
  if (std::holds_alternative<procedure::LedsStep>(body)) {
    if (auto r = dev_.leds.all_off(); !r) return fail(r.error());
    return std::vector<double>{};
  }
  if (const auto* m = std::get_if<procedure::MeasureStep>(&body)) return measure(ctx, *m);
  if (const auto* c = std::get_if<procedure::CheckStep>(&body)) return check(ctx, *c);
  if (const auto* r = std::get_if<procedure::RegisterStep>(&body)) return register_xy(ctx, *r);
  if (const auto* c = std::get_if<procedure::CalibrateStep>(&body)) return calibrate(ctx, *c);
  return fail(
      Error{ErrorCode::kState,
            fmt::format("'{}' steps are not available in this version of ypsrig", ctx.step.kind()),
            false, "", ctx.step.name});
}

Result<void> HardwareExecutor::home(StepContext& ctx, const procedure::HomeStep&) {
  // The Stage interface homes every axis at once; a subset list in the
  // procedure is accepted (and documented) as "home all".
  if (auto r = dev_.leds.all_off(); !r) return r;
  if (auto r = rest_after_stop(ctx); !r) return r;
  last_target_.reset();
  if (auto r = dev_.stage.home(); !r) return fail(with_step(r.error(), ctx.step.name));
  auto st = drivers::wait_until_settled(dev_.stage, dev_.clock, opt_.home_timeout, kSettlePoll,
                                        [&ctx] { return ctx.interruption(); });
  if (!st) return fail(with_step(st.error(), ctx.step.name));
  return {};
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

Result<std::vector<double>> HardwareExecutor::check(StepContext& ctx,
                                                    const procedure::CheckStep& c) {
  Samples s;
  auto st = dev_.stage.poll();
  if (!st) return fail(st.error());
  const auto T = model_.T_world_body(st->actual);
  const auto& ccd = dev_.ccd.geometry();
  if (auto r = dev_.leds.all_off(); !r) return fail(r.error());
  auto dark_set = capture_set(dev_.ccd, opt_);
  if (!dark_set) return fail(dark_set.error());
  std::vector<std::vector<std::int32_t>> dark;
  solver::LineScratch scratch(ccd);
  for (const auto& line : dark_set->lines) {
    auto ref = solver::raw_to_signal(line, ccd, {}, scratch.signal);
    if (!ref) return fail(ref.error());
    double sum = 0;
    for (float v : scratch.signal) sum += v;
    s.add("dark_level_counts", sum / double(scratch.signal.size()));
    auto d = solver::prepare_dark_line(line, ccd);
    if (!d) return fail(d.error());
    dark.push_back(std::move(*d));
  }
  int seen = 0;
  for (std::size_t led : solver::visible_leds(model_.sensor, T, model_.leds_world_mm)) {
    if (auto e = ctx.interruption()) return fail(*e);
    if (auto r = dev_.leds.set_only(led); !r) return fail(r.error());
    auto set = capture_set(dev_.ccd, opt_);
    if (!set) return fail(set.error());
    bool all = true;
    for (std::size_t u = 0; u < set->lines.size(); ++u) {
      auto pk = solver::process_line(set->lines[u], ccd, dark[u], opt_.peaks, scratch);
      if (!pk) return fail(pk.error());
      s.add("peak_snr", pk->snr);
      all = all && pk->status == solver::PeakStatus::kOk;
    }
    seen += all ? 1 : 0;
  }
  if (auto r = dev_.leds.all_off(); !r) return fail(r.error());
  s.add("leds_seen", seen);
  return s.values(c.measurements);
}

// Steps 2-4 of the measurement path at one target: move, settle, dark set,
// flash each predicted LED, find the line images.
Result<HardwareExecutor::Acquired> HardwareExecutor::acquire(StepContext& ctx,
                                                             const drivers::StagePose& target,
                                                             bool keep_raw) {
  const auto& ccd = dev_.ccd.geometry();
  const std::size_t units = model_.sensor.size();
  Acquired a;
  if (auto r = rest_after_stop(ctx); !r) return fail(r.error());
  if (auto r = dev_.stage.move_to(target); !r) return fail(with_step(r.error(), ctx.step.name));
  auto st = drivers::wait_until_settled(dev_.stage, dev_.clock, opt_.settle_timeout, kSettlePoll,
                                        [&ctx] { return ctx.interruption(); });
  if (!st) return fail(with_step(st.error(), ctx.step.name));
  a.actual = st->actual;
  a.T_model = model_.T_world_body(st->actual);
  auto& rec = a.record;
  rec.step = ctx.step.name;
  rec.attempt = ctx.attempt;
  rec.commanded = axis_values(target);
  rec.actual = axis_values(st->actual);
  rec.truth = pose_values(a.T_model);
  rec.t_ns = dev_.clock.now().count();
  rec.solved.fill(kNaN);

  if (auto r = dev_.leds.all_off(); !r) return fail(r.error());
  auto dark_set = capture_set(dev_.ccd, opt_);
  if (!dark_set) return fail(dark_set.error());
  std::vector<std::vector<std::int32_t>> dark;
  for (std::size_t u = 0; u < dark_set->lines.size(); ++u) {
    auto d = solver::prepare_dark_line(dark_set->lines[u], ccd);
    if (!d) return fail(d.error());
    dark.push_back(std::move(*d));
    if (keep_raw) rec.raw_lines.push_back({-1, int(u), dark_set->lines[u]});
  }
  solver::LineScratch scratch(ccd);
  for (std::size_t led : solver::visible_leds(model_.sensor, a.T_model, model_.leds_world_mm)) {
    if (auto e = ctx.interruption()) return fail(*e);
    if (auto r = dev_.leds.set_only(led); !r) return fail(r.error());
    auto set = capture_set(dev_.ccd, opt_);
    if (auto r = dev_.leds.all_off(); !r) return fail(r.error());
    if (!set) return fail(set.error());
    solver::LedObservation o;
    o.p_world_mm = model_.leds_world_mm[led];
    o.y_mm.assign(units, std::nullopt);
    bool all = true;
    for (std::size_t u = 0; u < set->lines.size() && u < units; ++u) {
      auto pk = solver::process_line(set->lines[u], ccd, dark[u], opt_.peaks, scratch);
      if (!pk) return fail(pk.error());
      const bool ok = pk->status == solver::PeakStatus::kOk;
      rec.observations.push_back(
          {int(led), int(u), ok ? pk->u_px : kNaN, solver::to_string(pk->status)});
      if (ok) o.y_mm[u] = ccd.y_from_u(pk->u_px);
      all = all && ok;
      if (keep_raw) rec.raw_lines.push_back({int(led), int(u), set->lines[u]});
    }
    a.seen += all ? 1 : 0;
    a.complete.push_back(all);
    a.leds.push_back(led);
    a.obs.push_back(std::move(o));
  }
  return a;
}

Result<HardwareExecutor::Acquired> HardwareExecutor::acquire_or_replay(
    StepContext& ctx, const drivers::StagePose& target, bool keep_raw, std::int64_t index) {
  last_target_ = to_target(target);
  const auto it = replay_.find({ctx.step.name, ctx.attempt});
  if (it == replay_.end() || index < 0 || index >= static_cast<std::int64_t>(it->second.size()) ||
      it->second[static_cast<std::size_t>(index)].index != index)
    return acquire(ctx, target, keep_raw);
  const journal::PoseRecord& r = it->second[static_cast<std::size_t>(index)];
  const auto& ccd = dev_.ccd.geometry();
  const std::size_t units = model_.sensor.size();
  Acquired a;
  a.actual.x_mm = r.actual[0];
  a.actual.y_mm = r.actual[1];
  a.actual.z_mm = r.actual[2];
  a.actual.yaw_rad = r.actual[3];
  a.actual.pitch_rad = r.actual[4];
  a.actual.roll_rad = r.actual[5];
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
        frame_s *
        double(1 + solver::visible_leds(model_.sensor, model_.T_world_body(to_stage_pose(p.target)),
                                        model_.leds_world_mm)
                       .size());
  t.capture_s *= repeat;
  if (model_.motion.axes.size() != procedure::kAxisCount || plan.empty() ||
      plan.size() > kMaxOrderedPoses) {
    t.lower_bound_s = t.capture_s;
    return v;
  }
  procedure::StageTarget start;
  if (last_target_) {
    start = *last_target_;
  } else {
    auto st = dev_.stage.poll();
    if (!st) return fail(with_step(st.error(), ctx.step.name));
    start = to_target(st->actual);
  }
  std::vector<std::vector<double>> poses;
  for (const auto& p : plan) poses.emplace_back(p.target.q.begin(), p.target.q.end());
  const solver::TourProblem problem{plan.size(), model_.motion.travel_matrix(start.q, poses)};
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
  if (auto j = ctx.log(
          "INFO", fmt::format("pose order ({}): {}; station time lower bound "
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

Result<std::vector<double>> HardwareExecutor::measure(StepContext& ctx,
                                                      const procedure::MeasureStep& m) {
  // Soft limits and visibility were checked before the run; the plan expands
  // the same way here (it is deterministic).
  const auto plan = procedure::expand(m.poses, envelope(), 0);
  for (const auto& p : plan)
    for (const auto& r : registered_)
      if (p.target == r)
        return fail(
            Error{ErrorCode::kInvalidArgument,
                  "a pose of the registration or calibration set cannot evaluate accuracy (" +
                      p.where.str() + ")",
                  false, "", ctx.step.name});
  auto visits = plan_visits(ctx, plan, m.poses.as_written, m.repeat);
  if (!visits) return fail(visits.error());
  Samples s;
  std::int64_t index = -1;
  for (int rep = 0; rep < m.repeat; ++rep) {
    for (const std::size_t pi : visits->order) {
      ++index;
      if (index < ctx.first_pose) continue;
      if (auto e = ctx.interruption()) return fail(*e);
      auto a = acquire_or_replay(ctx, to_stage_pose(plan[pi].target), m.keep_raw_lines, index);
      if (!a) return fail(a.error());
      const solver::Rigid& T_true = a->T_model;
      auto& rec = a->record;
      rec.index = index;
      rec.repeat = rep;
      // 5. Reconstruct each LED; 6. compare with the ground truth.
      const auto reference = reference_contributions(model_, a->actual);
      solver::PoseOptions po;
      for (std::size_t k = 0; k < a->obs.size(); ++k) {
        if (!a->complete[k]) continue;
        const auto rc = solver::reconstruct(model_.sensor, a->obs[k].y_mm);
        if (rc.status != solver::ReconstructionStatus::kOk) continue;
        const solver::Vec3 truth_body = T_true.R.transpose() * (a->obs[k].p_world_mm - T_true.t);
        const solver::Vec3 d = rc.p_body - truth_body;
        s.add("point_error_mm", d.norm(),
              point_uncertainty(model_, reference, T_true, a->obs[k], a->leds[k], po.sigma_y_mm));
        s.add("point_error_x_mm", std::abs(d.x()));
        s.add("point_error_y_mm", std::abs(d.y()));
        s.add("point_error_z_mm", std::abs(d.z()));
        if (m.repeat >= 2) s.led_points[{pi, int(a->leds[k])}].add(rc.p_body);
      }
      s.add("leds_seen", a->seen);
      // 5. The pose, directly from the image readings; the stage's nominal
      // pose is the starting point (a real rig knows it too).
      po.initial_T_world_body = T_true;
      const auto pose = solver::solve_pose_direct(model_.sensor, a->obs, po);
      rec.status = solver::to_string(pose.status);
      if (pose.status != solver::PoseStatus::kOk)
        if (auto j = ctx.log("WARNING", fmt::format("pose {}: not solved ({}; {} LEDs seen)", index,
                                                    rec.status, a->seen));
            !j)
          return fail(j.error());
      if (pose.status == solver::PoseStatus::kOk) {
        rec.solved = pose_values(pose.T_world_body);
        s.add("valid_poses", 1);
        const auto u = pose_uncertainty(model_, reference, pose, a->obs, a->leds, po.sigma_y_mm);
        rec.position_uncertainty_mm = u.position_mm.expanded;
        rec.attitude_uncertainty_rad = u.attitude_rad.expanded;
        s.add("position_error_mm", (pose.T_world_body.t - T_true.t).norm(), u.position_mm);
        s.add("attitude_error_deg",
              Eigen::AngleAxisd(pose.T_world_body.R.transpose() * T_true.R).angle() * 180.0 / M_PI,
              in_degrees(u.attitude_rad));
        s.add("image_rms_px", pose.rms_px);
        if (m.repeat >= 2) s.positions[pi].add(pose.T_world_body.t);
      }
      // 7. Durable before the next pose starts (with the rig's state, for resume).
      if (ctx.journal) {
        if (auto k = keep_state(*a); !k) return fail(k.error());
        if (auto r = ctx.journal->commit_pose(ctx.run, rec); !r) return fail(r.error());
      }
      ctx.pose_done(index + 1, static_cast<std::int64_t>(plan.size()) * m.repeat);
    }
  }
  finish_visits(*visits);
  s.finish_repeatability();
  ctx.uncertainties = s.uncertainties(m.measurements);
  return s.values(m.measurements);
}

namespace {

solver::Vec3 log_so3(const solver::Mat3& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

solver::Rigid perturb(const solver::Rigid& T, const Eigen::Matrix<double, 6, 1>& d) {
  const double a = d.head<3>().norm();
  const solver::Mat3 dR =
      a > 0 ? Eigen::AngleAxisd(a, d.head<3>() / a).toRotationMatrix() : solver::Mat3::Identity();
  return {T.R * dR, T.t + d.tail<3>()};
}

// Rotation residuals are scaled to mm at this lever arm (the LED distance).
constexpr double kLeverMm = 1000.0;
// Pulls the unobservable combinations (e.g. X and Y shifted together along a
// yaw axis) to the nominal values without biasing the observable ones.
constexpr double kPriorWeight = 1e-4;

// The X/Y fit of a register step: minimises over (X, Y)
// sum_i |Log(S_i^-1 · Y · K_i · X)|^2 (rotation at kLeverMm, translation mm)
// from X0, Y0 (the prior). Returns the RMS position residual (mm); with
// `covariance`, the fit's covariance of [X, Y] (right perturbations, rad and
// mm): s^2 (J^T J + P)^-1, s^2 the residual variance per degree of freedom.
double fit_mount_base(const std::vector<solver::Rigid>& K, const std::vector<solver::Rigid>& S,
                      const solver::Rigid& X0, const solver::Rigid& Y0, solver::Rigid& X,
                      solver::Rigid& Y, Eigen::Matrix<double, 12, 12>* covariance = nullptr) {
  X = X0;
  Y = Y0;
  const auto n = static_cast<Eigen::Index>(S.size());
  auto residuals = [&](const solver::Rigid& Xc, const solver::Rigid& Yc) {
    Eigen::VectorXd res(6 * n);
    for (Eigen::Index i = 0; i < n; ++i) {
      const auto& Si = S[static_cast<std::size_t>(i)];
      const solver::Rigid E = Si.inverse() * Yc * K[static_cast<std::size_t>(i)] * Xc;
      res.segment<3>(6 * i) = kLeverMm * log_so3(E.R);
      res.segment<3>(6 * i + 3) = E.t;
    }
    return res;
  };
  Eigen::Matrix<double, 12, 12> H_last = Eigen::Matrix<double, 12, 12>::Identity();
  for (int it = 0; it < 20; ++it) {
    const Eigen::VectorXd r0 = residuals(X, Y);
    Eigen::MatrixXd J(6 * n, 12);
    constexpr double h = 1e-7;
    for (int k = 0; k < 12; ++k) {
      Eigen::Matrix<double, 6, 1> d = Eigen::Matrix<double, 6, 1>::Zero();
      d[k % 6] = h;
      const Eigen::VectorXd r1 = k < 6 ? residuals(perturb(X, d), Y) : residuals(X, perturb(Y, d));
      J.col(k) = (r1 - r0) / h;
    }
    // Prior towards the nominal X0, Y0 (first order) keeps the null space put.
    Eigen::Matrix<double, 12, 1> prior;
    prior.head<3>() = kLeverMm * log_so3(X0.R.transpose() * X.R);
    prior.segment<3>(3) = X.t - X0.t;
    prior.segment<3>(6) = kLeverMm * log_so3(Y0.R.transpose() * Y.R);
    prior.tail<3>() = Y.t - Y0.t;
    Eigen::Matrix<double, 12, 12> P = Eigen::Matrix<double, 12, 12>::Identity() * kPriorWeight;
    for (int k : {0, 1, 2, 6, 7, 8}) P(k, k) *= kLeverMm * kLeverMm;
    const Eigen::Matrix<double, 12, 12> H = J.transpose() * J + P;
    H_last = H;
    Eigen::Matrix<double, 12, 1> g = J.transpose() * r0;
    for (int k = 0; k < 12; ++k) g[k] += kPriorWeight * prior[k] * ((k % 6) < 3 ? kLeverMm : 1.0);
    const Eigen::Matrix<double, 12, 1> step = -H.ldlt().solve(g);
    X = perturb(X, step.head<6>());
    Y = perturb(Y, step.tail<6>());
    if (step.norm() < 1e-10) break;
  }
  const Eigen::VectorXd rf = residuals(X, Y);
  double ss = 0;
  for (Eigen::Index i = 0; i < n; ++i) ss += rf.segment<3>(6 * i + 3).squaredNorm();
  if (covariance) {
    const double dof = std::max<double>(double(6 * n - 12), 1.0);
    *covariance = (rf.squaredNorm() / dof) * H_last.inverse();
  }
  return std::sqrt(ss / double(n));
}

}  // namespace

// X and Y from poses with rotation diversity: minimise over (X, Y)
// sum_i |Log(S_i^-1 · Y · K_i · X)|^2 (rotation at kLeverMm, translation mm),
// S_i the solved sensor pose, K_i the stage's nominal kinematics.
Result<std::vector<double>> HardwareExecutor::register_xy(StepContext& ctx,
                                                          const procedure::RegisterStep& r) {
  const auto plan = procedure::expand(r.poses, envelope(), 0);
  auto visits = plan_visits(ctx, plan, r.poses.as_written, 1);
  if (!visits) return fail(visits.error());
  std::vector<solver::Rigid> K, S;
  Samples s;
  for (std::size_t pi = 0; pi < plan.size(); ++pi) {
    if (auto e = ctx.interruption()) return fail(*e);
    auto a = acquire_or_replay(ctx, to_stage_pose(plan[visits->order[pi]].target), false,
                               static_cast<std::int64_t>(pi));
    if (!a) return fail(a.error());
    auto& rec = a->record;
    rec.index = static_cast<std::int64_t>(pi);
    solver::PoseOptions po;
    po.initial_T_world_body = a->T_model;
    const auto pose = solver::solve_pose_direct(model_.sensor, a->obs, po);
    rec.status = solver::to_string(pose.status);
    if (pose.status == solver::PoseStatus::kOk) {
      rec.solved = pose_values(pose.T_world_body);
      K.push_back(model_.kinematics.T_base_flange(a->actual));
      S.push_back(pose.T_world_body);
      s.add("valid_poses", 1);
    }
    if (ctx.journal) {
      if (auto k = keep_state(*a); !k) return fail(k.error());
      if (auto c = ctx.journal->commit_pose(ctx.run, rec); !c) return fail(c.error());
    }
    ctx.pose_done(static_cast<std::int64_t>(pi) + 1, static_cast<std::int64_t>(plan.size()));
  }
  finish_visits(*visits);
  if (S.size() < 3)
    return fail(Error{ErrorCode::kIllConditioned,
                      fmt::format("registration needs >= 3 solved poses, got {}", S.size()), false,
                      "", ctx.step.name});
  double diversity = 0;
  for (std::size_t i = 0; i < K.size(); ++i)
    for (std::size_t j = i + 1; j < K.size(); ++j)
      diversity = std::max(diversity, Eigen::AngleAxisd(K[i].R.transpose() * K[j].R).angle());
  if (diversity * 180.0 / M_PI < r.min_rotation_deg)
    return fail(Error{ErrorCode::kInvalidArgument,
                      fmt::format("the registration poses span {:.1f} deg of rotation, "
                                  "min_rotation_deg is {:g}",
                                  diversity * 180.0 / M_PI, r.min_rotation_deg),
                      false, "", ctx.step.name});

  solver::Rigid X, Y;
  Eigen::Matrix<double, 12, 12> cov;
  const double rms = fit_mount_base(K, S, model_.T_flange_body, model_.T_world_base, X, Y, &cov);
  s.add("registration_rms_mm", rms);
  model_.T_flange_body = X;
  model_.T_world_base = Y;
  model_.registration_covariance = cov;
  for (const auto& p : plan) registered_.push_back(p.target);
  // What the following poses are measured with, from here on.
  if (ctx.journal) {
    if (auto j = ctx.journal->add_placement(
            ctx.run, journal::placement_record("register", ctx.step.name, ctx.attempt, X, Y, rms));
        !j)
      return fail(j.error());
    if (auto j = ctx.log("INFO", fmt::format("registered X and Y from {} poses: rms {:.4f} mm, "
                                             "mount t = [{:.3f}, {:.3f}, {:.3f}] mm",
                                             S.size(), rms, X.t.x(), X.t.y(), X.t.z()));
        !j)
      return fail(j.error());
  }
  return s.values(r.measurements);
}

namespace {

solver::UnitModelKind to_kind(procedure::CalibrationModel m) {
  switch (m) {
    case procedure::CalibrationModel::kDlt7:
      return solver::UnitModelKind::kDlt7;
    case procedure::CalibrationModel::kLcoef4:
      return solver::UnitModelKind::kLcoef4;
    case procedure::CalibrationModel::kPhysical:
      break;
  }
  return solver::UnitModelKind::kPhysical;
}

}  // namespace

Result<std::vector<double>> HardwareExecutor::calibrate(StepContext& ctx,
                                                        const procedure::CalibrateStep& c) {
  const auto plan = procedure::expand(c.poses, envelope(), 0);
  struct PoseData {
    solver::Rigid K;  // T_base_flange(q_actual)
    std::vector<solver::LedObservation> obs;
  };
  auto visits = plan_visits(ctx, plan, c.poses.as_written, 1);
  if (!visits) return fail(visits.error());
  std::vector<PoseData> data;
  for (std::size_t pi = 0; pi < plan.size(); ++pi) {
    if (auto e = ctx.interruption()) return fail(*e);
    auto a = acquire_or_replay(ctx, to_stage_pose(plan[visits->order[pi]].target), false,
                               static_cast<std::int64_t>(pi));
    if (!a) return fail(a.error());
    a->record.index = static_cast<std::int64_t>(pi);
    a->record.status = "calibration";
    if (ctx.journal) {
      if (auto k = keep_state(*a); !k) return fail(k.error());
      if (auto r = ctx.journal->commit_pose(ctx.run, a->record); !r) return fail(r.error());
    }
    data.push_back({model_.kinematics.T_base_flange(a->actual), std::move(a->obs)});
    ctx.pose_done(static_cast<std::int64_t>(pi) + 1, static_cast<std::int64_t>(plan.size()));
  }
  finish_visits(*visits);
  double diversity = 0;
  for (std::size_t i = 0; i < data.size(); ++i)
    for (std::size_t j = i + 1; j < data.size(); ++j)
      diversity =
          std::max(diversity, Eigen::AngleAxisd(data[i].K.R.transpose() * data[j].K.R).angle());
  const bool joint = data.size() >= 3 && diversity * 180.0 / M_PI >= kJointMinRotationDeg;

  const solver::Sensor& start =
      model_.nominal_sensor.units.empty() ? model_.sensor : model_.nominal_sensor;
  const solver::Rigid X0 = model_.T_flange_body, Y0 = model_.T_world_base;
  solver::Rigid X = X0, Y = Y0;
  std::optional<solver::SensorCalibration> cal;
  std::optional<Eigen::Matrix<double, 12, 12>> joint_covariance;
  int iterations = 0;
  for (int it = 0; it < (joint ? kJointIterations : 1); ++it) {
    if (auto e = ctx.interruption()) return fail(*e);
    std::vector<solver::CalibrationPoint> points;
    for (const auto& d : data) {
      const solver::Rigid T = Y * d.K * X;  // T_world_body
      for (const auto& o : d.obs)
        points.push_back({T.R.transpose() * (o.p_world_mm - T.t), o.y_mm});
    }
    auto r = solver::calibrate_sensor(start, points, to_kind(c.model));
    if (!r) return fail(with_step(r.error(), ctx.step.name));
    cal = std::move(*r);
    ++iterations;
    if (!joint || it + 1 == kJointIterations) break;
    // X/Y with the calibrated sensor, from the same readings.
    std::vector<solver::Rigid> K, S;
    for (const auto& d : data) {
      solver::PoseOptions po;
      po.initial_T_world_body = Y * d.K * X;
      const auto pose = solver::solve_pose_direct(cal->sensor, d.obs, po);
      if (pose.status != solver::PoseStatus::kOk) continue;
      K.push_back(d.K);
      S.push_back(pose.T_world_body);
    }
    if (S.size() < 3) break;
    Eigen::Matrix<double, 12, 12> cov;
    fit_mount_base(K, S, X0, Y0, X, Y, &cov);
    joint_covariance = cov;
  }

  Samples s;
  double worst = 0;
  for (const auto& u : cal->units) worst = std::max(worst, u.rms_px);
  s.add("calibration_rms_px", worst);
  for (std::size_t i = 0; i < data.size(); ++i) s.add("valid_poses", 1);

  CalibrationOutcome outcome{ctx.step.name, *cal, X, Y, joint, iterations, ""};
  if (!c.output.empty()) {
    namespace fs = std::filesystem;
    const fs::path path = fs::path(c.output).is_absolute() || opt_.output_dir.empty()
                              ? fs::path(c.output)
                              : fs::path(opt_.output_dir) / c.output;
    try {
      const auto file = make_calibration_file(
          *cal,
          opt_.source.empty() ? "step " + ctx.step.name : opt_.source + " step " + ctx.step.name,
          "", utc_now_iso8601());
      AtomicOutput out(path.string());
      write_calibration_file(out.stream(), file);
      out.commit();
    } catch (const std::exception& e) {
      return fail(Error{ErrorCode::kIo,
                        std::string("cannot write the calibration file: ") + e.what(), false, "",
                        ctx.step.name});
    }
    outcome.written = path.string();
  }
  model_.sensor = cal->sensor;
  model_.T_flange_body = X;
  model_.T_world_base = Y;
  model_.registration_covariance = joint_covariance;
  for (const auto& p : plan) registered_.push_back(p.target);
  // The calibrated sensor (and X/Y) measure every pose from here on.
  if (ctx.journal) {
    auto rec = journal::calibrate_step_record(*cal, ctx.step.name, ctx.attempt, joint,
                                              outcome.written, utc_now_iso8601());
    if (auto j = ctx.journal->add_sensor_model(ctx.run, rec); !j) return fail(j.error());
    if (auto j = ctx.journal->add_placement(
            ctx.run,
            journal::placement_record("calibrate", ctx.step.name, ctx.attempt, X, Y, kNaN));
        !j)
      return fail(j.error());
    if (auto j = ctx.log(cal->design.verdict == solver::DesignVerdict::kOk ? "INFO" : "WARNING",
                         fmt::format("calibrated {} from {} points (worst unit rms {:.4f} px, "
                                     "design {}{}){}",
                                     solver::to_string(cal->kind), cal->points, worst,
                                     solver::to_string(cal->design.verdict),
                                     cal->design.message.empty() ? "" : ": " + cal->design.message,
                                     joint ? "; X and Y estimated jointly" : ""));
        !j)
      return fail(j.error());
  }
  calibration_ = std::move(outcome);
  return s.values(c.measurements);
}

}  // namespace ypsrig::rig::engine
