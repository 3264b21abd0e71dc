#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "ypsrig/solver/calibration.hpp"
#include "ypsrig/solver/reconstruction.hpp"

namespace ypsrig::solver {
namespace {

constexpr double kSigmaPx = 0.05;

// 7 LEDs on a bar, moved to each height (like the paper's setup); the spread
// scales with height so the points stay in the common field and fill the CCDs.
std::vector<Vec3> calibration_layout(const std::vector<double>& heights_mm) {
  std::vector<Vec3> pts;
  for (std::size_t h = 0; h < heights_mm.size(); ++h) {
    const double z = heights_mm[h], s = z / 2000.0;
    for (int k = 0; k < 7; ++k) {
      const double ang = 2 * std::numbers::pi * k / 7 + 0.35 * static_cast<double>(h);
      const double r = (k == 0 ? 0.0 : 250.0 + 55.0 * k) * s;
      pts.emplace_back(r * std::cos(ang), r * std::sin(ang), z);
    }
  }
  return pts;
}

// Held-out points drawn inside the calibrated volume.
std::vector<Vec3> test_layout(int n, double z_lo, double z_hi, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uz(z_lo, z_hi), ur(0, 1), ua(0, 2 * std::numbers::pi);
  std::vector<Vec3> pts;
  for (int k = 0; k < n; ++k) {
    const double z = uz(rng), r = 450.0 * (z / 2000.0) * std::sqrt(ur(rng)), a = ua(rng);
    pts.emplace_back(r * std::cos(a), r * std::sin(a), z);
  }
  return pts;
}

std::vector<std::optional<double>> readings(const CalibrationPoint& p) {
  return p.y_mm;
}

TEST(Calibration, Dlt7FitOfNoiseFreePhysicalDataIsTheExactDlt7) {
  AsBuiltErrors e;
  e.distortion_end_mm = 0;  // dlt7 is exact only without distortion
  const Sensor truth = as_built_sensor(paper_prototype_sensor(), e, 11);
  const auto pts = synthetic_points(truth, calibration_layout({1600, 2000, 2400}), 0.0, 1);
  // Coefficients are O(1)..O(50) with 1/mm ones O(1e-3); round-off of a
  // 21-point fit leaves ~1e-12 relative.
  constexpr double kRelTol = 1e-8;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    const auto u = calibrate_dlt7(paper_prototype_sensor(), i, pts);
    ASSERT_TRUE(u) << u.error().describe();
    const Dlt7 exact = dlt7_from_physical(*truth.units[i].physical());
    for (std::size_t j = 0; j < 7; ++j)
      EXPECT_NEAR(u->model.linear().L[j], exact.L[j],
                  kRelTol * std::max(1e-3, std::abs(exact.L[j])))
          << "unit " << i << " L" << j + 1;
    EXPECT_LT(u->rms_px, 1e-9);
  }
}

TEST(Calibration, Lcoef4FitOfAnAlignedUnitIsExact) {
  const Sensor truth = paper_prototype_sensor();  // aligned: lcoef4 is exact
  const auto pts = synthetic_points(truth, calibration_layout({1930, 1950, 1965}), 0.0, 1);
  constexpr double kTol = 1e-9;  // round-off of a 4-parameter linear fit
  for (std::size_t i = 0; i < truth.size(); ++i) {
    const auto u = calibrate_lcoef4(truth, i, pts);
    ASSERT_TRUE(u) << u.error().describe();
    const Lcoef4 exact = lcoef4_from_physical(*truth.units[i].physical());
    for (std::size_t j = 0; j < 4; ++j)
      EXPECT_NEAR(u->model.lcoef4()->L[j], exact.L[j], kTol) << "L" << j + 1;
  }
}

TEST(Calibration, PhysicalFitRecoversTheTrueParametersWithoutNoise) {
  const Sensor nominal = paper_prototype_sensor();
  const Sensor truth = as_built_sensor(nominal, {}, 5);
  const auto pts = synthetic_points(truth, calibration_layout({1600, 2000, 2400}), 0.0, 1);
  const auto cal = calibrate_sensor(nominal, pts, UnitModelKind::kPhysical);
  ASSERT_TRUE(cal) << cal.error().describe();
  // Exact data: the fit stops at the solver's tolerances, far below the errors
  // (0.2 mm, 0.3 deg) it must undo.
  constexpr double kMmTol = 1e-5, kRadTol = 1e-7;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    const auto& t = *truth.units[i].physical();
    const auto& f = *cal->sensor.units[i].physical();
    EXPECT_NEAR(f.f_mm, t.f_mm, kMmTol);
    EXPECT_NEAR(f.h_mm, t.h_mm, kMmTol);
    EXPECT_NEAR(f.c_mm, t.c_mm, kMmTol);
    EXPECT_NEAR(f.y0_mm, t.y0_mm, kMmTol);
    EXPECT_NEAR(f.theta_rad, t.theta_rad, kRadTol);
    EXPECT_NEAR(f.alpha_rad, t.alpha_rad, kRadTol);
    EXPECT_NEAR(f.beta_rad, t.beta_rad, kRadTol);
    constexpr double kK3RelTol = 1e-3;  // k3 is the weakest parameter: 0.1 % of itself
    EXPECT_NEAR(f.k3_per_mm2, t.k3_per_mm2, kK3RelTol * std::abs(t.k3_per_mm2));
  }
}

