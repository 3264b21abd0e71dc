// Uncertainty propagation validated by Monte Carlo (GUM Supplement 1, short
// runs: the long ones are in bench/bench_uncertainty), and the decision rules.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <functional>
#include <random>

#include "observe_util.hpp"
#include "ypsrig/solver/calibration.hpp"
#include "ypsrig/solver/reconstruction.hpp"
#include "ypsrig/solver/uncertainty.hpp"

namespace ypsrig::solver {
namespace {

// Monte Carlo trials of the short suite; the sampling error of a coverage
// share p over N trials is sqrt(p (1 - p) / N) = 0.0015 at N = 20000.
constexpr int kTrials = 20000;
// Coverage of coverage_radius: the Wilson–Hilferty quantile is within ~1 %
// of the chi-square's, which moves the coverage by < 0.6 %; plus 3 sigma of
// sampling.
constexpr double kCoverageTolerance = 0.006 + 3 * 0.0015;
// A propagated covariance against the Monte Carlo one: first order is exact
// for a linear map; these maps are nonlinear at the 1e-3 level, and the
// sampling error of a variance over N trials is sqrt(2 / N) = 1 %.
constexpr double kCovarianceRelTolerance = 0.05;

Mat3 random_covariance(std::mt19937_64& rng, double scale) {
  std::normal_distribution<double> n(0, 1);
  Mat3 A;
  for (int i = 0; i < 9; ++i) A(i / 3, i % 3) = n(rng) * scale;
  return A * A.transpose();
}

double mc_coverage(const Mat3& cov, double radius, std::mt19937_64& rng) {
  const Eigen::LLT<Mat3> llt(cov);
  const Mat3 L = llt.matrixL();
  std::normal_distribution<double> n(0, 1);
  int inside = 0;
  for (int i = 0; i < kTrials; ++i) {
    const Vec3 e = L * Vec3(n(rng), n(rng), n(rng));
    inside += e.norm() <= radius ? 1 : 0;
  }
  return double(inside) / kTrials;
}

TEST(CoverageRadius, Holds95PercentForAnyShape) {
  std::mt19937_64 rng(15);
  const Mat3 one_d = Vec3(1, 0, 0).asDiagonal();
  const Mat3 two_d = Vec3(1, 1, 0).asDiagonal();
  const Mat3 three_d = Mat3::Identity() * 0.01;
  const Mat3 flat = Vec3(1, 0.05, 0.01).asDiagonal();
  for (const Mat3& cov :
       {one_d, two_d, three_d, flat, random_covariance(rng, 0.3), random_covariance(rng, 2.0)}) {
    const double r = coverage_radius(cov + Mat3::Identity() * 1e-12);
    EXPECT_NEAR(mc_coverage(cov + Mat3::Identity() * 1e-12, r, rng), 0.95, kCoverageTolerance)
        << "eigenvalues " << Eigen::SelfAdjointEigenSolver<Mat3>(cov).eigenvalues().transpose();
  }
  constexpr double kTableTol1d = 0.03;  // 1.96 against the computed radius (its interpolation)
  constexpr double kTableTol3d = 0.01;  // 2.796 (sqrt of chi2_3 at 95 %), rounded
  EXPECT_NEAR(coverage_radius(one_d), 1.96, kTableTol1d) << "1-D: the normal's 1.96";
  EXPECT_NEAR(coverage_radius(Mat3::Identity()), 2.796, kTableTol3d) << "3-D: sqrt(chi2_3(0.95))";
  EXPECT_EQ(coverage_radius(Mat3::Zero()), 0.0);
}

// T(p) = Y · Exp(p[0..5]) · K · X with a pose-like chain: the propagated
// covariance equals the Monte Carlo one.
TEST(PropagatePoseCovariance, AgreesWithMonteCarlo) {
  const Rigid Y{rotation_from_vector(Vec3(0.01, -0.02, 0.3)), Vec3(2.5, -1.8, 0.6)};
  const Rigid X{rotation_from_vector(Vec3(0.001, 0.0005, 0.007)), Vec3(0.35, -0.22, 85.4)};
  auto T_of_p = [&](const Eigen::VectorXd& p) {
    const Rigid K{
        rotation_from_vector(Vec3(0, 0, 0.8 + p[3])) * rotation_from_vector(Vec3(p[4], p[5], 0)),
        Vec3(100 + p[0], -50 + p[1], 60 + p[2])};
    return Y * K * X;
  };
  Eigen::VectorXd p0 = Eigen::VectorXd::Zero(6);
  Eigen::VectorXd sd(6);
  sd << 0.04, 0.03, 0.015, deg2rad(0.003), deg2rad(0.005), deg2rad(0.005);
  const Eigen::MatrixXd cov_p = sd.array().square().matrix().asDiagonal();
  const Mat6 cov = propagate_pose_covariance(T_of_p, p0, cov_p, Eigen::VectorXd::Constant(6, 1e-6));

  std::mt19937_64 rng(106);
  std::normal_distribution<double> n(0, 1);
  const Rigid T0 = T_of_p(p0);
  Mat6 mc = Mat6::Zero();
  for (int i = 0; i < kTrials; ++i) {
    Eigen::VectorXd p(6);
    for (int k = 0; k < 6; ++k) p[k] = sd[k] * n(rng);
    const Rigid T = T_of_p(p);
    Eigen::Matrix<double, 6, 1> d;
    d.head<3>() = rotation_vector(T0.R.transpose() * T.R);
    d.tail<3>() = T.t - T0.t;
    mc += d * d.transpose() / kTrials;
  }
  constexpr double kTinyVariance = 1e-18;  // absolute floor for a diagonal that is ~0
  for (int k = 0; k < 6; ++k)
    EXPECT_NEAR(cov(k, k), mc(k, k), kCovarianceRelTolerance * mc(k, k) + kTinyVariance)
        << "diagonal " << k;
  EXPECT_NEAR(cov.trace(), mc.trace(), kCovarianceRelTolerance * mc.trace());
}

using testing::observe;

// The scatter of direct solves about T (covariance in the pose
// parameterisation) over `solves` draws of observations; `draw` gives each.
Mat6 solver_scatter(const Sensor& sensor, const Rigid& T, double sigma_y, int solves,
                    const std::function<std::vector<LedObservation>()>& draw) {
  Mat6 mc = Mat6::Zero();
  for (int i = 0; i < solves; ++i) {
    PoseOptions po;
    po.initial_T_world_body = T;
    po.sigma_y_mm = sigma_y;
    const auto r = solve_pose_direct(sensor, draw(), po);
    EXPECT_EQ(r.status, PoseStatus::kOk);
    Eigen::Matrix<double, 6, 1> d;
    d.head<3>() = rotation_vector(T.R.transpose() * r.T_world_body.R);
    d.tail<3>() = r.T_world_body.t - T.t;
    mc += d * d.transpose() / solves;
  }
  return mc;
}

// Position and attitude variances (traces of the blocks) agree within tol.
void expect_pose_variances_near(const Mat6& cov, const Mat6& mc, double tol) {
  const double pos = cov.block<3, 3>(3, 3).trace(), pos_mc = mc.block<3, 3>(3, 3).trace();
  const double att = cov.block<3, 3>(0, 0).trace(), att_mc = mc.block<3, 3>(0, 0).trace();
  ASSERT_GT(pos_mc, 0);
  ASSERT_GT(att_mc, 0);
  EXPECT_NEAR(pos, pos_mc, tol * pos_mc) << "position";
  EXPECT_NEAR(att, att_mc, tol * att_mc) << "attitude";
}

// The LED survey's effect on the direct solution: re-solving with perturbed
// LED positions (and exact readings) scatters the pose as predicted.
TEST(LedSurveyPoseCovariance, AgreesWithMonteCarloOfTheSolver) {
  const Sensor sensor = paper_prototype_sensor();
  const std::vector<Vec3> leds = {Vec3(250, 0, 2000), Vec3(-125, 216.5, 2010),
                                  Vec3(-125, -216.5, 1990), Vec3(500, 500, 2000)};
  const Rigid T{rotation_from_vector(Vec3(0, 0, 0.4)), Vec3(30, -20, 60)};
  const auto obs = observe(sensor, T, leds);
  const double sigma_led = 0.3, sigma_y = 0.0004;
  const Mat6 cov =
      led_survey_pose_covariance(sensor, T, obs, std::vector<double>(4, sigma_led), sigma_y);
  constexpr int kSolves = 2000;  // each a Levenberg–Marquardt solve: 2 % sampling error
  std::mt19937_64 rng(14253);
  std::normal_distribution<double> n(0, sigma_led);
  const Mat6 mc = solver_scatter(sensor, T, sigma_y, kSolves, [&] {
    auto o = obs;
    for (auto& l : o) l.p_world_mm += Vec3(n(rng), n(rng), n(rng));
    return o;
  });
  constexpr double kSolverMcTolerance = 0.10;  // 2 % sampling (x 3) + nonlinearity
  expect_pose_variances_near(cov, mc, kSolverMcTolerance);
}

// A calibration's parameter errors: the covariance of a real fit
// (calibrate_sensor) of the paper's sensor from 0.05 px readings of points at
// three heights, 1.6 to 2.4 m (as fixtures/calibration's points); one seed.
struct CalibrationCase {
  Sensor sensor;  // the fitted units
  std::vector<Eigen::MatrixXd> covariance;
  std::vector<Eigen::MatrixXd> factor;  // F F^T = covariance
};

CalibrationCase calibration_case(UnitModelKind kind, std::mt19937_64& rng) {
  const Sensor truth = paper_prototype_sensor();
  constexpr double kSigmaPx = 0.05;
  std::normal_distribution<double> noise(0, kSigmaPx * truth.ccd.pitch_mm);
  std::vector<CalibrationPoint> points;
  for (double z : {1600.0, 2000.0, 2400.0})
    for (double x = -300; x <= 300; x += 150)
      for (double y = -300; y <= 300; y += 150) {
        const Vec3 p(x, y, z);
        if (!truth.visible_on_all(p)) continue;
        CalibrationPoint cp{p, {}};
        for (std::size_t u = 0; u < truth.size(); ++u)
          cp.y_mm.push_back(*truth.reading_mm(u, p) + noise(rng));
        points.push_back(std::move(cp));
      }
  CalibrationOptions o;
  o.sigma_px = kSigmaPx;
  const auto fit = calibrate_sensor(truth, points, kind, o);
  EXPECT_TRUE(fit) << fit.error().describe();
  CalibrationCase c{fit->sensor, {}, {}};
  for (const auto& u : fit->units) {
    c.covariance.push_back(u.covariance);
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(u.covariance);
    c.factor.push_back(es.eigenvectors() *
                       es.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal());
  }
  return c;
}

// The unit with its parameters moved by dp (the covariance's order).
UnitModel moved(const UnitModel& m, const Eigen::VectorXd& dp) {
  if (m.kind() == UnitModelKind::kPhysical) {
    auto a = to_array(*m.physical());
    for (std::size_t j = 0; j < a.size(); ++j) a[j] += dp[static_cast<Eigen::Index>(j)];
    return UnitModel::from_physical(physical_from_array(a));
  }
  Dlt7 l = m.linear();
  for (std::size_t j = 0; j < l.L.size(); ++j) l.L[j] += dp[static_cast<Eigen::Index>(j)];
  return UnitModel::from_dlt7(l);
}

// A sensor as built whose units differ from the calibrated ones by a draw
// from the calibration's covariance.
Sensor draw_as_built(const CalibrationCase& c, std::mt19937_64& rng) {
  std::normal_distribution<double> n(0, 1);
  Sensor s = c.sensor;
  for (std::size_t i = 0; i < s.size(); ++i) {
    Eigen::VectorXd z(c.covariance[i].rows());
    for (Eigen::Index j = 0; j < z.size(); ++j) z[j] = n(rng);
    s.units[i] = moved(s.units[i], c.factor[i] * z);
  }
  return s;
}

class CalibrationCovariance : public ::testing::TestWithParam<UnitModelKind> {};

// Readings made by the sensor as built, solved with the calibrated model: the
// pose scatters as calibration_pose_covariance predicts.
TEST_P(CalibrationCovariance, PoseAgreesWithMonteCarloOfTheSolver) {
  std::mt19937_64 rng(17025);
  const auto cal = calibration_case(GetParam(), rng);
  const std::vector<Vec3> leds = {Vec3(250, 0, 2000), Vec3(-125, 216.5, 2010),
                                  Vec3(-125, -216.5, 1990), Vec3(500, 500, 2000)};
  const Rigid T{rotation_from_vector(Vec3(0, 0, 0.4)), Vec3(30, -20, 60)};
  const double sigma_y = 0.0004;
  const Mat6 cov = calibration_pose_covariance(cal.sensor, T, observe(cal.sensor, T, leds),
                                               cal.covariance, sigma_y);
  constexpr int kSolves = 8000;  // each a Levenberg–Marquardt solve: 1.6 % sampling error
  const Mat6 mc = solver_scatter(cal.sensor, T, sigma_y, kSolves,
                                 [&] { return observe(draw_as_built(cal, rng), T, leds); });
  constexpr double kSolverMcTolerance = 0.10;  // 1.6 % sampling (x 3) + nonlinearity
  expect_pose_variances_near(cov, mc, kSolverMcTolerance);
  // A unit without a covariance adds nothing.
  auto partial = cal.covariance;
  partial[1] = Eigen::MatrixXd();
  const Mat6 less = calibration_pose_covariance(cal.sensor, T, observe(cal.sensor, T, leds),
                                                partial, sigma_y);
  EXPECT_LT(less.trace(), cov.trace());
  EXPECT_GT(less.trace(), 0);
}

// The same for one reconstructed point (reconstruct with the calibrated model).
TEST_P(CalibrationCovariance, PointAgreesWithMonteCarloOfTheReconstruction) {
  std::mt19937_64 rng(17026);
  const auto cal = calibration_case(GetParam(), rng);
  const Vec3 p(120, -80, 1500);
  const Mat3 cov = calibration_point_covariance(cal.sensor, p, cal.covariance);
  constexpr int kDraws = 5000;  // 1.4 % sampling error of a variance
  Mat3 mc = Mat3::Zero();
  for (int i = 0; i < kDraws; ++i) {
    const Sensor built = draw_as_built(cal, rng);
    std::vector<std::optional<double>> y;
    for (std::size_t u = 0; u < built.size(); ++u) y.push_back(built.reading_mm(u, p));
    const auto r = reconstruct(cal.sensor, y);
    ASSERT_EQ(r.status, ReconstructionStatus::kOk);
    mc += (r.p_body - p) * (r.p_body - p).transpose() / kDraws;
  }
  constexpr double kPointMcTolerance = 0.06;  // 1.4 % sampling (x 3) + nonlinearity
  ASSERT_GT(mc.trace(), 0);
  EXPECT_NEAR(cov.trace(), mc.trace(), kPointMcTolerance * mc.trace());
}

INSTANTIATE_TEST_SUITE_P(Kinds, CalibrationCovariance,
                         ::testing::Values(UnitModelKind::kPhysical, UnitModelKind::kDlt7),
                         [](const auto& kind) { return std::string(to_string(kind.param)); });

TEST(PoseErrorUncertainty, BudgetCombinesInQuadratureToTheStandard) {
  PoseErrorContribution a{"image_noise", Mat6::Identity() * 0.01, false};
  PoseErrorContribution b{"stage", Mat6::Zero(), false};
  b.covariance.block<3, 3>(3, 3) = Mat3::Identity() * 0.04;
  const auto u = pose_error_uncertainty({a, b});
  double sq = 0;
  for (const auto& l : u.position_mm.budget) sq += l.standard * l.standard;
  constexpr double kRoundOff = 1e-12;  // sums and square roots of the same numbers
  EXPECT_NEAR(std::sqrt(sq), u.position_mm.standard, kRoundOff);
  EXPECT_NEAR(u.position_mm.expanded, coverage_radius(Mat3::Identity() * 0.05), kRoundOff);
  EXPECT_NEAR(u.position_mm.expanded, kCoverageFactor * u.position_mm.standard, kRoundOff);
  EXPECT_EQ(u.attitude_rad.budget[1].standard, 0.0) << "the stage term has no rotation here";
}

LengthUncertainty one_source(double u, bool systematic) {
  return {u, 2 * u, 2, {{"s", u, systematic}}};
}

TEST(StatisticUncertainty, SystematicSourcesDoNotAverageOut) {
  StatisticUncertainty random, systematic;
  double sum = 0, sum2 = 0;
  for (int i = 0; i < 100; ++i) {
    const double v = 1.0 + 0.01 * i;
    random.add(v, one_source(0.1, false));
    systematic.add(v, one_source(0.1, true));
    sum += v;
    sum2 += v * v;
  }
  const double mean_over_rms = (sum / 100) / std::sqrt(sum2 / 100);
  constexpr double kRoundOff = 1e-12;  // closed forms of the same numbers
  EXPECT_NEAR(random.of("mean")->standard, 0.1 / 10, kRoundOff) << "sqrt(n) u / n";
  EXPECT_NEAR(systematic.of("mean")->standard, 0.1, kRoundOff);
  EXPECT_NEAR(systematic.of("max")->standard, 0.1, kRoundOff);
  EXPECT_NEAR(systematic.of("rms")->standard, 0.1 * mean_over_rms, kRoundOff)
      << "a common shift d moves the rms by d * mean / rms";
  EXPECT_FALSE(systematic.of("count"));
  EXPECT_FALSE(StatisticUncertainty{}.of("max"));
}

// ISO 14253-1 against ILAC-G8 simple acceptance: a unit 0.1 mm inside a
// 3 mm limit with U = 0.3 mm passes the simple rule and is inconclusive
// under the guarded one; 0.1 mm beyond the limit it fails simply and is
// still inconclusive guarded; far beyond, both reject.
TEST(Decide, SimpleAndGuardedDisagreeNearTheLimit) {
  const Tolerance tol{std::nullopt, 3.0};
  const auto simple = decide(DecisionRule::kSimple, 1.0, tol, 2.9, 0.15, 0.3);
  const auto guarded = decide(DecisionRule::kGuarded, 1.0, tol, 2.9, 0.15, 0.3);
  EXPECT_EQ(simple.decision, Decision::kAccept);
  EXPECT_EQ(guarded.decision, Decision::kInconclusive);
  constexpr double kRoundOff = 1e-12;  // 2.9 - 0.2: round-off only
  constexpr double kPfaTol = 1e-3;     // the expected value is given to 4 digits
  EXPECT_NEAR(*guarded.acceptance.upper, 2.7, kRoundOff);
  EXPECT_NEAR(simple.pfa, 0.2525, kPfaTol) << "Phi(-0.1 / 0.15)";
  EXPECT_EQ(decide(DecisionRule::kSimple, 1, tol, 3.1, 0.15, 0.3).decision, Decision::kReject);
  EXPECT_EQ(decide(DecisionRule::kGuarded, 1, tol, 3.1, 0.15, 0.3).decision,
            Decision::kInconclusive);
  EXPECT_EQ(decide(DecisionRule::kGuarded, 1, tol, 3.4, 0.15, 0.3).decision, Decision::kReject);
  EXPECT_EQ(decide(DecisionRule::kGuarded, 1, tol, 2.5, 0.15, 0.3).decision, Decision::kAccept);
  EXPECT_EQ(decide(DecisionRule::kGuarded, 0.5, tol, 2.8, 0.15, 0.3).decision, Decision::kAccept)
      << "a narrower guard band";
  EXPECT_EQ(decide(DecisionRule::kGuarded, 1, {2.0, 4.0}, 2.1, 0, 0).decision, Decision::kAccept)
      << "no uncertainty: guarded is simple";
  EXPECT_EQ(decide(DecisionRule::kGuarded, 1, tol, std::nan(""), 0.1, 0.2).decision,
            Decision::kReject);
}

}  // namespace
}  // namespace ypsrig::solver
