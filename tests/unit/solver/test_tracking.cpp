// The SCAAT tracker (solver/tracking.hpp): its Jacobians against finite
// differences, its accuracy in motion against the static Cramér–Rao bound and
// the one-shot solver, gating, loss and recovery, hostile input, and the LED
// autocalibration.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "as_built_sensor.hpp"
#include "ypsrig/solver/tracking.hpp"
#include "ypsrig/solver/tracking_study.hpp"

namespace ypsrig::solver {
namespace {

using testing::as_built_sensor;

// Error-state difference a ⊟ b with tracking.hpp's layout.
StateVec local(const TrackState& a, const TrackState& b, MotionModel m) {
  StateVec d = StateVec::Zero(state_dim(m));
  d.segment<3>(track_state::kAttitude) =
      rotation_vector(b.T_world_body().R.transpose() * a.T_world_body().R);
  d.segment<3>(track_state::kPosition) = a.t_world_mm - b.t_world_mm;
  d.segment<3>(track_state::kVelocity) = a.v_world_mm_s - b.v_world_mm_s;
  d.segment<3>(track_state::kAngularVelocity) = a.w_body_rad_s - b.w_body_rad_s;
  if (m == MotionModel::kConstantAcceleration)
    d.segment<3>(track_state::kAcceleration) = a.a_world_mm_s2 - b.a_world_mm_s2;
  return d;
}

TrackState moving_state() {
  TrackState x;
  const Rigid T = rigid_from_xyz_rpy(Vec3(40, -30, 50), {deg2rad(37), deg2rad(4), deg2rad(-6)});
  x.q_world_body = Quat(T.R);
  x.t_world_mm = T.t;
  x.v_world_mm_s = Vec3(190, -40, 10);
  x.w_body_rad_s = Vec3(0.05, -0.1, 0.5);
  x.a_world_mm_s2 = Vec3(-240, 100, 5);
  return x;
}

TEST(Tracking, ReadingJacobianMatchesFiniteDifferences) {
  const Sensor s = as_built_sensor();
  const Rigid T = moving_state().T_world_body();
  const Vec3 led(250, 100, 2000);
  // Central differences: steps small against the curvature, large against round-off.
  const double h_rot = 1e-6, h_mm = 1e-3, tol = 1e-7;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const auto p = predict_reading(s.units[i], T, led);
    ASSERT_TRUE(p);
    for (int j = 0; j < 9; ++j) {
      const double h = j < 3 ? h_rot : h_mm;
      auto at = [&](double sign) {
        Rigid Tp = T;
        Vec3 A = led;
        Vec3 e = Vec3::Zero();
        e(j % 3) = sign * h;
        if (j < 3)
          Tp.R = T.R * rotation_from_vector(e);
        else if (j < 6)
          Tp.t += e;
        else
          A += e;
        return predict_reading(s.units[i], Tp, A)->y_mm;
      };
      const double fd = (at(+1) - at(-1)) / (2 * h);
      EXPECT_NEAR(p->jacobian(j), fd, tol) << "unit " << i << " column " << j;
    }
  }
}

TEST(Tracking, TransitionJacobianMatchesFiniteDifferences) {
  const double dt = 0.01;
  const double h = 1e-6;
  // First-order model: the residual is O(h) in the error-state curvature.
  const double tol = 1e-5;
  for (MotionModel m : {MotionModel::kConstantVelocity, MotionModel::kConstantAcceleration}) {
    const TrackState x = moving_state();
    const int n = state_dim(m);
    const StateMat F = transition_jacobian(x, dt, m);
    const TrackState fx = propagate(x, dt, m);
    for (int j = 0; j < n; ++j) {
      StateVec e = StateVec::Zero(n);
      e(j) = h;
      StateVec em = -e;
      const StateVec col = (local(propagate(retract(x, e, m), dt, m), fx, m) -
                            local(propagate(retract(x, em, m), dt, m), fx, m)) /
                           (2 * h);
      for (int i = 0; i < n; ++i)
        EXPECT_NEAR(F(i, j), col(i), tol) << to_string(m) << " F(" << i << "," << j << ")";
    }
  }
}

TEST(Tracking, OptionsAreValidatedAndCreateNamesTheProblem) {
  TrackerOptions o;
  std::string why;
  EXPECT_TRUE(o.IsValid(&why)) << why;
  o.sigma_y_mm = -1;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("sigma_y_mm"), std::string::npos) << why;
  o = {};
  o.gate_probability = 1.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("gate_probability"), std::string::npos) << why;
  o = {};
  o.q_jerk_mm2_s5 = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(o.IsValid(&why));
  o = {};
  o.init_flashes = 1;
  EXPECT_FALSE(o.IsValid(&why));

  const auto bad = ScaatTracker::create(paper_prototype_sensor(), {}, {});
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("no LEDs"), std::string::npos);
  const auto nan_led = ScaatTracker::create(paper_prototype_sensor(), {Vec3(0, 0, std::nan(""))});
  ASSERT_FALSE(nan_led);
  EXPECT_NE(nan_led.error().message.find("non-finite"), std::string::npos);
}

