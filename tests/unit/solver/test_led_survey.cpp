// Joint LED re-survey (solver/led_survey.hpp) on seeded synthetic rigs: the
// as-built test sensor as the golden unit, the 5 x 5 ceiling grid, an
// X-Y-Z-yaw stage within the sim rig's soft limits.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "as_built_sensor.hpp"
#include "ypsrig/solver/calibration.hpp"
#include "ypsrig/solver/led_survey.hpp"
#include "ypsrig/solver/pose.hpp"
#include "ypsrig/solver/tracking_study.hpp"

namespace ypsrig::solver {
namespace {

constexpr double kNoisePx = 0.05;       // reading noise (the TCD1304's 0.05 px)
constexpr double kSurveySigmaMm = 1.0;  // the "as surveyed" CSV's error per axis
constexpr int kSurveyPoses = 60;

// The sim rig's truth (fixtures/rigs/sim.yaml, world) and its drawing values.
const Rigid kSurveyMount =
    rigid_from_xyz_rpy(Vec3(0.35, -0.22, 85.40), {deg2rad(0.40), deg2rad(-0.03), deg2rad(0.05)});
const Rigid kSurveyBase =
    rigid_from_xyz_rpy(Vec3(2.50, -1.80, 0.60), {deg2rad(0.05), deg2rad(-0.02), deg2rad(0.01)});
const Rigid kSurveyMount0 = rigid_from_xyz_rpy(Vec3(0, 0, 85), {0, 0, 0});
const Rigid kSurveyBase0 = Rigid::identity();

std::vector<Rigid> stage_poses(std::uint64_t seed, int n) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> xy(-300, 300), z(0, 200), yaw(-kPi, kPi);
  std::vector<Rigid> K;
  for (int i = 0; i < n; ++i)
    K.push_back(rigid_from_xyz_rpy(Vec3(xy(rng), xy(rng), z(rng)), {yaw(rng), 0, 0}));
  return K;
}

// Readings of the true LEDs at Y K_i X by `truth`, noise sigma_px.
std::vector<LedSurveyPose> survey_readings(const Sensor& truth, const std::vector<Rigid>& K,
                                    const std::vector<Vec3>& leds, double sigma_px,
                                    std::uint64_t seed) {
  std::vector<LedSurveyPose> out;
  for (std::size_t i = 0; i < K.size(); ++i) {
    const Rigid T_body_world = (kSurveyBase * K[i] * kSurveyMount).inverse();
    std::vector<Vec3> body;
    for (const Vec3& p : leds) body.push_back(T_body_world.apply(p));
    LedSurveyPose pose{K[i], {}};
    for (auto& pt : synthetic_points(truth, body, sigma_px, seed * 1000 + i))
      pose.y_mm.push_back(std::move(pt.y_mm));
    out.push_back(std::move(pose));
  }
  return out;
}

LedSurveyPrior survey(const std::vector<Vec3>& truth, double sigma_mm, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01;
  LedSurveyPrior p;
  for (const Vec3& t : truth) {
    p.leds_world_mm.push_back(t + sigma_mm * Vec3(n01(rng), n01(rng), n01(rng)));
    p.leds_sigma_mm.push_back(Vec3::Constant(sigma_mm > 0 ? sigma_mm : kSurveySigmaMm));
  }
  p.T_world_base = {kSurveyBase0, 0.01, 5.0};
  p.T_flange_body = {kSurveyMount0, 0.01, 5.0};
  return p;
}

double rms_error(const std::vector<Vec3>& a, const std::vector<Vec3>& truth) {
  double s = 0;
  for (std::size_t j = 0; j < a.size(); ++j) s += (a[j] - truth[j]).squaredNorm();
  return std::sqrt(s / double(a.size()));
}

std::vector<Vec3> positions(const LedSurveyResult& r) {
  std::vector<Vec3> p;
  for (const auto& l : r.leds) p.push_back(l.p_world_mm);
  return p;
}

// The RMS error over LEDs of the re-surveyed positions, after the best rigid
// alignment onto the truth: what the readings fix (the LEDs' relative
// geometry), without the world frame that only the survey's priors fix.
double shape_error(const std::vector<Vec3>& a, const std::vector<Vec3>& truth) {
  const auto T = fit_rigid(a, truth);
  if (!T) return std::nan("");
  std::vector<Vec3> moved;
  for (const Vec3& p : a) moved.push_back(T->apply(p));
  return rms_error(moved, truth);
}

// sqrt(mean over LEDs of trace(covariance)): the propagated RMS error.
double predicted_rms(const LedSurveyResult& r) {
  double s = 0;
  for (const auto& l : r.leds) s += l.covariance.trace();
  return std::sqrt(s / double(r.leds.size()));
}

struct Scenario {
  Sensor golden = testing::as_built_sensor();
  std::vector<Vec3> truth = ceiling_led_grid();
  std::vector<LedSurveyPose> poses;
  LedSurveyPrior prior;

