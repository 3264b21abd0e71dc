#include <gtest/gtest.h>

#include <random>

#include "as_built_sensor.hpp"
#include "ypsrig/solver/pose.hpp"

#include "observe_util.hpp"

namespace ypsrig::solver {
namespace {

// Three LEDs on a ceiling ~2 m above the stage, a triangle of 250 mm radius.
std::vector<Vec3> ceiling_leds() {
  return {Vec3(250, 0, 2000), Vec3(-125, 216.5, 2010), Vec3(-125, -216.5, 1990)};
}

using testing::observe;

bool all_seen(const std::vector<LedObservation>& obs) {
  for (const auto& o : obs)
    for (const auto& y : o.y_mm)
      if (!y) return false;
  return true;
}

// Any yaw, tilt <= 10 deg about a random horizontal axis, near the stage origin.
Rigid random_pose(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> xy(-150, 150), z(0, 100), yaw(-kPi, kPi),
      tilt(0, deg2rad(10)), azimuth(0, 2 * kPi);
  const double az = azimuth(rng);
  const Mat3 R_tilt = rotation_from_vector(tilt(rng) * Vec3(std::cos(az), std::sin(az), 0));
  return Rigid{R_tilt * rotation_from_vector(Vec3(0, 0, yaw(rng))), Vec3(xy(rng), xy(rng), z(rng))};
}

using testing::as_built_sensor;

double position_error(const Rigid& a, const Rigid& b) {
  return (a.t - b.t).norm();
}
// Via the rotation vector: acos of the trace loses half the digits near zero.
double attitude_error(const Rigid& a, const Rigid& b) {
  return rotation_vector(a.R.transpose() * b.R).norm();
}

// Noise-free data: a 6-parameter Gauss–Newton on 9 readings stops at round-off.
constexpr double kExactPositionMm = 1e-9;
constexpr double kExactAttitudeRad = 1e-12;

TEST(Pose, AnalyticJacobianMatchesFiniteDifferences) {
  const Sensor s = as_built_sensor();
  const Rigid T = rigid_from_xyz_rpy(Vec3(40, -30, 50), {deg2rad(37), deg2rad(4), deg2rad(-6)});
  const auto obs = observe(s, T, ceiling_leds());
  ASSERT_TRUE(all_seen(obs));
  const double sigma = 1.0;  // unwhitened rows
  const Eigen::MatrixXd J = pose_jacobian(s, T, obs, sigma);
  ASSERT_EQ(J.rows(), 9);
  // Central differences: steps small against the curvature, large against round-off.
  const double h_rot = 1e-6, h_mm = 1e-3, tol = 1e-7;
  auto predicted = [&](const Rigid& Tp) {
    Eigen::VectorXd y(9);
    Eigen::Index k = 0;
    for (const auto& o : obs)
      for (std::size_t i = 0; i < s.size(); ++i)
        y(k++) = *s.units[i].project_mm(Tp.inverse().apply(o.p_world_mm));
    return y;
  };
  for (int c = 0; c < 6; ++c) {
    Vec3 d = Vec3::Zero();
    const double h = c < 3 ? h_rot : h_mm;
    d(c % 3) = h;
    Rigid Tp = T, Tm = T;
    if (c < 3) {
      Tp.R = T.R * rotation_from_vector(d);
      Tm.R = T.R * rotation_from_vector(-d);
    } else {
      Tp.t += d;
      Tm.t -= d;
    }
    const Eigen::VectorXd fd = (predicted(Tp) - predicted(Tm)) / (2 * h);
    for (Eigen::Index k = 0; k < 9; ++k)
      EXPECT_NEAR(J(k, c), fd(k), tol * std::max(1.0, std::abs(fd(k))))
          << "row " << k << " col " << c;
  }
}

TEST(Pose, NoiseFreeRecoversThePose) {
  const Sensor s = as_built_sensor();
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 20; ++trial) {
    const Rigid T = random_pose(rng);
    const auto obs = observe(s, T, ceiling_leds());
    if (!all_seen(obs)) continue;
    for (auto solve : {&solve_pose_direct, &solve_pose_horn, &solve_pose_paper}) {
      const PoseResult r = solve(s, obs, {});
      ASSERT_EQ(r.status, PoseStatus::kOk) << to_string(r.status);
      EXPECT_LT(position_error(r.T_world_body, T), kExactPositionMm);
      EXPECT_LT(attitude_error(r.T_world_body, T), kExactAttitudeRad);
      EXPECT_EQ(r.n_leds, 3);
    }
  }
}

TEST(Pose, DirectMonteCarloReachesTheCramerRaoBound) {
  // 1000 random poses (>= 500 asked), sigma = 0.05 px. The position error is
  // dominated by ~1 direction per pose, so the RMS of 1000 has a relative
  // standard error of ~2.2 %: 10 % is a 4.5-sigma margin.
  constexpr int kPoses = 1000;
  const Sensor s = paper_prototype_sensor();
  const double sigma = 0.05 * s.ccd.pitch_mm;
  const auto leds = ceiling_leds();
  std::mt19937_64 rng(20261212);
  std::normal_distribution<double> noise(0.0, sigma);
  PoseOptions opt;
  opt.sigma_y_mm = sigma;
  double sq_pos = 0, sq_att = 0, crb_pos = 0, crb_att = 0, sq_pos_horn = 0, sq_att_horn = 0;
  double cov_ratio_pos = 0, sum_rms2_px = 0, sq_pos_paper = 0, sq_att_paper = 0;
  int n = 0;
  while (n < kPoses) {
    const Rigid T = random_pose(rng);
    auto obs = observe(s, T, leds);
    if (!all_seen(obs)) continue;
    for (auto& o : obs)
      for (auto& y : o.y_mm) *y += noise(rng);
    const auto crb = pose_crb(s, T, leds, sigma);
    ASSERT_TRUE(crb);
    const PoseResult d = solve_pose_direct(s, obs, opt);
    const PoseResult h = solve_pose_horn(s, obs, opt);
    ASSERT_EQ(d.status, PoseStatus::kOk) << to_string(d.status);
    ASSERT_EQ(h.status, PoseStatus::kOk) << to_string(h.status);
    sq_pos += std::pow(position_error(d.T_world_body, T), 2);
    sq_att += std::pow(attitude_error(d.T_world_body, T), 2);
    sq_pos_horn += std::pow(position_error(h.T_world_body, T), 2);
    sq_att_horn += std::pow(attitude_error(h.T_world_body, T), 2);
    sum_rms2_px += d.rms_px * d.rms_px;
    const PoseResult pp = solve_pose_paper(s, obs, opt);
    ASSERT_EQ(pp.status, PoseStatus::kOk) << to_string(pp.status);
    sq_pos_paper += std::pow(position_error(pp.T_world_body, T), 2);
    sq_att_paper += std::pow(attitude_error(pp.T_world_body, T), 2);
    crb_pos += crb->bottomRightCorner<3, 3>().trace();
    crb_att += crb->topLeftCorner<3, 3>().trace();
    cov_ratio_pos +=
        d.covariance.bottomRightCorner<3, 3>().trace() / crb->bottomRightCorner<3, 3>().trace();
    ++n;
  }
  const double rms_pos = std::sqrt(sq_pos / n), bound_pos = std::sqrt(crb_pos / n);
  const double rms_att = std::sqrt(sq_att / n), bound_att = std::sqrt(crb_att / n);
  const double rms_pos_horn = std::sqrt(sq_pos_horn / n), rms_att_horn = std::sqrt(sq_att_horn / n);
  constexpr double kCrbRatioTol = 0.10;   // 4.5 sigma of the RMS of 1000 poses (above)
  constexpr double kCovRatioTol = 0.01;   // covariance vs bound at the estimate: linearisation only
  constexpr double kChi2RatioTol = 0.12;  // 4.6 sigma of the mean of 1000 chi^2_3 / 3 (below)
  EXPECT_NEAR(rms_pos / bound_pos, 1.0, kCrbRatioTol)
      << "position rms " << rms_pos << " mm, bound " << bound_pos;
  EXPECT_NEAR(rms_att / bound_att, 1.0, kCrbRatioTol)
      << "attitude rms " << rms_att << " rad, bound " << bound_att;
  // The reported covariance is the bound evaluated at the estimate.
  EXPECT_NEAR(cov_ratio_pos / n, 1.0, kCovRatioTol);
  // 9 readings, 6 parameters: E[rms^2] = sigma^2 (9 - 6) / 9. Over 1000 poses
  // the mean of a chi^2_3 / 3 has a relative standard error of 2.6 %.
  EXPECT_NEAR(sum_rms2_px / n / (0.05 * 0.05 * 3.0 / 9.0), 1.0, kChi2RatioTol);
  // Horn ignores how the reconstruction's error is shaped: it must not beat the bound.
  EXPECT_GT(rms_pos_horn, rms_pos);
  RecordProperty("direct_position_rms_mm", std::to_string(rms_pos));
  RecordProperty("crb_position_mm", std::to_string(bound_pos));
  RecordProperty("direct_attitude_rms_deg", std::to_string(rad2deg(rms_att)));
  RecordProperty("crb_attitude_deg", std::to_string(rad2deg(bound_att)));
  RecordProperty("horn_position_rms_mm", std::to_string(rms_pos_horn));
  RecordProperty("horn_attitude_rms_deg", std::to_string(rad2deg(rms_att_horn)));
  RecordProperty("horn_over_direct_position", std::to_string(rms_pos_horn / rms_pos));
  std::cout << "direct pos rms " << rms_pos << " mm (crb " << bound_pos << "), att rms "
            << rad2deg(rms_att) << " deg (crb " << rad2deg(bound_att) << "); horn pos rms "
            << rms_pos_horn << " mm, att rms " << rad2deg(rms_att_horn)
            << " deg; horn/direct position " << rms_pos_horn / rms_pos << ", attitude "
            << rms_att_horn / rms_att << "; paper pos rms " << std::sqrt(sq_pos_paper / n)
            << " mm, att rms " << rad2deg(std::sqrt(sq_att_paper / n)) << " deg\n";
  RecordProperty("paper_position_rms_mm", std::to_string(std::sqrt(sq_pos_paper / n)));
  // The closed-form baseline cannot beat the maximum-likelihood estimate.
  EXPECT_GT(sq_pos_paper, sq_pos);
}

TEST(Pose, DirectConvergesFromAPoorInitialGuess) {
  const Sensor s = as_built_sensor();
  const Rigid T = rigid_from_xyz_rpy(Vec3(60, -40, 70), {deg2rad(150), deg2rad(-7), deg2rad(5)});
  const auto obs = observe(s, T, ceiling_leds());
  ASSERT_TRUE(all_seen(obs));
  PoseOptions opt;
  // 25 deg of yaw, 8 deg of tilt and 100 mm off: far outside the noise.
  opt.initial_T_world_body =
      rigid_from_xyz_rpy(Vec3(140, 20, 20), {deg2rad(125), deg2rad(0), deg2rad(-2)});
  const PoseResult r = solve_pose_direct(s, obs, opt);
  ASSERT_EQ(r.status, PoseStatus::kOk) << to_string(r.status);
  EXPECT_LT(position_error(r.T_world_body, T), kExactPositionMm);
  EXPECT_LT(attitude_error(r.T_world_body, T), kExactAttitudeRad);
  EXPECT_LT(r.rms_px, 1e-6);
}

TEST(Pose, TwoLedsNeedAnAttitudePrior) {
  const Sensor s = paper_prototype_sensor();
  const Rigid T = rigid_from_xyz_rpy(Vec3(20, 10, 30), {deg2rad(60), deg2rad(2), deg2rad(-3)});
  auto leds = ceiling_leds();
  leds.pop_back();
  const auto obs = observe(s, T, leds);
  ASSERT_TRUE(all_seen(obs));
  // Rotation about the LED baseline leaves all six readings unchanged.
  EXPECT_EQ(solve_pose_direct(s, obs).status, PoseStatus::kIllConditioned);
  EXPECT_FALSE(pose_crb(s, T, leds, 0.0004));
  EXPECT_EQ(solve_pose_horn(s, obs).status, PoseStatus::kTooFewLeds);

  PoseOptions opt;
  opt.attitude_prior = AttitudePrior{T.R, deg2rad(0.1)};
  const PoseResult r = solve_pose_direct(s, obs, opt);
  ASSERT_EQ(r.status, PoseStatus::kOk) << to_string(r.status);
  EXPECT_EQ(r.n_leds, 2);
  EXPECT_LT(position_error(r.T_world_body, T), kExactPositionMm);
  EXPECT_LT(attitude_error(r.T_world_body, T), kExactAttitudeRad);
}

TEST(Pose, DegenerateConfigurationsAreVerdicts) {
  const Sensor s = paper_prototype_sensor();
  const Rigid T = rigid_from_xyz_rpy(Vec3(0, 0, 50), {deg2rad(10), 0, 0});
  // One LED.
  const auto one = observe(s, T, {Vec3(0, 0, 2000)});
  EXPECT_EQ(solve_pose_direct(s, one).status, PoseStatus::kTooFewLeds);
  EXPECT_EQ(solve_pose_horn(s, one).status, PoseStatus::kTooFewLeds);
  EXPECT_EQ(solve_pose_paper(s, one).status, PoseStatus::kTooFewLeds);
  // Three collinear LEDs: rotation about their line is unobservable.
  const auto line = observe(s, T, {Vec3(-200, 0, 2000), Vec3(0, 0, 2000), Vec3(200, 0, 2000)});
  ASSERT_TRUE(all_seen(line));
  EXPECT_EQ(solve_pose_horn(s, line).status, PoseStatus::kCollinear);
  EXPECT_EQ(solve_pose_paper(s, line).status, PoseStatus::kCollinear);
  PoseOptions opt;
  opt.initial_T_world_body = T;
  EXPECT_EQ(solve_pose_direct(s, line, opt).status, PoseStatus::kIllConditioned);
  // Three LEDs, one unseen by one unit: the direct method still uses its two
  // readings; with four LEDs of which one is half-seen, all 11 readings count.
  auto leds = ceiling_leds();
  leds.push_back(Vec3(0, 100, 2005));
  auto obs = observe(s, T, leds);
  obs[3].y_mm[1].reset();
  const PoseResult r = solve_pose_direct(s, obs);
  ASSERT_EQ(r.status, PoseStatus::kOk);
  EXPECT_EQ(r.n_leds, 4);
  EXPECT_EQ(r.n_readings, 11);
  EXPECT_EQ(solve_pose_horn(s, obs).n_leds, 3);
}

TEST(Pose, ReportConventions) {
  // A half-turn in yaw: quaternion w = 0 up to round-off must come out >= 0,
  // and the yaw must be +180, not -180.
  const Sensor s = paper_prototype_sensor();
  for (double yaw_deg : {180.0, -179.0, 179.0, -90.0, 0.0}) {
    const Rigid T =
        rigid_from_xyz_rpy(Vec3(5, -5, 40), {deg2rad(yaw_deg), deg2rad(3), deg2rad(-2)});
    const PoseResult r = solve_pose_direct(s, observe(s, T, ceiling_leds()));
    ASSERT_EQ(r.status, PoseStatus::kOk);
    const PoseReport p = report_pose(r.T_world_body);
    EXPECT_GE(p.q.w(), 0.0);
    EXPECT_GT(p.yaw_deg, -180.0);
    EXPECT_LE(p.yaw_deg, 180.0);
    constexpr double kAngleDegTol = 1e-9;  // noise-free solve: round-off of the angles
    EXPECT_NEAR(std::remainder(p.yaw_deg - yaw_deg, 360.0), 0.0, kAngleDegTol);
    EXPECT_NEAR(p.pitch_deg, 3.0, kAngleDegTol);
    EXPECT_NEAR(p.roll_deg, -2.0, kAngleDegTol);
    EXPECT_LT((p.q.toRotationMatrix() - T.R).norm(), 1e-12);
  }
  const PoseReport half = report_pose(Rigid{rotation_from_vector(Vec3(0, 0, kPi)), Vec3::Zero()});
  EXPECT_GE(half.q.w(), 0.0);
  EXPECT_DOUBLE_EQ(half.yaw_deg, 180.0);
}

}  // namespace
}  // namespace ypsrig::solver