// The tests' moving scenarios: 2 s at 200 flashes/s under the 5 x 5 ceiling grid.
MotionScenarioOptions scenario(TrajectoryKind kind, std::uint64_t seed) {
  MotionScenarioOptions mo;
  mo.seed = seed;
  mo.trajectory.kind = kind;
  mo.trajectory.speed_mm_s = 190;
  mo.trajectory.start.t = Vec3(-150, -50, 50);
  if (kind == TrajectoryKind::kArc) {
    mo.trajectory.radius_mm = 150;
    mo.trajectory.start.t = Vec3(0, -150, 50);
  }
  return mo;
}
MotionScenarioOptions yawing(std::uint64_t seed) {
  MotionScenarioOptions mo = scenario(TrajectoryKind::kLine, seed);
  mo.trajectory.direction = Vec3(1, 1, 0).normalized();
  mo.trajectory.start.t = Vec3(-150, -150, 50);
  mo.trajectory.yaw_rate_rad_s = 0.5;
  return mo;
}

// The goal of issue 18: within 1.5x the static CRB of the last window's LEDs.
constexpr double kCrbFactor = 1.5;
// What "ruined" means for the one-shot solve: at least 20x the same bound
// (measured: ~100x; the window spans 15 ms of motion, 2.9 mm and 7.5 mrad).
constexpr double kOneShotRuinedFactor = 20.0;
constexpr double kSettleS = 1.0;  // errors counted after the filter settled
constexpr int kWindow = 4;        // the one-shot's (and the tracker's initial) window

void expect_tracks_within_crb(const char* name, const MotionScenarioOptions& mo) {
  const Sensor s = paper_prototype_sensor();
  const auto leds = ceiling_led_grid();
  const MotionScenario sc = simulate_motion(s, leds, mo);
  ASSERT_EQ(sc.flashes.size(), 400u) << name;
  const TrackingEvaluation ev = evaluate_tracking(s, leds, sc, TrackerOptions{}, kSettleS, kWindow);
  ASSERT_GT(ev.flashes_evaluated, 190) << name;
  ASSERT_TRUE(std::isfinite(ev.crb_position_rms_mm)) << name;
  std::printf(
      "%-8s filter %.3f mm (%.2fx CRB %.3f mm), %.2e rad; one-shot over %d flashes %.2f mm "
      "(%.0fx), %.2e rad; NEES %.2f; gated %lld lost %lld\n",
      name, ev.filter_position_rms_mm, ev.filter_position_rms_mm / ev.crb_position_rms_mm,
      ev.crb_position_rms_mm, ev.filter_attitude_rms_rad, kWindow, ev.one_shot_position_rms_mm,
      ev.one_shot_position_rms_mm / ev.crb_position_rms_mm, ev.one_shot_attitude_rms_rad,
      ev.filter_position_nees, static_cast<long long>(ev.summary.gated_flashes),
      static_cast<long long>(ev.summary.lost));
  EXPECT_LE(ev.filter_position_rms_mm, kCrbFactor * ev.crb_position_rms_mm) << name;
  EXPECT_GE(ev.one_shot_position_rms_mm, kOneShotRuinedFactor * ev.crb_position_rms_mm) << name;
  EXPECT_EQ(ev.summary.lost, 0) << name;
  EXPECT_EQ(ev.summary.bad_input, 0) << name;
}