struct HeldOut {
  double fit_sq = 0, floor_sq = 0;
  int n = 0;
};

// Held-out error: RMS over held-out points of |reconstruct(fitted sensor, y) - p|
// with y noisy readings of the true sensor. Noise-only floor: the same with
// reconstruct(true sensor, same y), i.e. what perfect calibration would give.
void accumulate_held_out(const Sensor& fitted, const Sensor& truth,
                         const std::vector<CalibrationPoint>& test, HeldOut& acc) {
  ReconstructionOptions ro;
  ro.sigma_y_mm = kSigmaPx * truth.ccd.pitch_mm;
  for (const auto& t : test) {
    const auto rf = reconstruct(fitted, readings(t), ro);
    const auto rt = reconstruct(truth, readings(t), ro);
    ASSERT_EQ(rf.status, ReconstructionStatus::kOk);
    ASSERT_EQ(rt.status, ReconstructionStatus::kOk);
    acc.fit_sq += (rf.p_body - t.p_body_mm).squaredNorm();
    acc.floor_sq += (rt.p_body - t.p_body_mm).squaredNorm();
    ++acc.n;
  }
}

TEST(Calibration, PhysicalHeldOutErrorIsWithin20PercentOfTheNoiseFloor) {
  // As-built sensor (0.3 deg tilts, 1 % f, 0.2 mm offsets, 10 um distortion at
  // the CCD ends), 21 points at three heights, 10 held-out points, 0.05 px.
  // Pooled over seeded trials: the ratio's scatter over 24 trials x 10 points
  // is ~2 %, well inside the 20 % criterion's margin.
  constexpr int kTrials = 24;
  constexpr double kMaxRatio = 1.20;  // the criterion
  const Sensor nominal = paper_prototype_sensor();
  const auto cal_layout = calibration_layout({1600, 2000, 2400});
  HeldOut phys, dlt, lco;
  for (int trial = 0; trial < kTrials; ++trial) {
    const auto seed = static_cast<unsigned long long>(1000 + trial);
    const Sensor truth = as_built_sensor(nominal, {}, seed);
    const auto cal_pts = synthetic_points(truth, cal_layout, kSigmaPx, seed * 7 + 1);
    const auto test_pts = synthetic_points(
        truth, test_layout(10, 1650, 2350, static_cast<unsigned>(seed)), kSigmaPx, seed * 7 + 2);
    for (auto [kind, acc] :
         {std::pair{UnitModelKind::kPhysical, &phys}, std::pair{UnitModelKind::kDlt7, &dlt},
          std::pair{UnitModelKind::kLcoef4, &lco}}) {
      const auto cal = calibrate_sensor(nominal, cal_pts, kind);
      ASSERT_TRUE(cal) << cal.error().describe();
      accumulate_held_out(cal->sensor, truth, test_pts, *acc);
    }
  }
  const double floor = std::sqrt(phys.floor_sq / phys.n);
  const auto rms = [](const HeldOut& h) { return std::sqrt(h.fit_sq / h.n); };
  RecordProperty("floor_mm", std::to_string(floor));
  RecordProperty("physical_mm", std::to_string(rms(phys)));
  RecordProperty("dlt7_mm", std::to_string(rms(dlt)));
  RecordProperty("lcoef4_mm", std::to_string(rms(lco)));
  std::cout << "held-out 3D RMS error over " << phys.n << " points: noise floor " << floor
            << " mm, physical " << rms(phys) << " mm (x" << rms(phys) / floor << "), dlt7 "
            << rms(dlt) << " mm (x" << rms(dlt) / floor << "), lcoef4 " << rms(lco) << " mm (x"
            << rms(lco) / floor << ")\n";
  EXPECT_LT(rms(phys), kMaxRatio * floor);
  // dlt7 cannot model the distortion, lcoef4 neither the tilts: both worse.
  EXPECT_GT(rms(dlt), rms(phys));
  EXPECT_GT(rms(lco), rms(dlt));
}

