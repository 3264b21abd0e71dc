#include "ypsrig/solver/tracking_study.hpp"

#include <cmath>
#include <random>

namespace ypsrig::solver {

Rigid trajectory_pose(const TrajectoryOptions& tr, double t) {
  Rigid T = tr.start;
  switch (tr.kind) {
    case TrajectoryKind::kLine:
      T.t += tr.direction * (tr.speed_mm_s * t);
      break;
    case TrajectoryKind::kArc: {
      const Vec3 left = Vec3::UnitZ().cross(tr.direction);
      const double phi = tr.speed_mm_s / tr.radius_mm * t;
      T.t += tr.radius_mm * (left * (1 - std::cos(phi)) + tr.direction * std::sin(phi));
      break;
    }
    case TrajectoryKind::kLissajous:
      T.t += Vec3(tr.amplitude_x_mm * std::sin(2 * kPi * tr.frequency_x_hz * t),
                  tr.amplitude_y_mm * std::sin(2 * kPi * tr.frequency_y_hz * t + tr.phase_rad), 0);
      break;
  }
  T.R = rotation_from_vector(Vec3(0, 0, tr.yaw_rate_rad_s * t)) * tr.start.R;
  return T;
}

MotionScenario simulate_motion(const Sensor& sensor, const std::vector<Vec3>& leds,
                               const MotionScenarioOptions& o) {
  MotionScenario s;
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> noise(0.0, o.sigma_y_mm);
  const auto n = static_cast<long long>(std::floor(o.duration_s * o.flash_rate_hz));
  std::size_t next = 0;
  for (long long k = 0; k < n && !leds.empty(); ++k) {
    const double t = static_cast<double>(k) / o.flash_rate_hz;
    const Rigid T = trajectory_pose(o.trajectory, t);
    const Rigid T_body_world = T.inverse();
    // The next LED in round-robin order that enough units see.
    for (std::size_t tries = 0; tries < leds.size(); ++tries, next = (next + 1) % leds.size()) {
      const Vec3 p = T_body_world.apply(leds[next]);
      Flash f{t, next, {}};
      int units = 0;
      for (std::size_t i = 0; i < sensor.size(); ++i) {
        auto y = sensor.reading_mm(i, p);
        if (y) {
          *y += noise(rng);
          ++units;
        }
        f.y_mm.push_back(y);
      }
      if (units < o.min_units_seen) continue;
      s.flashes.push_back(std::move(f));
      s.truth.push_back(T);
      next = (next + 1) % leds.size();
      break;
    }
  }
  return s;
}

TrackingEvaluation evaluate_tracking(const Sensor& sensor, const std::vector<Vec3>& leds,
                                     const MotionScenario& sc, const TrackerOptions& to,
                                     double skip_s, int window) {
  TrackingEvaluation ev;
  auto tracker = ScaatTracker::create(sensor, leds, to);
  if (!tracker) return ev;
  double se = 0, sa = 0, nees = 0, worst = 0;
  for (std::size_t k = 0; k < sc.flashes.size(); ++k) {
    const TrackUpdate u = tracker->update(sc.flashes[k]);
    if (!has_estimate(u.status) || sc.flashes[k].t_s < skip_s) continue;
    const double e = (u.T_world_body.t - sc.truth[k].t).norm();
    se += e * e;
    worst = std::max(worst, e);
    sa += rotation_vector(sc.truth[k].R.transpose() * u.T_world_body.R).squaredNorm();
    nees += e * e / u.pose_covariance.block<3, 3>(3, 3).trace();
    ++ev.flashes_evaluated;
  }
  ev.summary = tracker->summary();
  if (ev.flashes_evaluated > 0) {
    const double n = ev.flashes_evaluated;
    ev.filter_position_rms_mm = std::sqrt(se / n);
    ev.filter_position_max_mm = worst;
    ev.filter_attitude_rms_rad = std::sqrt(sa / n);
    ev.filter_position_nees = nees / n;
  }

  const auto w = static_cast<std::size_t>(std::max(window, 1));
  PoseOptions po;
  po.sigma_y_mm = to.sigma_y_mm;
  double so = 0, soa = 0;
  for (std::size_t end = w; end <= sc.flashes.size(); ++end) {
    if (sc.flashes[end - 1].t_s < skip_s) continue;
    std::vector<LedObservation> obs;
    for (std::size_t k = end - w; k < end; ++k)
      obs.push_back({leds[sc.flashes[k].led], sc.flashes[k].y_mm});
    const PoseResult r = solve_pose_direct(sensor, obs, po);
    if (r.status != PoseStatus::kOk) continue;
    so += (r.T_world_body.t - sc.truth[end - 1].t).squaredNorm();
    soa += rotation_vector(sc.truth[end - 1].R.transpose() * r.T_world_body.R).squaredNorm();
    ++ev.one_shot_windows;
  }
  if (ev.one_shot_windows > 0) {
    ev.one_shot_position_rms_mm = std::sqrt(so / ev.one_shot_windows);
    ev.one_shot_attitude_rms_rad = std::sqrt(soa / ev.one_shot_windows);
  }

  if (sc.flashes.size() >= w) {
    std::vector<Vec3> last;
    for (std::size_t k = sc.flashes.size() - w; k < sc.flashes.size(); ++k)
      last.push_back(leds[sc.flashes[k].led]);
    const auto crb = pose_crb(sensor, sc.truth.back(), last, to.sigma_y_mm);
    if (crb) ev.crb_position_rms_mm = std::sqrt(crb->block<3, 3>(3, 3).trace());
  }
  return ev;
}

std::vector<Vec3> ceiling_led_grid() {
  std::vector<Vec3> leds;
  for (int j = 0; j < 5; ++j)
    for (int i = 0; i < 5; ++i) {
      const double k = 5 * j + i;
      leds.emplace_back(-1000 + 500 * i + 3 * std::sin(7 * k),
                        -1000 + 500 * j + 3 * std::cos(5 * k), 2100 + 5 * std::sin(3 * k));
    }
  return leds;
}

}  // namespace ypsrig::solver
