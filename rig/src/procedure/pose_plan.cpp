#include "ypsrig/rig/procedure/pose_plan.hpp"

#include <fmt/format.h>
#include <algorithm>
#include <cmath>
#include <random>

#include "ypsrig/solver/geometry.hpp"

namespace ypsrig::rig::procedure {

namespace {

// Uniform in [0, 1) from the top 53 bits: the same on every platform.
double unit_uniform(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

std::string describe_target(const StagePose& t) {
  std::string s;
  for (AxisKind a : kAllAxes) {
    const double v = !is_prismatic(a) ? t[a] * 180.0 / M_PI : t[a];
    s += fmt::format("{}{}={:g}", s.empty() ? "" : " ", file_key(a), v);
  }
  return s;
}

double display(AxisKind a, double v) {
  return !is_prismatic(a) ? v * 180.0 / M_PI : v;
}

}  // namespace

StageEnvelope StageEnvelope::unlimited() {
  StageEnvelope e;
  for (auto& l : e.soft_limits) l = std::pair{-1e9, 1e9};
  return e;
}

bool StageEnvelope::within(const StagePose& t, AxisKind* first_violation) const {
  for (AxisKind a : kAllAxes) {
    const double v = t[a];
    const auto& l = soft_limits[static_cast<std::size_t>(index_of(a))];
    const bool ok = l ? (v >= l->first && v <= l->second) : v == 0.0;
    if (!ok) {
      if (first_violation) *first_violation = a;
      return false;
    }
  }
  return true;
}

std::vector<PlannedPose> expand(const PosePlan& plan, const StageEnvelope& env, int min_leds) {
  std::vector<PlannedPose> out;
  if (const auto* l = std::get_if<ListPlan>(&plan.kind)) return l->poses;
  if (const auto* c = std::get_if<CsvPlan>(&plan.kind)) return c->poses;
  if (const auto* g = std::get_if<GridPlan>(&plan.kind)) {
    std::size_t total = 1;
    for (const auto& ax : g->axes) total *= ax.values.size();
    out.reserve(total);
    std::vector<std::size_t> idx(g->axes.size(), 0);
    for (std::size_t k = 0; k < total; ++k) {
      PlannedPose p;
      p.where = plan.where;
      for (std::size_t i = 0; i < g->axes.size(); ++i)
        p.target[g->axes[i].axis] = g->axes[i].values[idx[i]];
      out.push_back(p);
      // Odometer with the last axis fastest, so the first axis is the slowest.
      for (std::size_t i = g->axes.size(); i-- > 0;) {
        if (++idx[i] < g->axes[i].values.size()) break;
        idx[i] = 0;
      }
    }
    return out;
  }
  const auto& r = std::get<RandomPlan>(plan.kind);
  std::mt19937_64 rng(r.seed);
  // Clip each range to the soft limits; an empty intersection is an error.
  struct Draw {
    AxisKind axis;
    double lo, hi;
  };
  std::vector<Draw> draws;
  for (const auto& rg : r.ranges) {
    const auto& lim = env.soft_limits[static_cast<std::size_t>(rg.axis)];
    if (!lim) throw ConfigError(rg.where, file_key(rg.axis), "", "an axis this rig's stage has");
    const double lo = std::max(rg.lo, lim->first), hi = std::min(rg.hi, lim->second);
    if (lo > hi)
      throw ConfigError(
          rg.where, file_key(rg.axis),
          fmt::format("[{:g}, {:g}]", display(rg.axis, rg.lo), display(rg.axis, rg.hi)),
          fmt::format("a range overlapping the soft limits [{:g}, {:g}]",
                      display(rg.axis, lim->first), display(rg.axis, lim->second)));
    draws.push_back({rg.axis, lo, hi});
  }
  const bool fov = r.inside == RandomPlan::Inside::kFieldOfView && env.visible_leds;
  const std::size_t max_draws = kDrawsPerPose * r.count;
  std::size_t drawn = 0;
  while (out.size() < r.count) {
    // Give up early when the ranges are (nearly) unsatisfiable: nothing after
    // the first probe, or an acceptance rate below 1 / kDrawsPerPose.
    const bool hopeless = (drawn >= kProbeDraws && out.empty()) ||
                          (drawn >= kRateDraws && out.size() * kDrawsPerPose < drawn);
    if (drawn >= max_draws || hopeless)
      throw ConfigError(plan.where, "random", fmt::format("{} of {} poses", out.size(), r.count),
                        fmt::format("ranges where at least {} LEDs are visible often enough "
                                    "({} poses found in {} draws)",
                                    min_leds, out.size(), drawn));
    ++drawn;
    PlannedPose p;
    p.where = plan.where;
    for (const auto& d : draws) p.target[d.axis] = d.lo + (d.hi - d.lo) * unit_uniform(rng);
    if (fov && env.visible_leds(p.target) < min_leds) continue;
    out.push_back(p);
  }
  return out;
}

namespace {

void check_plan(const PosePlan& plan, const StageEnvelope& env, int min_leds,
                std::vector<ConfigError>& errors) {
  std::vector<PlannedPose> poses;
  try {
    poses = expand(plan, env, min_leds);
  } catch (const ConfigError& e) {
    errors.push_back(e);
    return;
  }
  // Grid and random poses share the plan's location; report each place once
  // per kind so a bad grid does not produce thousands of lines.
  bool reported_limit = false, reported_fov = false;
  const bool shared =
      std::holds_alternative<GridPlan>(plan.kind) || std::holds_alternative<RandomPlan>(plan.kind);
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const auto& p = poses[i];
    AxisKind bad{};
    if (!env.within(p.target, &bad)) {
      if (shared && reported_limit) continue;
      reported_limit = true;
      const auto& lim = env.soft_limits[static_cast<std::size_t>(bad)];
      errors.emplace_back(p.where, fmt::format("pose {} {}", i + 1, file_key(bad)),
                          describe_target(p.target),
                          lim ? fmt::format("{} within the soft limits [{:g}, {:g}]", file_key(bad),
                                            display(bad, lim->first), display(bad, lim->second))
                              : fmt::format("{} = 0 (the stage has no such axis)", file_key(bad)));
      continue;
    }
    if (env.visible_leds) {
      const int n = env.visible_leds(p.target);
      if (n < min_leds) {
        if (shared && reported_fov) continue;
        reported_fov = true;
        errors.emplace_back(p.where, fmt::format("pose {}", i + 1),
                            describe_target(p.target) + fmt::format(" ({} LEDs visible)", n),
                            fmt::format("a pose where at least {} LEDs are visible", min_leds));
      }
    }
  }
}

// Every knot of a track path within the soft limits, and the LEDs visible
// along it (checked every 0.1 s of the path); the first failure of each kind.
void check_path(const TrackPath& path, const StageEnvelope& env, int min_leds,
                std::vector<ConfigError>& errors) {
  const auto traj = sample_path(path);
  bool reported_limit = false, reported_fov = false;
  double next_fov = 0;
  for (const auto& k : traj.knots) {
    AxisKind bad{};
    if (!reported_limit && !env.within(k.q, &bad)) {
      reported_limit = true;
      const auto& lim = env.soft_limits[static_cast<std::size_t>(bad)];
      errors.emplace_back(path.where, fmt::format("path at t = {:.3f} s {}", k.t_s, file_key(bad)),
                          describe_target(k.q),
                          lim ? fmt::format("{} within the soft limits [{:g}, {:g}]", file_key(bad),
                                            display(bad, lim->first), display(bad, lim->second))
                              : fmt::format("{} = 0 (the stage has no such axis)", file_key(bad)));
    }
    if (env.visible_leds && !reported_fov && k.t_s >= next_fov) {
      next_fov = k.t_s + 0.1;
      const int n = env.visible_leds(k.q);
      if (n < min_leds) {
        reported_fov = true;
        errors.emplace_back(path.where, fmt::format("path at t = {:.3f} s", k.t_s),
                            describe_target(k.q) + fmt::format(" ({} LEDs visible)", n),
                            fmt::format("a path where at least {} LEDs are visible", min_leds));
      }
    }
  }
}

void check_steps(const std::vector<Step>& steps, const StageEnvelope& env, int min_leds,
                 std::vector<ConfigError>& errors) {
  for (const auto& s : steps) {
    std::visit(
        [&](const auto& b) {
          using T = std::decay_t<decltype(b)>;
          if constexpr (std::is_same_v<T, MeasureStep> || std::is_same_v<T, CalibrateStep> ||
                        std::is_same_v<T, RegisterStep> || std::is_same_v<T, SurveyStep>)
            check_plan(b.poses, env, min_leds, errors);
          else if constexpr (std::is_same_v<T, TrackStep>)
            check_path(b.path, env, min_leds, errors);
          else if constexpr (std::is_same_v<T, GroupStep>)
            check_steps(b.steps, env, min_leds, errors);
        },
        s.body);
  }
}

}  // namespace

namespace {

// The path at its own parameter s (seconds of nominal motion): position and
// derivative d/ds.
std::pair<StagePose, StagePose> path_at(const TrackPath& p, double s) {
  StagePose q, dq;
  switch (p.kind) {
    case TrackPath::Kind::kLine: {
      const double len = std::hypot(p.to[AxisKind::kX] - p.from[AxisKind::kX],
                                    p.to[AxisKind::kY] - p.from[AxisKind::kY],
                                    p.to[AxisKind::kZ] - p.from[AxisKind::kZ]);
      const double T = len / p.speed_mm_s;
      for (AxisKind a : kAllAxes) {
        const double d = p.to[a] - p.from[a];
        q[a] = p.from[a] + d * (s / T);
        dq[a] = d / T;
      }
      break;
    }
    case TrackPath::Kind::kArc: {
      const double w = p.speed_mm_s / p.radius_mm;  // rad/s along the circle
      const double th = p.start_angle_rad + w * s;
      q[AxisKind::kX] = p.center_x + p.radius_mm * std::cos(th);
      q[AxisKind::kY] = p.center_y + p.radius_mm * std::sin(th);
      dq[AxisKind::kX] = -p.radius_mm * w * std::sin(th);
      dq[AxisKind::kY] = p.radius_mm * w * std::cos(th);
      q[AxisKind::kZ] = p.z;
      q[AxisKind::kYaw] = p.yaw_start_rad + p.yaw_rate_rad_s * s;
      dq[AxisKind::kYaw] = p.yaw_rate_rad_s;
      break;
    }
    case TrackPath::Kind::kLissajous:
      for (AxisKind a : kAllAxes) {
        const double w = 2 * solver::kPi * p.frequency_hz[a];
        q[a] = p.center[a] + p.amplitude[a] * std::sin(w * s);
        dq[a] = p.amplitude[a] * w * std::cos(w * s);
      }
      break;
  }
  return {q, dq};
}

double nominal_seconds(const TrackPath& p) {
  switch (p.kind) {
    case TrackPath::Kind::kLine:
      return std::hypot(p.to[AxisKind::kX] - p.from[AxisKind::kX],
                        p.to[AxisKind::kY] - p.from[AxisKind::kY],
                        p.to[AxisKind::kZ] - p.from[AxisKind::kZ]) /
             p.speed_mm_s;
    case TrackPath::Kind::kArc:
      return 2 * solver::kPi * p.radius_mm * p.turns / p.speed_mm_s;
    case TrackPath::Kind::kLissajous:
      return p.duration_s;
  }
  return 0;
}

}  // namespace

drivers::StageTrajectory sample_path(const TrackPath& path) {
  // Time scaling s(t): the rate ds/dt rises as (1 - cos(pi t / r)) / 2 over
  // the ramp r, is 1 in the middle and falls the same way at the end, so the
  // path's nominal part takes S seconds of s and the whole T = S + r.
  const double S = nominal_seconds(path), r = std::min(path.ramp_s, S), T = S + r;
  auto scale = [&](double t) -> std::pair<double, double> {  // s(t), ds/dt
    auto ramp_s = [&](double u) {  // s accumulated over the first u of a ramp
      return 0.5 * (u - r / solver::kPi * std::sin(solver::kPi * u / r));
    };
    if (t <= 0) return {0, 0};
    if (t >= T) return {S, 0};
    if (t < r) return {ramp_s(t), 0.5 * (1 - std::cos(solver::kPi * t / r))};
    if (t > S) {  // the end ramp, mirrored
      const double u = T - t;
      return {S - ramp_s(u), 0.5 * (1 - std::cos(solver::kPi * u / r))};
    }
    return {t - r / 2, 1};
  };
  drivers::StageTrajectory out;
  const auto n = static_cast<std::size_t>(std::ceil(T / kTrackKnotSeconds));
  out.knots.reserve(n + 1);
  for (std::size_t k = 0; k <= n; ++k) {
    const double t = k == n ? T : static_cast<double>(k) * kTrackKnotSeconds;
    const auto [s, rate] = scale(t);
    const auto [q, dq] = path_at(path, s);
    drivers::StageTrajectory::Knot kn{t, q, {}};
    for (AxisKind a : kAllAxes) kn.v[a] = k == 0 || k == n ? 0.0 : dq[a] * rate;
    out.knots.push_back(kn);
  }
  return out;
}

std::vector<ConfigError> check_against_rig(const Procedure& p, const StageEnvelope& env) {
  std::vector<ConfigError> errors;
  for (const auto* sec : {&p.setup, &p.main, &p.teardown})
    check_steps(*sec, env, p.requires_.min_leds, errors);
  return errors;
}

}  // namespace ypsrig::rig::procedure