TEST(Calibration, DesignCheckWarnsWhenAllPointsAreAtOneHeight) {
  const Sensor nominal = paper_prototype_sensor();
  const Sensor truth = as_built_sensor(nominal, {}, 77);
  const auto flat = synthetic_points(truth, calibration_layout({2000, 2000, 2000}), kSigmaPx, 3);
  // Same LEDs at one height but moved sideways, so the points are distinct.
  const auto cal = calibrate_sensor(nominal, flat, UnitModelKind::kPhysical);
  ASSERT_TRUE(cal) << cal.error().describe();
  EXPECT_NE(cal->design.verdict, DesignVerdict::kOk) << cal->design.message;
  EXPECT_FALSE(cal->design.message.empty());
  ASSERT_FALSE(cal->design.probes.empty());
  // At the calibration height the fit is fine; away from it the calibration
  // uncertainty dominates the image noise.
  double worst_off_height = 0;
  for (const auto& p : cal->design.probes)
    if (std::abs(p.height_mm - 2000) > 100)
      worst_off_height = std::max(worst_off_height, p.calibration_std_mm / p.noise_std_mm);
  EXPECT_GT(worst_off_height, CalibrationOptions{}.max_extrapolation_ratio);
  std::cout << cal->design.message << "\n";
}

TEST(Calibration, DesignCheckWarnsAndQuantifiesForThePapersNarrowHeightSpan) {
  // The paper's LEDs span 1930-1965 mm: f and h are then barely separable.
  const Sensor nominal = paper_prototype_sensor();
  const Sensor truth = as_built_sensor(nominal, {}, 77);
  const auto pts = synthetic_points(truth, calibration_layout({1930, 1948, 1965}), kSigmaPx, 3);
  const auto cal = calibrate_sensor(nominal, pts, UnitModelKind::kPhysical);
  ASSERT_TRUE(cal) << cal.error().describe();
  EXPECT_EQ(cal->design.verdict, DesignVerdict::kWarning) << cal->design.message;
  EXPECT_GT(cal->design.worst_ratio, CalibrationOptions{}.max_extrapolation_ratio);
  for (const auto& p : cal->design.probes)
    EXPECT_TRUE(std::isfinite(p.calibration_std_mm)) << p.height_mm;
  std::cout << cal->design.message << "\n";
}

TEST(Calibration, DesignCheckLinearModelsAtOneHeightNameTheFreeCoefficients) {
  const Sensor nominal = paper_prototype_sensor();
  const Sensor truth = as_built_sensor(nominal, {}, 78);
  const auto flat = synthetic_points(truth, calibration_layout({2000, 2000, 2000}), kSigmaPx, 4);
  for (auto kind : {UnitModelKind::kLcoef4, UnitModelKind::kDlt7}) {
    const auto cal = calibrate_sensor(nominal, flat, kind);
    ASSERT_TRUE(cal) << cal.error().describe();
    EXPECT_EQ(cal->design.verdict, DesignVerdict::kInsufficient) << to_string(kind);
    // L3 Z + L4 is all a single height sees of L3 and L4.
    const auto& free = cal->units[0].not_identifiable;
    EXPECT_NE(std::find(free.begin(), free.end(), "L3"), free.end()) << to_string(kind);
    EXPECT_NE(std::find(free.begin(), free.end(), "L4"), free.end()) << to_string(kind);
  }
}

TEST(Calibration, DesignCheckFlagsAModelThatDoesNotFit) {
  // lcoef4 cannot describe 0.3 deg tilts: residuals far above the noise.
  const Sensor nominal = paper_prototype_sensor();
  const Sensor truth = as_built_sensor(nominal, {}, 77);
  const auto pts = synthetic_points(truth, calibration_layout({1600, 2000, 2400}), kSigmaPx, 3);
  const auto cal = calibrate_sensor(nominal, pts, UnitModelKind::kLcoef4);
  ASSERT_TRUE(cal) << cal.error().describe();
  EXPECT_EQ(cal->design.verdict, DesignVerdict::kWarning);
  EXPECT_NE(cal->design.message.find("does not describe the unit"), std::string::npos)
      << cal->design.message;
}