TEST(Tracking, LineAt190MmPerSecondWithinTheStaticCrb) {
  for (std::uint64_t seed : {1u, 2u, 3u})
    expect_tracks_within_crb("line", scenario(TrajectoryKind::kLine, seed));
}

TEST(Tracking, ArcAt190MmPerSecondWithinTheStaticCrb) {
  for (std::uint64_t seed : {1u, 2u, 3u})
    expect_tracks_within_crb("arc", scenario(TrajectoryKind::kArc, seed));
}

TEST(Tracking, YawingAtHalfARadianPerSecondWithinTheStaticCrb) {
  for (std::uint64_t seed : {1u, 2u, 3u}) expect_tracks_within_crb("yawing", yawing(seed));
}

TEST(Tracking, CovarianceIsConsistentWithTheErrors) {
  const Sensor s = paper_prototype_sensor();
  const auto leds = ceiling_led_grid();
  const MotionScenario sc = simulate_motion(s, leds, scenario(TrajectoryKind::kLine, 4));
  const TrackingEvaluation ev = evaluate_tracking(s, leds, sc, TrackerOptions{}, kSettleS, kWindow);
  // Mean |e|^2 / trace(P_pos): 1 for a consistent filter. The process noise
  // covers manoeuvres this line does not make, so the covariance is allowed
  // to be pessimistic by 5x but never optimistic by more than 1.5x.
  EXPECT_GT(ev.filter_position_nees, 0.2);
  EXPECT_LT(ev.filter_position_nees, 1.5);
}

// Tracks one scenario flash by flash, applying `edit` to each flash first.
template <typename Edit>
std::vector<TrackUpdate> track(const Sensor& s, const std::vector<Vec3>& leds,
                               const MotionScenario& sc, const TrackerOptions& o, Edit edit,
                               TrackerSummary* summary = nullptr) {
  auto tracker = ScaatTracker::create(s, leds, o);
  EXPECT_TRUE(tracker);
  std::vector<TrackUpdate> out;
  for (std::size_t k = 0; k < sc.flashes.size(); ++k) {
    Flash f = sc.flashes[k];
    edit(k, f);
    out.push_back(tracker->update(f));
  }
  if (summary) *summary = tracker->summary();
  return out;
}

double rms_error_after(const std::vector<TrackUpdate>& u, const MotionScenario& sc, double t0) {
  double se = 0;
  int n = 0;
  for (std::size_t k = 0; k < u.size(); ++k) {
    if (!has_estimate(u[k].status) || sc.flashes[k].t_s < t0) continue;
    se += (u[k].T_world_body.t - sc.truth[k].t).squaredNorm();
    ++n;
  }
  return n ? std::sqrt(se / n) : std::nan("");
}

TEST(Tracking, UpdatesWithOneOrTwoUnitsWhenOnlyThoseSeeTheLed) {
  const Sensor s = paper_prototype_sensor();
  const auto leds = ceiling_led_grid();
  const MotionScenario sc = simulate_motion(s, leds, scenario(TrajectoryKind::kArc, 5));
  // After the start, every flash loses one or two units' readings in turn.
  TrackerSummary sum;
  const auto u = track(
      s, leds, sc, TrackerOptions{},
      [](std::size_t k, Flash& f) {
        if (k < 20) return;
        f.y_mm[k % 3].reset();
        if (k % 2 == 0) f.y_mm[(k + 1) % 3].reset();
      },
      &sum);
  int single = 0, pair = 0;
  for (std::size_t k = 20; k < u.size(); ++k) {
    ASSERT_EQ(u[k].status, TrackStatus::kTracking) << "flash " << k << ": " << u[k].message;
    (u[k].readings_used == 1 ? single : pair) += 1;
  }
  EXPECT_GT(single, 150);
  EXPECT_GT(pair, 150);
  // Half the information: the error grows, but stays at the millimetre level.
  const double kDegradedLimitMm = 1.0;
  EXPECT_LT(rms_error_after(u, sc, kSettleS), kDegradedLimitMm);
  EXPECT_EQ(sum.lost, 0);
}

