#include "ypsrig/rig/engine/measurement_path.hpp"

#include <fmt/format.h>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>

#include "ypsrig/solver/fov.hpp"
#include "ypsrig/solver/pose.hpp"
#include "ypsrig/solver/reconstruction.hpp"

namespace ypsrig::rig::engine {

namespace {

using procedure::Statistic;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double reduce(std::vector<double> v, Statistic s) {
  if (s == Statistic::kCount) return static_cast<double>(v.size());
  if (v.empty()) return kNaN;
  switch (s) {
    case Statistic::kMax:
      return *std::max_element(v.begin(), v.end());
    case Statistic::kMin:
      return *std::min_element(v.begin(), v.end());
    case Statistic::kMean:
      return std::accumulate(v.begin(), v.end(), 0.0) / double(v.size());
    case Statistic::kRms: {
      double ss = 0;
      for (double x : v) ss += x * x;
      return std::sqrt(ss / double(v.size()));
    }
    case Statistic::kP95: {
      // Nearest-rank percentile: the smallest value with >= 95 % at or below it.
      const auto k = static_cast<std::size_t>(std::ceil(0.95 * double(v.size()))) - 1;
      std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
      return v[k];
    }
    case Statistic::kCount:
      break;
  }
  return kNaN;
}

journal::PoseValues pose_values(const solver::Rigid& T) {
  Eigen::Quaterniond q(T.R);
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  return {T.t.x(), T.t.y(), T.t.z(), q.w(), q.x(), q.y(), q.z()};
}

journal::AxisValues axis_values(const drivers::StagePose& q) {
  return {q.x_mm, q.y_mm, q.z_mm, q.yaw_rad, q.pitch_rad, q.roll_rad};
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

// Per-metric samples of one step attempt.
struct HardwareExecutor::Samples {
  std::map<std::string, std::vector<double>> by_metric;
  // Repeatability: per plan pose, the body points of each LED and the solved
  // positions over the repeats.
  std::map<std::pair<std::size_t, int>, std::vector<solver::Vec3>> led_points;
  std::map<std::size_t, std::vector<solver::Vec3>> positions;

  void add(const char* metric, double v) { by_metric[metric].push_back(v); }

  static double spread(const std::vector<solver::Vec3>& pts) {
    solver::Vec3 mean = solver::Vec3::Zero();
    for (const auto& p : pts) mean += p;
    mean /= double(pts.size());
    double ss = 0;
    for (const auto& p : pts) ss += (p - mean).squaredNorm();
    return std::sqrt(ss / double(pts.size()));
  }
  void finish_repeatability() {
    for (const auto& [k, pts] : led_points)
      if (pts.size() >= 2) add("point_repeatability_mm", spread(pts));
    for (const auto& [k, pts] : positions)
      if (pts.size() >= 2) add("position_repeatability_mm", spread(pts));
  }
  std::vector<double> values(const std::vector<procedure::MeasurementSpec>& specs) const {
    std::vector<double> out;
    for (const auto& s : specs) {
      auto it = by_metric.find(s.metric);
      out.push_back(reduce(it == by_metric.end() ? std::vector<double>{} : it->second, s.stat));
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
    if (dev_.stage.state() != drivers::LifecycleState::kUnconfigured) {
      auto st = dev_.stage.poll();
      if (!st || st->motion != drivers::MotionState::kIdle) (void)dev_.stage.quick_stop();
    }
  } catch (...) {
    // The safe state is best effort by nature; the devices' own deactivate()
    // (called by their owner) repeats it.
  }
}

Result<std::vector<double>> HardwareExecutor::execute(StepContext& ctx) {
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
  return fail(
      Error{ErrorCode::kState,
            fmt::format("'{}' steps are not available in this version of ypsrig", ctx.step.kind()),
            false, "", ctx.step.name});
}

Result<void> HardwareExecutor::home(StepContext& ctx, const procedure::HomeStep&) {
  // The Stage interface homes every axis at once; a subset list in the
  // procedure is accepted (and documented) as "home all".
  if (auto r = dev_.leds.all_off(); !r) return r;
  if (auto r = dev_.stage.home(); !r) return fail(with_step(r.error(), ctx.step.name));
  auto st = drivers::wait_until_settled(dev_.stage, dev_.clock, opt_.home_timeout);
  if (!st) return fail(with_step(st.error(), ctx.step.name));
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
  auto dark_set = dev_.ccd.capture(opt_.capture_timeout);
  if (!dark_set) return fail(dark_set.error());
  std::vector<std::vector<std::int32_t>> dark;
  solver::LineScratch scratch(ccd);
  for (const auto& line : dark_set->lines) {
    auto ref = solver::raw_to_signal(line, ccd, {}, scratch.signal, scratch.work);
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
    auto set = dev_.ccd.capture(opt_.capture_timeout);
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

Result<std::vector<double>> HardwareExecutor::measure(StepContext& ctx,
                                                      const procedure::MeasureStep& m) {
  // Soft limits and visibility were checked before the run; the plan expands
  // the same way here (it is deterministic).
  const auto plan = procedure::expand(m.poses, envelope(), 0);
  const auto& ccd = dev_.ccd.geometry();
  const std::size_t units = model_.sensor.size();
  solver::LineScratch scratch(ccd);
  Samples s;
  std::int64_t index = -1;

  for (int rep = 0; rep < m.repeat; ++rep) {
    for (std::size_t pi = 0; pi < plan.size(); ++pi) {
      ++index;
      if (index < ctx.first_pose) continue;
      if (auto e = ctx.interruption()) return fail(*e);
      const auto target = to_stage_pose(plan[pi].target);
      // 2. Move and settle; the actual positions are the ground truth.
      if (auto r = dev_.stage.move_to(target); !r) return fail(with_step(r.error(), ctx.step.name));
      auto st = drivers::wait_until_settled(dev_.stage, dev_.clock, opt_.settle_timeout);
      if (!st) return fail(with_step(st.error(), ctx.step.name));
      const solver::Rigid T_true = model_.T_world_body(st->actual);
      const auto planned = solver::visible_leds(model_.sensor, T_true, model_.leds_world_mm);

      journal::PoseRecord rec;
      rec.step = ctx.step.name;
      rec.attempt = ctx.attempt;
      rec.index = index;
      rec.repeat = rep;
      rec.commanded = axis_values(target);
      rec.actual = axis_values(st->actual);
      rec.truth = pose_values(T_true);
      rec.t_ns = dev_.clock.now().count();

      // 3. Dark line set.
      if (auto r = dev_.leds.all_off(); !r) return fail(r.error());
      auto dark_set = dev_.ccd.capture(opt_.capture_timeout);
      if (!dark_set) return fail(dark_set.error());
      std::vector<std::vector<std::int32_t>> dark;
      for (std::size_t u = 0; u < dark_set->lines.size(); ++u) {
        auto d = solver::prepare_dark_line(dark_set->lines[u], ccd);
        if (!d) return fail(d.error());
        dark.push_back(std::move(*d));
        if (m.keep_raw_lines) rec.raw_lines.push_back({-1, int(u), dark_set->lines[u]});
      }

      // 4. Flash each planned LED.
      std::vector<solver::LedObservation> obs;
      std::vector<std::size_t> obs_led;
      int seen = 0;
      for (std::size_t led : planned) {
        if (auto e = ctx.interruption()) return fail(*e);
        if (auto r = dev_.leds.set_only(led); !r) return fail(r.error());
        auto set = dev_.ccd.capture(opt_.capture_timeout);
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
          if (m.keep_raw_lines) rec.raw_lines.push_back({int(led), int(u), set->lines[u]});
        }
        seen += all ? 1 : 0;
        // 5. Reconstruct the LED in the body frame; 6. compare with the truth.
        if (all) {
          const auto rc = solver::reconstruct(model_.sensor, o.y_mm);
          if (rc.status == solver::ReconstructionStatus::kOk) {
            const solver::Vec3 truth_body = T_true.R.transpose() * (o.p_world_mm - T_true.t);
            const solver::Vec3 d = rc.p_body - truth_body;
            s.add("point_error_mm", d.norm());
            s.add("point_error_x_mm", std::abs(d.x()));
            s.add("point_error_y_mm", std::abs(d.y()));
            s.add("point_error_z_mm", std::abs(d.z()));
            s.led_points[{pi, int(led)}].push_back(rc.p_body);
          }
        }
        obs.push_back(std::move(o));
        obs_led.push_back(led);
      }
      s.add("leds_seen", seen);

      // 5. Solve the pose from the image readings.
      solver::PoseOptions po;
      po.initial_T_world_body = T_true;  // the stage knows roughly where the sensor is
      const auto pose = solver::solve_pose_direct(model_.sensor, obs, po);
      rec.status = solver::to_string(pose.status);
      rec.solved.fill(kNaN);
      if (pose.status == solver::PoseStatus::kOk) {
        rec.solved = pose_values(pose.T_world_body);
        s.add("valid_poses", 1);
        s.add("position_error_mm", (pose.T_world_body.t - T_true.t).norm());
        s.add("attitude_error_deg",
              Eigen::AngleAxisd(pose.T_world_body.R.transpose() * T_true.R).angle() * 180.0 / M_PI);
        s.add("image_rms_px", pose.rms_px);
        s.positions[pi].push_back(pose.T_world_body.t);
      }

      // 7. Durable before the next pose starts.
      if (ctx.journal)
        if (auto r = ctx.journal->commit_pose(ctx.run, rec); !r) return fail(r.error());
    }
  }
  s.finish_repeatability();
  return s.values(m.measurements);
}

}  // namespace ypsrig::rig::engine