TEST(Calibration, DesignCheckAcceptsThreeHeights) {
  const Sensor nominal = paper_prototype_sensor();
  const Sensor truth = as_built_sensor(nominal, {}, 77);
  const auto pts = synthetic_points(truth, calibration_layout({1600, 2000, 2400}), kSigmaPx, 3);
  const auto cal = calibrate_sensor(nominal, pts, UnitModelKind::kPhysical);
  ASSERT_TRUE(cal) << cal.error().describe();
  EXPECT_EQ(cal->design.verdict, DesignVerdict::kOk) << cal->design.message;
  EXPECT_LE(cal->design.worst_ratio, CalibrationOptions{}.max_extrapolation_ratio);
  for (const auto& u : cal->units) {
    EXPECT_TRUE(u.not_identifiable.empty());
    for (const auto& p : u.parameters) EXPECT_TRUE(std::isfinite(p.sigma) && p.sigma > 0) << p.name;
  }
}

TEST(Calibration, ReportedUncertaintyMatchesTheScatter) {
  // The f_mm sigma from J^T J must describe the actual scatter of fitted f
  // over seeded noise: within a factor of 1.5 given 30 trials (chi-square
  // with 30 dof: a factor 1.5 on the std is far outside its spread).
  constexpr int kTrials = 30;
  const Sensor nominal = paper_prototype_sensor();
  const Sensor truth = as_built_sensor(nominal, {}, 9);
  const auto layout = calibration_layout({1600, 2000, 2400});
  double sq = 0, sigma = 0;
  for (int t = 0; t < kTrials; ++t) {
    const auto pts =
        synthetic_points(truth, layout, kSigmaPx, 500 + static_cast<unsigned long long>(t));
    const auto u = calibrate_physical(nominal, 0, pts);
    ASSERT_TRUE(u);
    sq += std::pow(u->model.physical()->f_mm - truth.units[0].physical()->f_mm, 2);
    sigma += u->parameters[kF].sigma / kTrials;
  }
  const double scatter = std::sqrt(sq / kTrials);
  EXPECT_GT(scatter, sigma / 1.5);
  EXPECT_LT(scatter, sigma * 1.5);
}

TEST(Calibration, HuberLossResistsAnOutlier) {
  const Sensor nominal = paper_prototype_sensor();
  const Sensor truth = as_built_sensor(nominal, {}, 31);
  auto pts = synthetic_points(truth, calibration_layout({1600, 2000, 2400}), kSigmaPx, 32);
  *pts[5].y_mm[0] += 20 * nominal.ccd.pitch_mm;  // a 20 px blunder (a reflection)
  CalibrationOptions robust;
  robust.huber_px = 3 * kSigmaPx;
  const auto plain = calibrate_physical(nominal, 0, pts);
  const auto huber = calibrate_physical(nominal, 0, pts, robust);
  ASSERT_TRUE(plain && huber);
  const double f_true = truth.units[0].physical()->f_mm;
  const double err_plain = std::abs(plain->model.physical()->f_mm - f_true);
  const double err_huber = std::abs(huber->model.physical()->f_mm - f_true);
  // The blunder pulls the plain fit; Huber down-weights it to a linear penalty.
  EXPECT_LT(err_huber, 0.5 * err_plain) << err_huber << " vs " << err_plain;
}

TEST(Calibration, WorksForMoreThanThreeUnits) {
  auto units = nominal_y_units(YLayout{});
  PhysicalUnit fourth = units[0];
  fourth.theta_rad = deg2rad(90);  // a fourth arm opposite unit 1
  units.push_back(fourth);
  const Sensor nominal = sensor_from_physical("yps4", CcdGeometry::tcd1304(), units);
  const Sensor truth = as_built_sensor(nominal, {}, 41);
  const auto pts = synthetic_points(truth, calibration_layout({1600, 2000, 2400}), kSigmaPx, 42);
  const auto cal = calibrate_sensor(nominal, pts, UnitModelKind::kPhysical);
  ASSERT_TRUE(cal) << cal.error().describe();
  ASSERT_EQ(cal->sensor.size(), 4u);
  EXPECT_EQ(cal->design.verdict, DesignVerdict::kOk) << cal->design.message;
  for (const auto& u : cal->units) EXPECT_LT(u.rms_px, 2 * kSigmaPx);  // fits down to the noise
}

TEST(Calibration, RejectsTooFewReadingsAndMismatchedPoints) {
  const Sensor nominal = paper_prototype_sensor();
  auto pts = synthetic_points(nominal, calibration_layout({2000}), 0.0, 1);
  pts.resize(7);  // 7 < 8 physical parameters
  const auto r = calibrate_sensor(nominal, pts, UnitModelKind::kPhysical);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
  pts[0].y_mm.pop_back();
  const auto r2 = calibrate_sensor(nominal, pts, UnitModelKind::kLcoef4);
  ASSERT_FALSE(r2);
  EXPECT_EQ(r2.error().code, ErrorCode::kInvalidArgument);
}

}  // namespace
}  // namespace ypsrig::solver
