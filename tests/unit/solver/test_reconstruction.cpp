#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>

#include "as_built_sensor.hpp"
#include "ypsrig/solver/reconstruction.hpp"

namespace ypsrig::solver {
namespace {

std::vector<std::optional<double>> readings_of(const Sensor& s, const Vec3& p) {
  std::vector<std::optional<double>> r;
  for (std::size_t i = 0; i < s.size(); ++i) r.push_back(s.reading_mm(i, p));
  return r;
}

using testing::as_built_sensor;

// Reconstruction must invert projection up to round-off of a 3x3 solve.
constexpr double kInverseTolMm = 1e-9;

TEST(Reconstruction, InvertsProjectionNominal) {
  const Sensor s = paper_prototype_sensor();
  for (const Vec3& p : {Vec3(0, 0, 2000), Vec3(300, -200, 1800), Vec3(-500, 400, 2600)}) {
    const auto r = reconstruct(s, readings_of(s, p));
    ASSERT_EQ(r.status, ReconstructionStatus::kOk);
    EXPECT_LT((r.p_body - p).norm(), kInverseTolMm) << p.transpose();
  }
}

TEST(Reconstruction, InvertsProjectionAsBuiltWithDistortion) {
  const Sensor s = as_built_sensor();
  for (const Vec3& p : {Vec3(10, 20, 2000), Vec3(250, -300, 1500)}) {
    const auto r = reconstruct(s, readings_of(s, p));
    ASSERT_EQ(r.status, ReconstructionStatus::kOk);
    EXPECT_LT((r.p_body - p).norm(), kInverseTolMm);
  }
}

TEST(Reconstruction, FourUnitsLeastSquares) {
  auto units = nominal_y_units(YLayout{});
  PhysicalUnit extra = units[0];
  extra.theta_rad = deg2rad(90);
  units.push_back(extra);
  const Sensor s = sensor_from_physical("four", CcdGeometry::tcd1304(), units);
  const Vec3 p(120, 80, 2100);
  const auto r = reconstruct(s, readings_of(s, p));
  ASSERT_EQ(r.status, ReconstructionStatus::kOk);
  EXPECT_EQ(r.units_used, 4);
  EXPECT_LT((r.p_body - p).norm(), kInverseTolMm);
}

TEST(Reconstruction, MissingReadingIsAVerdict) {
  const Sensor s = paper_prototype_sensor();
  auto rd = readings_of(s, Vec3(0, 0, 2000));
  rd[1].reset();
  const auto r = reconstruct(s, rd);
  EXPECT_EQ(r.status, ReconstructionStatus::kMissingReading);
  EXPECT_EQ(r.units_used, 2);
}

TEST(Reconstruction, ParallelUnitsAreIllConditioned) {
  // Three units on one arm direction measure the same coordinate: no 3-D fix.
  auto units = nominal_y_units(YLayout{});
  units[1] = units[0];
  units[2] = units[0];
  units[1].c_mm = 60;
  units[2].c_mm = 70;
  const Sensor s = sensor_from_physical("degenerate", CcdGeometry::tcd1304(), units);
  const auto r = reconstruct(s, readings_of(s, Vec3(5, 5, 2000)));
  EXPECT_EQ(r.status, ReconstructionStatus::kIllConditioned) << to_string(r.status);
}

TEST(Reconstruction, ConditionIsTheTwoNormConditionNumber) {
  // The 3-unit fast path estimates it without an SVD; compare with one.
  const Sensor s = as_built_sensor();
  constexpr double kRelTol = 1e-3;  // the estimator's documented worst case
  for (const Vec3& p : {Vec3(0, 0, 2000), Vec3(300, 200, 2000), Vec3(-300, 250, 1500)}) {
    const auto r = reconstruct(s, readings_of(s, p));
    ASSERT_EQ(r.status, ReconstructionStatus::kOk);
    const Eigen::JacobiSVD<Eigen::MatrixXd> svd(image_jacobian(s, p));
    const auto sv = svd.singularValues();
    EXPECT_NEAR(r.condition / (sv(0) / sv(2)), 1.0, kRelTol);
  }
}

TEST(Reconstruction, CrbAgreesWithFiniteDifferenceJacobian) {
  const Sensor s = as_built_sensor();
  const Vec3 p(200, -150, 2000);
  constexpr double kFdRelTol = 1e-9;  // the O(h^2) error of the central difference, with margin
  const Eigen::MatrixXd J = image_jacobian(s, p);
  const double h = 1e-3;  // mm; central differences, error O(h^2 * y''') ~ 1e-12
  for (int k = 0; k < 3; ++k) {
    Vec3 dp = Vec3::Zero();
    dp(k) = h;
    for (std::size_t i = 0; i < s.size(); ++i) {
      const double fd = (*s.units[i].project_mm(p + dp) - *s.units[i].project_mm(p - dp)) / (2 * h);
      EXPECT_NEAR(J(static_cast<Eigen::Index>(i), k), fd, kFdRelTol * std::max(1.0, std::abs(fd)));
    }
  }
}

TEST(Reconstruction, MonteCarloReachesTheCramerRaoBound) {
  // Ideal calibration, LED at 2 m, sigma = 0.05 px: per-axis RMS within 10 %
  // of the bound. 4000 trials give a relative standard error of ~1.1 % on RMS.
  constexpr double kCrbRatioTol = 0.10;  // 9 sigma of the RMS of 4000 trials
  constexpr double kCovRatioTol = 0.01;  // covariance vs bound at the solution: linearisation only
  const Sensor s = paper_prototype_sensor();
  const double sigma_mm = 0.05 * s.ccd.pitch_mm;
  const Vec3 p(300, 200, 2000);
  const Mat3 crb = *point_crb(s, p, sigma_mm);
  std::mt19937_64 rng(20261212);
  std::normal_distribution<double> noise(0.0, sigma_mm);
  const int trials = 4000;
  Vec3 sq = Vec3::Zero();
  ReconstructionOptions opt;
  opt.sigma_y_mm = sigma_mm;
  for (int t = 0; t < trials; ++t) {
    auto rd = readings_of(s, p);
    for (auto& y : rd) *y += noise(rng);
    const auto r = reconstruct(s, rd, opt);
    ASSERT_EQ(r.status, ReconstructionStatus::kOk);
    sq += (r.p_body - p).cwiseAbs2();
    if (t == 0) {
      // The reported covariance is the bound at the solution.
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(r.covariance(k, k) / crb(k, k), 1.0, kCovRatioTol);
    }
  }
  const char* axis = "XYZ";
  for (int k = 0; k < 3; ++k) {
    const double rms = std::sqrt(sq(k) / trials), bound = std::sqrt(crb(k, k));
    EXPECT_NEAR(rms / bound, 1.0, kCrbRatioTol)
        << axis[k] << ": rms " << rms << " mm, bound " << bound;
  }
}

}  // namespace
}  // namespace ypsrig::solver