  Scenario(std::uint64_t seed, int n_poses, double noise_px, double survey_sigma_mm) {
    poses = survey_readings(golden, stage_poses(seed, n_poses), truth, noise_px, seed);
    prior = survey(truth, survey_sigma_mm, 100 + seed);
  }
};

// The re-survey cannot remove the survey's common error: the world frame is
// the survey's, fixed by its mean over 25 LEDs (1 mm / sqrt(25) = 0.2 mm per
// axis) and the matching rotation. That floor bounds the gain at ~3-5x for a
// 1 mm survey; measured 3.1x, 4.0x and 4.9x on seeds 1..3, so 2.5x with
// margin. The propagated sigma predicts the error (measured error / sigma
// 0.73, 0.89, 1.27 on these seeds: ~30 % scatter, the gauge being one draw
// per seed; 2 is 3 of those).
constexpr double kMinGain = 2.5;
constexpr double kMaxErrorOverPredicted = 2.0;
// The relative geometry is fixed by ~2800 readings of 0.05 px: measured
// 0.020-0.025 mm RMS after rigid alignment; 0.1 mm bounds it with margin and
// is 10x below the survey's error.
constexpr double kMaxShapeErrorMm = 0.1;

TEST(LedSurvey, ReSurveyIsCloserToTheTruthThanTheSurvey) {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    const Scenario sc(seed, kSurveyPoses, kNoisePx, kSurveySigmaMm);
    const auto t0 = std::chrono::steady_clock::now();
    const auto r = resurvey_leds(sc.golden, sc.poses, sc.prior, {});
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    ASSERT_TRUE(r) << r.error().describe();
    const auto& s = r->summary;
    ASSERT_TRUE(s.usable) << s.message;
    EXPECT_EQ(s.termination, LedSurveyTermination::kConverged);
    EXPECT_EQ(s.leds_resurveyed, 25);
    EXPECT_EQ(s.leds_kept_prior, 0);
    EXPECT_EQ(s.poses, kSurveyPoses);
    const double before = rms_error(sc.prior.leds_world_mm, sc.truth);
    const double after = rms_error(positions(*r), sc.truth);
    const double shape = shape_error(positions(*r), sc.truth);
    const double predicted = predicted_rms(*r);
    std::printf(
        "seed %d: rms %.3f -> %.3f mm (x%.1f; predicted %.3f), shape %.4f mm, %d readings, "
        "%.4f px, chi2/dof %.3f, %d it, %.0f ms\n",
        int(seed), before, after, before / after, predicted, shape, s.readings, s.rms_px,
        s.chi2_per_dof, s.iterations, ms);
    EXPECT_GT(before / after, kMinGain) << "seed " << seed << ": " << before << " -> " << after;
    EXPECT_LT(after, kMaxErrorOverPredicted * predicted) << "seed " << seed;
    EXPECT_LT(shape, kMaxShapeErrorMm) << "seed " << seed;
    EXPECT_NEAR(s.rms_px, kNoisePx, 0.2 * kNoisePx) << "the residual is the noise";
    EXPECT_NEAR(s.chi2_per_dof, 1.0, 0.2);
    for (const auto& l : r->leds) {
      EXPECT_TRUE(l.resurveyed);
      EXPECT_GE(l.poses_seen, 2);
      EXPECT_TRUE(l.covariance.allFinite());
      EXPECT_LT(l.covariance.trace(), 3 * kSurveySigmaMm * kSurveySigmaMm) << "below the prior";
    }
  }
}

// Noise-free readings and an exact survey, X and Y starting a few mm and
// 0.4 deg off under priors too weak to pull (1 m, 1 rad): the truth is then
// all but the minimum: measured 0.8e-6 mm on the LEDs and 1.2e-6 mm on the
// body poses, the 1 m priors' remaining pull on the world tilt; 1e-5 mm
// bounds it, 1e4 below the noisy fit's shape error. With the default 5 mm prior instead, Y's 3 mm
// offset tilts the world frame about the LEDs by 2e-5 rad (0.03 mm at the grid's corners, 0.04 mm
// at the sensor): the priors' optimum, not the truth.
constexpr double kSurveyExactMm = 1e-5;
constexpr double kSurveyExactRad = 1e-8;  // kSurveyExactMm at the 2 m LED distance, with margin