TEST(Tracking, ReflectionsAreGatedCountedAndDoNotMoveTheEstimate) {
  const Sensor s = paper_prototype_sensor();
  const auto leds = ceiling_led_grid();
  const MotionScenario sc = simulate_motion(s, leds, scenario(TrajectoryKind::kLine, 6));
  const double kReflectionMm = 40 * s.ccd.pitch_mm;  // a second image 40 px away
  TrackerSummary clean_sum, sum;
  const auto clean = track(
      s, leds, sc, TrackerOptions{}, [](std::size_t, Flash&) {}, &clean_sum);
  int injected_readings = 0, injected_flashes = 0;
  const auto u = track(
      s, leds, sc, TrackerOptions{},
      [&](std::size_t k, Flash& f) {
        if (k < 40) return;
        if (k % 10 == 0) {  // one unit reads a reflection
          *f.y_mm[k % 3] += kReflectionMm;
          ++injected_readings;
        } else if (k % 10 == 5) {  // the whole flash is of another LED
          f.led = (f.led + 1) % 25;
          ++injected_flashes;
        }
      },
      &sum);
  int partly = 0, gated = 0;
  for (std::size_t k = 40; k < u.size(); ++k) {
    if (k % 10 == 0) {
      EXPECT_EQ(u[k].status, TrackStatus::kPartlyGated) << k;
      EXPECT_EQ(u[k].readings_gated, 1) << k;
      partly += u[k].status == TrackStatus::kPartlyGated;
    } else if (k % 10 == 5) {
      EXPECT_EQ(u[k].status, TrackStatus::kGated) << k;
      gated += u[k].status == TrackStatus::kGated;
    }
  }
  EXPECT_EQ(partly, injected_readings);
  EXPECT_EQ(gated, injected_flashes);
  EXPECT_EQ(sum.gated_flashes - clean_sum.gated_flashes, injected_flashes);
  EXPECT_EQ(sum.gated_readings - clean_sum.gated_readings,
            injected_readings + 3 * injected_flashes);
  // Fewer good readings, no pull from the bad ones: within 1.3x the clean run.
  const double kOutlierCostFactor = 1.3;
  EXPECT_LT(rms_error_after(u, sc, kSettleS),
            kOutlierCostFactor * rms_error_after(clean, sc, kSettleS));
  EXPECT_EQ(sum.lost, 0);
}

TEST(Tracking, LosesTrackAfterRejectedFlashesAndRecovers) {
  const Sensor s = paper_prototype_sensor();
  const auto leds = ceiling_led_grid();
  const MotionScenario sc = simulate_motion(s, leds, scenario(TrajectoryKind::kLine, 7));
  TrackerOptions o;
  TrackerSummary sum;
  // Flashes 100..129 all come back with the wrong LED id: a wiring fault.
  const auto u = track(
      s, leds, sc, o,
      [](std::size_t k, Flash& f) {
        if (k >= 100 && k < 130) f.led = (f.led + 7) % 25;
      },
      &sum);
  const std::size_t lost_at = 100 + static_cast<std::size_t>(o.max_consecutive_rejected) - 1;
  EXPECT_EQ(u[lost_at].status, TrackStatus::kLost);
  EXPECT_NE(u[lost_at].message.find("in a row"), std::string::npos) << u[lost_at].message;
  EXPECT_GE(sum.lost, 1);
  // Re-acquired after the fault (the static window may need a few tries on wrong ids).
  EXPECT_EQ(u.back().status, TrackStatus::kTracking);
  EXPECT_LT((u.back().T_world_body.t - sc.truth.back().t).norm(), 1.0);
}

