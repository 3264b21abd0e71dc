// Mount/base registration (solver/registration.hpp) on synthetic poses.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "ypsrig/solver/registration.hpp"

namespace ypsrig::solver {
namespace {

// A pose measurement's noise: 0.02 mm per translation axis and the rotation
// noise that weighs the same at the fit's 1 m lever arm (2e-5 rad), so the
// residual variance is one number, as the covariance assumes.
constexpr double kSigmaMm = 0.02;
constexpr double kSigmaRad = kSigmaMm / 1000.0;
// A recovered parameter lies within this many of its predicted standard
// deviations (the covariance) of the truth: 5 sigma is exceeded with
// probability 6e-7 per parameter, so 12 parameters x 5 seeds never do by
// chance, while a wrong fit is off by far more.
constexpr double kSigmas = 5.0;
// The default prior (weight 1e-4) also pulls the observable directions
// towards X0, Y0 a little: 0.0076 mm and 3.8e-5 rad for this file's X0, Y0
// (a few mm and ~2 deg off the truth) without noise; bounded with margin.
constexpr double kPriorPullMm = 0.02;
constexpr double kPriorPullRad = 1e-4;
// With a negligible prior and no noise the fit is exact up to Ceres'
// tolerances.
constexpr double kNegligiblePrior = 1e-12;
constexpr double kExactMm = 1e-6;
constexpr double kExactRad = 1e-9;

const Rigid kMount =
    rigid_from_xyz_rpy(Vec3(3.0, -2.0, 85.0), {deg2rad(1.5), deg2rad(-0.8), deg2rad(0.6)});
const Rigid kBase =
    rigid_from_xyz_rpy(Vec3(-1.5, 4.0, 2.0), {deg2rad(-2.0), deg2rad(0.4), deg2rad(-0.3)});
// The rig file's nominal values: a few mm and about a degree off the truth.
const Rigid kMount0 = rigid_from_xyz_rpy(Vec3(0, 0, 85.0), {0, 0, 0});
const Rigid kBase0 = Rigid::identity();

// Flange poses of a stage with x, y, z, yaw and (`pitch`) a tilt axis.
std::vector<Rigid> flange_poses(std::mt19937_64& rng, int n, bool pitch) {
  std::uniform_real_distribution<double> xy(-100, 100), z(0, 80), yaw(-kPi, kPi),
      tilt(-deg2rad(15), deg2rad(15));
  std::vector<Rigid> K;
  for (int i = 0; i < n; ++i)
    K.push_back(rigid_from_xyz_rpy(Vec3(xy(rng), xy(rng), z(rng)),
                                   {yaw(rng), pitch ? tilt(rng) : 0.0, 0.0}));
  return K;
}

// S_i = Y · K_i · X · noise (right perturbation, Gaussian).
std::vector<Rigid> sensor_poses(const std::vector<Rigid>& K, std::mt19937_64& rng, double sigma_mm,
                                double sigma_rad) {
  std::normal_distribution<double> n01;
  std::vector<Rigid> S;
  for (const auto& k : K) {
    const Rigid T = kBase * k * kMount;
    const Vec3 w(n01(rng), n01(rng), n01(rng)), d(n01(rng), n01(rng), n01(rng));
    S.push_back({T.R * rotation_from_vector(sigma_rad * w), T.t + sigma_mm * d});
  }
  return S;
}

// Accurate near zero (through the quaternion, not acos of the trace).
double angle(const Rigid& a, const Rigid& b) {
  return Eigen::AngleAxisd(a.R.transpose() * b.R).angle();
}

TEST(Registration, RecoversAKnownMountAndBaseFromNoisyPoses) {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    std::mt19937_64 rng(seed);
    const auto K = flange_poses(rng, 24, true);
    const auto S = sensor_poses(K, rng, kSigmaMm, kSigmaRad);
    const auto r = register_mount_base(K, S, kMount0, kBase0);
    const auto& s = r.summary;
    ASSERT_TRUE(s.usable) << "seed " << seed << ": " << s.message;
    ASSERT_TRUE(r.covariance.allFinite());
    EXPECT_EQ(s.termination, RegistrationTermination::kConverged);
    EXPECT_EQ(s.unobservable, 0) << "yaw and pitch see every direction";
    EXPECT_LT(s.final_cost, s.initial_cost);
    EXPECT_GT(s.iterations, 0);
    EXPECT_EQ(s.poses, 24);
    // The error in the covariance's parameterisation: [X: omega, dt; Y: omega, dt].
    Eigen::Matrix<double, 12, 1> e;
    e << rotation_vector(kMount.R.transpose() * r.T_flange_body.R), r.T_flange_body.t - kMount.t,
        rotation_vector(kBase.R.transpose() * r.T_world_base.R), r.T_world_base.t - kBase.t;
    for (int k = 0; k < 12; ++k) {
      const double pull = (k % 6) < 3 ? kPriorPullRad : kPriorPullMm;
      EXPECT_LT(std::abs(e[k]), kSigmas * std::sqrt(r.covariance(k, k)) + pull)
          << "seed " << seed << ", parameter " << k;
    }
    // The residual RMS is the noise: sqrt(3) sigma per pose, less the 12
    // fitted parameters' share of the 6n degrees of freedom.
    EXPECT_NEAR(s.rms_position_mm, std::sqrt(3.0) * kSigmaMm, 0.5 * kSigmaMm) << "seed " << seed;
  }
}

TEST(Registration, IsExactWithoutNoise) {
  std::mt19937_64 rng(7);
  const auto K = flange_poses(rng, 6, true);
  const auto S = sensor_poses(K, rng, 0, 0);
  RegistrationOptions o;
  o.prior_weight = kNegligiblePrior;
  const auto r = register_mount_base(K, S, kMount0, kBase0, o);
  ASSERT_TRUE(r.summary.usable) << r.summary.message;
  EXPECT_LT((r.T_flange_body.t - kMount.t).norm(), kExactMm);
  EXPECT_LT((r.T_world_base.t - kBase.t).norm(), kExactMm);
  EXPECT_LT(angle(r.T_flange_body, kMount), kExactRad);
  EXPECT_LT(angle(r.T_world_base, kBase), kExactRad);
  EXPECT_LT(r.summary.rms_position_mm, kExactMm);
}

TEST(Registration, AYawOnlyStageLeavesOneDirectionToThePriorAndPredictsItsPoses) {
  std::mt19937_64 rng(11);
  const auto K = flange_poses(rng, 12, false);
  const auto S = sensor_poses(K, rng, 0, 0);
  RegistrationOptions o;
  o.prior_weight = kNegligiblePrior;  // still enough to hold the unobservable direction
  const auto r = register_mount_base(K, S, kMount0, kBase0, o);
  ASSERT_TRUE(r.summary.usable) << r.summary.message;
  EXPECT_EQ(r.summary.unobservable, 1) << "X and Y shifted together along the yaw axis";
  // That shift changes no yaw-only pose: Y · K · X is the measured pose.
  std::mt19937_64 other(12);
  for (const auto& k : flange_poses(other, 5, false)) {
    const Rigid fit = r.T_world_base * k * r.T_flange_body, truth = kBase * k * kMount;
    EXPECT_LT((fit.t - truth.t).norm(), kExactMm);
    EXPECT_LT(angle(fit, truth), kExactRad);
  }
}

TEST(Registration, CovarianceMatchesTheScatterOverSeededTrials) {
  // 100 trials: the sample standard deviation of one parameter is within
  // ~7 % (1/sqrt(2 * 99)) of the true one; 30 % is four of those.
  constexpr int kTrials = 100;
  constexpr double kStdRatioTolerance = 0.3;
  std::mt19937_64 poses_rng(3);
  const auto K = flange_poses(poses_rng, 24, true);
  double sum = 0, sum2 = 0, predicted = 0;
  for (int t = 0; t < kTrials; ++t) {
    std::mt19937_64 rng(100 + static_cast<std::uint64_t>(t));
    const auto r =
        register_mount_base(K, sensor_poses(K, rng, kSigmaMm, kSigmaRad), kMount0, kBase0);
    ASSERT_TRUE(r.summary.usable) << r.summary.message;
    const double x = r.T_flange_body.t.x();
    sum += x;
    sum2 += x * x;
    predicted += std::sqrt(r.covariance(3, 3)) / kTrials;
  }
  const double mean = sum / kTrials;
  const double sd = std::sqrt((sum2 - kTrials * mean * mean) / (kTrials - 1));
  EXPECT_NEAR(predicted / sd, 1.0, kStdRatioTolerance)
      << "predicted sigma " << predicted << " mm, scatter " << sd << " mm";
}

TEST(Registration, PosesWithoutRotationDiversityAreUnusable) {
  // Translations only: the rotations of X and Y trade against each other.
  std::mt19937_64 rng(5);
  auto K = flange_poses(rng, 10, false);
  for (auto& k : K) k.R = Mat3::Identity();
  const auto r = register_mount_base(K, sensor_poses(K, rng, kSigmaMm, kSigmaRad), kMount0, kBase0);
  EXPECT_FALSE(r.summary.usable);
  EXPECT_GE(r.summary.unobservable, 3);
  EXPECT_EQ(r.summary.rotation_span_rad, 0.0);
  EXPECT_NE(r.summary.message.find("unobservable"), std::string::npos) << r.summary.message;
}

TEST(Registration, TooFewOrMismatchedPosesAreInvalidInput) {
  std::mt19937_64 rng(9);
  const auto K = flange_poses(rng, 2, true);
  const auto S = sensor_poses(K, rng, 0, 0);
  const auto two = register_mount_base(K, S, kMount0, kBase0);
  EXPECT_EQ(two.summary.termination, RegistrationTermination::kInvalidInput);
  EXPECT_FALSE(two.summary.usable);
  EXPECT_NE(two.summary.message.find("got 2"), std::string::npos) << two.summary.message;
  EXPECT_EQ(two.T_flange_body.t, kMount0.t) << "not solved: the initial values come back";

  auto K3 = flange_poses(rng, 3, true);
  const auto mismatched = register_mount_base(K3, S, kMount0, kBase0);
  EXPECT_EQ(mismatched.summary.termination, RegistrationTermination::kInvalidInput);
  EXPECT_FALSE(mismatched.summary.usable);
}

TEST(Registration, AnIterationLimitReachedIsNotConvergedAndUnusable) {
  std::mt19937_64 rng(13);
  const auto K = flange_poses(rng, 12, true);
  const auto S = sensor_poses(K, rng, kSigmaMm, kSigmaRad);
  RegistrationOptions o;
  o.max_iterations = 1;
  const Rigid far = rigid_from_xyz_rpy(Vec3(40, -30, 20), {deg2rad(40), deg2rad(-20), 0});
  const auto r = register_mount_base(K, S, far, kBase0, o);
  EXPECT_EQ(r.summary.termination, RegistrationTermination::kNoConvergence);
  EXPECT_FALSE(r.summary.usable);
  EXPECT_GE(r.summary.iterations, 1);
}

TEST(Registration, InvalidOptionsAreNamed) {
  RegistrationOptions o;
  o.lever_mm = -1;
  EXPECT_NE(o.invalid().find("lever_mm"), std::string::npos);
  std::mt19937_64 rng(1);
  const auto K = flange_poses(rng, 4, true);
  const auto r = register_mount_base(K, sensor_poses(K, rng, 0, 0), kMount0, kBase0, o);
  EXPECT_EQ(r.summary.termination, RegistrationTermination::kInvalidInput);
  EXPECT_NE(r.summary.message.find("lever_mm"), std::string::npos);
}

TEST(Registration, RotationSpanIsTheLargestPairwiseAngle) {
  const std::vector<Rigid> poses = {rigid_from_xyz_rpy(Vec3::Zero(), {deg2rad(10), 0, 0}),
                                    rigid_from_xyz_rpy(Vec3::Zero(), {deg2rad(-25), 0, 0}),
                                    rigid_from_xyz_rpy(Vec3::Zero(), {deg2rad(5), 0, 0})};
  EXPECT_NEAR(rotation_span_rad(poses), deg2rad(35), kExactRad);
  EXPECT_EQ(rotation_span_rad({}), 0.0);
}

}  // namespace
}  // namespace ypsrig::solver