TEST(LedSurvey, NoiseFreeReadingsAndAnExactSurveyRecoverTheTruth) {
  Scenario sc(4, 40, 0.0, 0.0);
  sc.prior.T_world_base.sigma_mm = sc.prior.T_flange_body.sigma_mm = 1000;
  sc.prior.T_world_base.sigma_rad = sc.prior.T_flange_body.sigma_rad = 1;
  const auto r = resurvey_leds(sc.golden, sc.poses, sc.prior, {});
  ASSERT_TRUE(r) << r.error().describe();
  ASSERT_TRUE(r->summary.usable) << r->summary.message;
  double worst = 0;
  for (std::size_t j = 0; j < sc.truth.size(); ++j)
    worst = std::max(worst, (r->leds[j].p_world_mm - sc.truth[j]).norm());
  std::printf("noise-free: worst LED error %.2e mm, %d it\n", worst, r->summary.iterations);
  EXPECT_LT(worst, kSurveyExactMm);
  // X and Y trade along the yaw axis (the priors split it), but every body
  // pose Y K X is the truth.
  for (const auto& p : sc.poses) {
    const Rigid fit = r->T_world_base * p.T_base_flange * r->T_flange_body;
    const Rigid truth = kSurveyBase * p.T_base_flange * kSurveyMount;
    EXPECT_LT((fit.t - truth.t).norm(), kSurveyExactMm);
    // Through the quaternion: acos of the trace has a 2e-8 rad floor.
    EXPECT_LT(Eigen::AngleAxisd(fit.R.transpose() * truth.R).angle(), kSurveyExactRad);
  }
}

// Monte Carlo of the whole measurement (survey error and reading noise
// redrawn per trial, poses fixed): the spread of the re-surveyed LEDs matches
// the propagated covariance. 30 trials x 25 LEDs x 3 axes, but the common
// (gauge) error is shared by the LEDs of a trial, so only ~30 independent
// draws decide the ratio: its sampling error is ~1/sqrt(2 · 30) = 13 %; 1.35
// allows 2.5 of those either way. Measured: 1.04 (RMS error / RMS sigma) and
// mean NEES 3.07 per LED (3 expected). Relative to the other LEDs (after the
// best rigid alignment) the error is measured against led_shape_sigma_mm.
constexpr int kSurveyTrials = 30;
// 12 poses see every LED from several poses, and the ratio does not depend on
// how many: 40 gave 1.036 and 3.08, 12 gives 1.036 and 3.07, at 0.9 s instead
// of 3.3 s (104 s under ASan, the suite's longest test).
constexpr int kSurveyTrialPoses = 12;
constexpr double kSpreadFactor = 1.35;

TEST(LedSurvey, CovarianceMatchesTheMonteCarloSpread) {
  const Sensor golden = testing::as_built_sensor();
  const auto truth = ceiling_led_grid();
  const auto K = stage_poses(5, kSurveyTrialPoses);
  double err2 = 0, var = 0, nees = 0, shape2 = 0, shape_var = 0;
  int n = 0;
  for (int t = 0; t < kSurveyTrials; ++t) {
    const auto poses = survey_readings(golden, K, truth, kNoisePx, 5000 + std::uint64_t(t));
    const auto prior = survey(truth, kSurveySigmaMm, 7000 + std::uint64_t(t));
    const auto r = resurvey_leds(golden, poses, prior, {});
    ASSERT_TRUE(r) << r.error().describe();
    ASSERT_TRUE(r->summary.usable) << "trial " << t << ": " << r->summary.message;
    for (std::size_t j = 0; j < truth.size(); ++j) {
      const Vec3 e = r->leds[j].p_world_mm - truth[j];
      const Mat3& C = r->leds[j].covariance;
      err2 += e.squaredNorm();
      var += C.trace();
      nees += e.dot(C.ldlt().solve(e));
      ++n;
    }
    // Relative to the other LEDs: the error after the best rigid alignment
    // against led_shape_sigma_mm (its largest axis, 3 axes).
    const auto T = fit_rigid(positions(*r), truth);
    ASSERT_TRUE(T);
    const auto shape_sigma = led_shape_sigma_mm(*r);
    for (std::size_t j = 0; j < truth.size(); ++j) {
      shape2 += (T->apply(r->leds[j].p_world_mm) - truth[j]).squaredNorm();
      shape_var += 3 * shape_sigma[j] * shape_sigma[j];
    }
  }
  const double shape_ratio = std::sqrt(shape2 / shape_var);
  const double ratio = std::sqrt(err2 / var);
  std::printf(
      "Monte Carlo: RMS error / RMS sigma %.3f, mean NEES %.2f (3 expected), "
      "RMS sigma %.3f mm; relative to the other LEDs: RMS error / RMS shape sigma %.3f, "
      "RMS shape sigma %.4f mm\n",
      ratio, nees / n, std::sqrt(var / n), shape_ratio, std::sqrt(shape_var / n / 3));
  EXPECT_LT(ratio, kSpreadFactor);
  EXPECT_GT(ratio, 1.0 / kSpreadFactor);
  EXPECT_LT(nees / n, 3.0 * kSpreadFactor * kSpreadFactor);
  EXPECT_GT(nees / n, 3.0 / (kSpreadFactor * kSpreadFactor));
  // The shape sigma is the largest axis', so it may overstate the mean of the
  // three by up to sqrt(3), never understate it: measured 0.651.
  EXPECT_LT(shape_ratio, kSpreadFactor);
  EXPECT_GT(shape_ratio, 1.0 / (std::sqrt(3.0) * kSpreadFactor));
}

