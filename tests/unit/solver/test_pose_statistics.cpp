// ASTM E2919-style statistics of pose errors.
#include <gtest/gtest.h>

#include <random>

#include "ypsrig/solver/pose_statistics.hpp"

namespace ypsrig::solver {
namespace {

// Sums of a few doubles: round-off only.
constexpr double kTol = 1e-9;

TEST(Summarize, MeanSdMaxAndNearestRankP95) {
  std::vector<double> v;
  for (int i = 1; i <= 20; ++i) v.push_back(i);
  const auto s = summarize(v);
  EXPECT_EQ(s.n, 20);
  EXPECT_NEAR(s.mean, 10.5, kTol);
  EXPECT_NEAR(s.sd, std::sqrt(35.0), kTol) << "sample sd of 1..20";
  EXPECT_EQ(s.max, 20);
  EXPECT_EQ(s.p95, 19) << "rank ceil(0.95 * 20) = 19";
  EXPECT_EQ(summarize({}).n, 0);
}

Rigid pose_at(double x, double z, double yaw_rad) {
  return {rotation_from_vector(Vec3(0, 0, yaw_rad)), Vec3(x, 0, z)};
}

TEST(PoseErrorStatistics, BandsRelativeErrorsAndRepeatability) {
  std::vector<MeasuredPose> poses;
  // Two depth bands; every solved pose 0.1 mm off in x and 0.01 deg in yaw.
  for (int i = 0; i < 4; ++i) {
    const Rigid ref = pose_at(10.0 * i, i < 2 ? 20 : 120, 0.1 * i);
    const Rigid sol{ref.R * rotation_from_vector(Vec3(0, 0, deg2rad(0.01))),
                    ref.t + Vec3(0.1, 0, 0)};
    poses.push_back({ref, sol, i % 2});
  }
  const auto st = pose_error_statistics(poses, 50);
  EXPECT_NEAR(st.translation_mm.mean, 0.1, kTol);
  EXPECT_NEAR(st.translation_mm.sd, 0.0, kTol);
  constexpr double kDegTol = 1e-9;  // degrees from radians: round-off of the conversion
  EXPECT_NEAR(st.rotation_deg.max, 0.01, kDegTol);
  ASSERT_EQ(st.depth_bands.size(), 2u);
  EXPECT_EQ(st.depth_bands[0].z_from_mm, 0);
  EXPECT_EQ(st.depth_bands[1].z_from_mm, 100);
  EXPECT_EQ(st.depth_bands[1].translation_mm.n, 2);
  // A common offset does not change distances or relative angles.
  EXPECT_NEAR(st.relative_distance_mm.max, 0.0, kTol);
  EXPECT_NEAR(st.relative_angle_deg.max, 0.0, kDegTol);
  ASSERT_EQ(st.repeatability.size(), 2u) << "plan poses 0 and 1, twice each";
  EXPECT_NEAR(st.repeatability[0].position_sd_mm, std::hypot(10.0, 50.0), kTol)
      << "(x, z) = (0, 20) and (20, 120) mm about their mean";
}

// Seeded trials of 4 poses x 5 repeats: errors = stage (sigma_s per axis) +
// image noise (sigma_n per axis, which the "solver covariance" states exactly).
StageRepeatability repeat_trial(std::mt19937_64& rng, double sigma_s, double sigma_n) {
  std::normal_distribution<double> n01;
  std::vector<RepeatScatter> poses(4);
  for (auto& p : poses) {
    std::vector<Vec3> e;
    Vec3 mean = Vec3::Zero();
    for (int r = 0; r < 5; ++r) {
      e.push_back(sigma_s * Vec3(n01(rng), n01(rng), n01(rng)) +
                  sigma_n * Vec3(n01(rng), n01(rng), n01(rng)));
      mean += e.back() / 5.0;
      p.noise_trace_sum += 3 * sigma_n * sigma_n;
    }
    for (const auto& x : e) p.m2 += (x - mean).squaredNorm();
    p.n = 5;
  }
  return stage_repeatability(poses, 0.95);
}

// The upper bound holds the stage's sigma in 95 % of trials: 400 trials give
// a binomial sd of 1.1 %, so 92-98 % is 2.7 sd either way.
constexpr int kRepeatTrials = 400;
constexpr double kMinCover = 0.92, kMaxCover = 0.98;

TEST(StageRepeatability, TheUpperBoundCoversTheStagesSigmaIn95PercentOfTrials) {
  std::mt19937_64 rng(19);
  const double sigma_s = 0.05, sigma_n = 0.03;
  int covered = 0;
  double mean_estimate = 0;
  for (int t = 0; t < kRepeatTrials; ++t) {
    const auto r = repeat_trial(rng, sigma_s, sigma_n);
    ASSERT_EQ(r.dof, 48);
    EXPECT_NEAR(r.noise, sigma_n, 1e-12);
    covered += r.upper >= sigma_s;
    mean_estimate += r.estimate / kRepeatTrials;
  }
  const double share = double(covered) / kRepeatTrials;
  EXPECT_GE(share, kMinCover);
  EXPECT_LE(share, kMaxCover);
  // The estimate's mean: 48 dof give a relative sd of ~10 % per trial, 0.5 % over 400.
  EXPECT_NEAR(mean_estimate, sigma_s, 0.05 * sigma_s);
}

TEST(StageRepeatability, NoiseAloneGivesABoundOfTheNoisesOrderAndNoRepeatsNothing) {
  std::mt19937_64 rng(23);
  const auto r = repeat_trial(rng, 0.0, 0.1);
  // A perfect stage: what the sensor cannot resolve stays in the bound. The
  // scatter^2 / noise^2 ratio has sd sqrt(2 / 48) = 0.2: the estimate stays
  // below the noise unless the ratio passes 2 (5 sd), the bound below twice
  // it unless the ratio passes 5 x 33.1 / 48 = 3.4 (12 sd).
  EXPECT_LT(r.estimate, 0.1);
  EXPECT_GT(r.upper, 0.0);
  EXPECT_LT(r.upper, 0.2);
  const auto none = stage_repeatability({{1, 0.0, 0.03}}, 0.95);
  EXPECT_EQ(none.dof, 0);
  EXPECT_EQ(none.upper, 0.0);
}

}  // namespace
}  // namespace ypsrig::solver