TEST(Tracking, HostileInputGivesAStatusNeverACrash) {
  const Sensor s = paper_prototype_sensor();
  const auto leds = ceiling_led_grid();
  const MotionScenario sc = simulate_motion(s, leds, scenario(TrajectoryKind::kLine, 8));
  auto tracker = ScaatTracker::create(s, leds);
  ASSERT_TRUE(tracker);
  for (std::size_t k = 0; k < 20; ++k) tracker->update(sc.flashes[k]);
  ASSERT_TRUE(tracker->tracking());
  const double inf = std::numeric_limits<double>::infinity();
  Flash f = sc.flashes[20];
  auto expect_bad = [&](Flash g, const std::string& says) {
    const TrackUpdate u = tracker->update(g);
    EXPECT_EQ(u.status, TrackStatus::kBadInput) << says;
    EXPECT_NE(u.message.find(says), std::string::npos) << u.message;
    EXPECT_TRUE(tracker->tracking());
  };
  for (double t : {std::nan(""), inf, -inf}) {
    Flash g = f;
    g.t_s = t;
    expect_bad(g, "not finite");
  }
  Flash back = f;
  back.t_s = sc.flashes[10].t_s;
  expect_bad(back, "before the previous");
  Flash led = f;
  led.led = 25;
  expect_bad(led, "LED index 25");
  Flash few = f;
  few.y_mm.pop_back();
  expect_bad(few, "2 readings");
  Flash huge = f;
  huge.y_mm[0] = 1e300;
  expect_bad(huge, "off the CCD");
  EXPECT_EQ(tracker->summary().bad_input, 7);
  // Unseen (NaN) readings are not bad input: the flash coasts.
  Flash blind = f;
  for (auto& y : blind.y_mm) y = std::nan("");
  EXPECT_EQ(tracker->update(blind).status, TrackStatus::kCoasting);
  // The good flash after all that is still taken.
  EXPECT_EQ(tracker->update(sc.flashes[21]).status, TrackStatus::kTracking);
  // A gap longer than max_gap_s loses the track and starts a new window.
  Flash late = sc.flashes[22];
  late.t_s += 10.0;
  const TrackUpdate u = tracker->update(late);
  EXPECT_EQ(u.status, TrackStatus::kLost);
  EXPECT_NE(u.message.find("gap"), std::string::npos) << u.message;
  EXPECT_FALSE(tracker->tracking());
}

TEST(Tracking, LedRefinementShrinksTheSurveyErrors) {
  const Sensor s = paper_prototype_sensor();
  const auto truth = ceiling_led_grid();
  // The survey the tracker gets: each LED off by ~1 mm per axis (seeded).
  std::mt19937_64 rng(18);
  std::normal_distribution<double> survey(0.0, 1.0);
  std::vector<Vec3> surveyed = truth;
  for (auto& p : surveyed) p += Vec3(survey(rng), survey(rng), survey(rng));
  MotionScenarioOptions mo = yawing(9);
  mo.duration_s = 4.0;
  mo.trajectory.speed_mm_s = 80;  // 320 mm in 4 s: the same LEDs from many places
  const MotionScenario sc = simulate_motion(s, truth, mo);

  TrackerOptions plain;
  plain.led_sigma_mm = 1.0;
  TrackerOptions refine = plain;
  refine.refine_leds = true;
  auto tracker = ScaatTracker::create(s, surveyed, refine);
  ASSERT_TRUE(tracker);
  for (const Flash& f : sc.flashes) tracker->update(f);
  // LEDs flashed: their refined positions are closer to the truth in the
  // directions the sensor sees well (horizontal; the depth is weak at 2 m).
  double before = 0, after = 0;
  int used = 0;
  for (std::size_t k = 0; k < truth.size(); ++k) {
    if (tracker->led_sigma_mm(k).x() > 0.99 * plain.led_sigma_mm) continue;  // never updated
    before += (surveyed[k] - truth[k]).head<2>().squaredNorm();
    after += (tracker->leds_world_mm()[k] - truth[k]).head<2>().squaredNorm();
    ++used;
  }
  ASSERT_GE(used, 6);
  std::printf("refined %d LEDs: horizontal RMS %.3f -> %.3f mm\n", used, std::sqrt(before / used),
              std::sqrt(after / used));
  EXPECT_LT(after, 0.5 * before);
  EXPECT_EQ(tracker->summary().lost, 0);
  // And without refinement the LED positions stay as surveyed.
  auto fixed = ScaatTracker::create(s, surveyed, plain);
  ASSERT_TRUE(fixed);
  for (const Flash& f : sc.flashes) fixed->update(f);
  EXPECT_EQ(fixed->leds_world_mm()[12], surveyed[12]);
}

}  // namespace
}  // namespace ypsrig::solver