TEST(LedSurvey, AnLedSeenFromOnePoseKeepsItsPriorAndIsFlagged) {
  Scenario sc(6, 40, kNoisePx, kSurveySigmaMm);
  constexpr std::size_t kLed = 7;
  bool kept = false;
  for (auto& p : sc.poses) {
    bool any = false;
    for (const auto& y : p.y_mm[kLed]) any = any || (y && std::isfinite(*y));
    if (any && !kept)
      kept = true;  // the first pose that saw it keeps its readings
    else
      p.y_mm[kLed].clear();  // not lit
  }
  ASSERT_TRUE(kept);
  const auto r = resurvey_leds(sc.golden, sc.poses, sc.prior, {});
  ASSERT_TRUE(r) << r.error().describe();
  const auto& s = r->summary;
  EXPECT_FALSE(s.usable);
  EXPECT_EQ(s.termination, LedSurveyTermination::kConverged);
  EXPECT_EQ(s.leds_kept_prior, 1);
  EXPECT_EQ(s.leds_resurveyed, 24);
  EXPECT_NE(s.message.find("7 (1 poses"), std::string::npos) << s.message;
  const auto& led = r->leds[kLed];
  EXPECT_FALSE(led.resurveyed);
  EXPECT_EQ(led.poses_seen, 1);
  EXPECT_EQ(led.p_world_mm, sc.prior.leds_world_mm[kLed]);
  EXPECT_TRUE(led.covariance.isApprox(Mat3::Identity() * kSurveySigmaMm * kSurveySigmaMm));
  EXPECT_TRUE(std::isnan(led.rms_px));
  for (std::size_t j = 0; j < r->leds.size(); ++j)
    if (j != kLed) {
      EXPECT_TRUE(r->leds[j].resurveyed) << j;
    }
}

TEST(LedSurvey, NoReadingsAtAllLeaveEverythingAtThePrior) {
  Scenario sc(10, 3, kNoisePx, kSurveySigmaMm);
  for (auto& p : sc.poses)
    for (auto& y : p.y_mm) y.clear();
  const auto r = resurvey_leds(sc.golden, sc.poses, sc.prior, {});
  ASSERT_TRUE(r) << r.error().describe();
  EXPECT_FALSE(r->summary.usable);
  EXPECT_EQ(r->summary.leds_kept_prior, 25);
  EXPECT_EQ(r->summary.readings, 0);
  EXPECT_EQ(positions(*r), sc.prior.leds_world_mm);
  EXPECT_TRUE(r->T_world_base.t.isApprox(kSurveyBase0.t));
  // Y and X keep their priors' covariance: sigma^2 on the diagonal.
  EXPECT_NEAR(r->base_covariance(0, 0), 1e-4, 1e-12);
  EXPECT_NEAR(r->mount_covariance(5, 5), 25.0, 1e-9);
}

TEST(LedSurvey, AFixedMountIsHeldAtItsPrior) {
  Scenario sc(7, 40, kNoisePx, kSurveySigmaMm);
  sc.prior.T_flange_body.nominal = kSurveyMount;
  LedSurveyOptions o;
  o.solve_mount = false;
  const auto r = resurvey_leds(sc.golden, sc.poses, sc.prior, o);
  ASSERT_TRUE(r) << r.error().describe();
  ASSERT_TRUE(r->summary.usable) << r->summary.message;
  EXPECT_EQ(r->T_flange_body.t, kSurveyMount.t);
  EXPECT_EQ(r->T_flange_body.R, kSurveyMount.R);
  EXPECT_TRUE(r->mount_covariance.isZero());
  EXPECT_TRUE(r->base_covariance.allFinite());
  EXPECT_GT(r->base_covariance.diagonal().minCoeff(), 0);
  EXPECT_GT(rms_error(sc.prior.leds_world_mm, sc.truth) / rms_error(positions(*r), sc.truth),
            kMinGain);
}

// A golden sensor that is not the one that read (the nominal model for the
// as-built unit: 1 % focal error, 0.2 mm offsets) leaves residuals far above
// the noise: not usable, and the message says why.
TEST(LedSurvey, AWrongSensorModelIsNotUsable) {
  const Scenario sc(8, 40, kNoisePx, kSurveySigmaMm);
  const auto r = resurvey_leds(paper_prototype_sensor(), sc.poses, sc.prior, {});
  ASSERT_TRUE(r) << r.error().describe();
  EXPECT_FALSE(r->summary.usable);
  EXPECT_GT(r->summary.rms_px, 3 * kNoisePx);
  EXPECT_NE(r->summary.message.find("does not describe"), std::string::npos) << r->summary.message;
}

TEST(LedSurvey, InvalidInputNamesTheFieldAndValue) {
  const Scenario sc(9, 5, kNoisePx, kSurveySigmaMm);
  auto expect_invalid = [&](const std::vector<LedSurveyPose>& poses, const LedSurveyPrior& prior,
                            const LedSurveyOptions& o, const std::string& needle) {
    const auto r = resurvey_leds(sc.golden, poses, prior, o);
    ASSERT_FALSE(r) << needle;
    EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
    EXPECT_NE(r.error().message.find(needle), std::string::npos) << r.error().message;
  };
  const LedSurveyOptions ok;
  {
    LedSurveyOptions o;
    o.sigma_px = 0;
    expect_invalid(sc.poses, sc.prior, o, "options.sigma_px is 0");
    o = {};
    o.min_poses_per_led = 0;
    expect_invalid(sc.poses, sc.prior, o, "min_poses_per_led is 0");
  }
  {
    auto prior = sc.prior;
    prior.leds_sigma_mm[3] = Vec3(1, 0, 1);
    expect_invalid(sc.poses, prior, ok, "prior.leds_sigma_mm[3] is (1, 0, 1)");
    prior = sc.prior;
    prior.leds_sigma_mm.pop_back();
    expect_invalid(sc.poses, prior, ok, "prior.leds_sigma_mm has 24 entries for 25 LEDs");
    prior = sc.prior;
    prior.leds_world_mm[2].x() = std::nan("");
    expect_invalid(sc.poses, prior, ok, "prior.leds_world_mm[2] is (nan");
    prior = sc.prior;
    prior.T_world_base.sigma_mm = -1;
    expect_invalid(sc.poses, prior, ok, "prior.T_world_base.sigma_mm is -1");
    prior = sc.prior;
    prior.T_flange_body.nominal.R(0, 0) = 2;
    expect_invalid(sc.poses, prior, ok, "prior.T_flange_body.nominal.R is not a rotation");
    prior = sc.prior;
    prior.leds_world_mm.clear();
    prior.leds_sigma_mm.clear();
    expect_invalid(sc.poses, prior, ok, "prior.leds_world_mm is empty");
  }
  {
    expect_invalid({}, sc.prior, ok, "poses is empty");
    auto poses = sc.poses;
    poses[1].y_mm.pop_back();
    expect_invalid(poses, sc.prior, ok, "poses[1].y_mm has 24 LEDs, the prior 25");
    poses = sc.poses;
    poses[2].y_mm[4].push_back(0.0);
    expect_invalid(poses, sc.prior, ok, "poses[2].y_mm[4] has 4 readings for 3 units");
    poses = sc.poses;
    poses[0].y_mm[5][1] = std::numeric_limits<double>::infinity();
    expect_invalid(poses, sc.prior, ok, "poses[0].y_mm[5][1] is inf");
    poses = sc.poses;
    poses[3].T_base_flange.t.z() = std::nan("");
    expect_invalid(poses, sc.prior, ok, "poses[3].T_base_flange is not finite");
  }
}

}  // namespace
}  // namespace ypsrig::solver
