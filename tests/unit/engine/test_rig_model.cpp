// RigModel::from: what a run measures with, from the rig file and a calibration.
#include <gtest/gtest.h>

#include <algorithm>

#include "support/paths.hpp"
#include "unit/solver/observe_util.hpp"
#include "ypsrig/rig/config/calibration_file.hpp"
#include "ypsrig/rig/config/rig_file.hpp"
#include "ypsrig/rig/engine/measurement_path.hpp"
#include "ypsrig/solver/calibration.hpp"
#include "ypsrig/solver/reconstruction.hpp"

namespace ypsrig::rig::engine {
namespace {

using ypsrig::test::kSourceDir;
const std::string kSimRig = kSourceDir + "/fixtures/rigs/sim.yaml";
const std::string kCalibration = kSourceDir + "/tests/unit/engine/crash-trial-calibration.yaml";

// A body-frame point well inside every unit's field of view (mm).
const solver::Vec3 kSeenPoint{10.0, 5.0, 400.0};

TEST(RigModelFrom, TheRigFileAloneMeasuresWithItsNominalSensor) {
  const RigDescription rig = load_rig_file(kSimRig);
  const RigModel m = RigModel::from(rig);
  ASSERT_EQ(m.sensor.size(), rig.sensor.size());
  ASSERT_TRUE(rig.sensor.reading_mm(0, kSeenPoint));
  EXPECT_EQ(m.sensor.reading_mm(0, kSeenPoint), rig.sensor.reading_mm(0, kSeenPoint));
  EXPECT_EQ(m.nominal_sensor.reading_mm(0, kSeenPoint), rig.sensor.reading_mm(0, kSeenPoint));
  ASSERT_EQ(m.leds_world_mm.size(), rig.leds.leds.size());
  ASSERT_EQ(m.led_survey_mm.size(), rig.leds.leds.size());
  for (std::size_t i = 0; i < rig.leds.leds.size(); ++i) {
    EXPECT_EQ(m.leds_world_mm[i], rig.leds.leds[i].position_world_mm);
    EXPECT_EQ(m.led_survey_mm[i],
              rig.leds.leds[i].survey_uncertainty_mm.value_or(rig.uncertainty.led_survey_mm));
  }
  EXPECT_TRUE(m.T_flange_body.t.isApprox(rig.mount.value_or(solver::Rigid{}).t));
  EXPECT_TRUE(m.T_world_base.t.isApprox(rig.base.value_or(solver::Rigid{}).t));
  EXPECT_EQ(m.motion.axes.size(), kAllAxes.size()) << "a sim stage's motion orders the poses";
  EXPECT_EQ(m.readout, Nanoseconds{0});
}

TEST(RigModelFrom, ACalibrationReplacesTheSensorMeasuredWithNotTheNominalOne) {
  const RigDescription rig = load_rig_file(kSimRig);
  const CalibrationFile cal = load_calibration_file(kCalibration);
  const RigModel m = RigModel::from(rig, cal, std::chrono::milliseconds(3));
  ASSERT_TRUE(cal.sensor.reading_mm(0, kSeenPoint));
  ASSERT_NE(cal.sensor.reading_mm(0, kSeenPoint), rig.sensor.reading_mm(0, kSeenPoint))
      << "the calibration differs from the nominal sensor, or this test shows nothing";
  EXPECT_EQ(m.sensor.reading_mm(0, kSeenPoint), cal.sensor.reading_mm(0, kSeenPoint));
  EXPECT_EQ(m.nominal_sensor.reading_mm(0, kSeenPoint), rig.sensor.reading_mm(0, kSeenPoint));
  EXPECT_EQ(m.readout, std::chrono::milliseconds(3));
}


// A calibration file whose units carry a parameter covariance (that of a
// physical fit: 8 parameters, internal units), as `ypsrig calibrate` writes.
CalibrationFile calibration_with_covariance() {
  CalibrationFile cal = load_calibration_file(kCalibration);
  for (std::size_t i = 0; i < cal.units.size(); ++i) {
    const auto k = static_cast<Eigen::Index>(solver::kPhysicalParamCount);
    Eigen::MatrixXd c = Eigen::MatrixXd::Zero(k, k);
    // mm^2 for c, f, h, y0; rad^2 for the angles; k3 (1/mm^2)^2.
    c.diagonal() << 1e-8, 1e-3, 1e-4, 4e-2, 1e-4, 4e-8, 4e-8, 1e-12;
    cal.units[i].covariance = c * double(i + 1);
  }
  return cal;
}

TEST(RigModelFrom, ACalibrationBringsItsParameterCovariance) {
  const RigDescription rig = load_rig_file(kSimRig);
  EXPECT_TRUE(RigModel::from(rig).calibration_covariance.empty()) << "a nominal sensor has none";
  const CalibrationFile cal = calibration_with_covariance();
  const RigModel m = RigModel::from(rig, cal);
  ASSERT_EQ(m.calibration_covariance.size(), cal.units.size());
  for (std::size_t i = 0; i < cal.units.size(); ++i)
    EXPECT_EQ(m.calibration_covariance[i], cal.units[i].covariance) << "unit " << i + 1;
}

// The budget of a pose measured with a calibrated sensor has a `calibration`
// line (systematic) exactly when the calibration carries its covariance, and
// it adds to the combined uncertainty.
TEST(PoseUncertainty, ACalibrationsCovarianceIsASystematicSource) {
  const RigDescription rig = load_rig_file(kSimRig);
  const RigModel with = RigModel::from(rig, calibration_with_covariance());
  RigModel without = with;
  without.calibration_covariance.clear();
  const drivers::StagePose q{};
  const solver::Rigid T = with.T_world_body(q);
  const auto all = solver::testing::observe(with.sensor, T, with.leds_world_mm);
  std::vector<solver::LedObservation> obs;
  std::vector<std::size_t> leds;
  for (std::size_t k = 0; k < all.size(); ++k)
    if (std::all_of(all[k].y_mm.begin(), all[k].y_mm.end(), [](const auto& y) { return y; })) {
      obs.push_back(all[k]);
      leds.push_back(k);
    }
  ASSERT_GE(obs.size(), 3u) << "LEDs seen by every unit at the home pose";
  constexpr double kSigmaY = 0.0004;  // mm: 0.05 px
  solver::PoseOptions po;
  po.initial_T_world_body = T;
  po.sigma_y_mm = kSigmaY;
  const auto pose = solver::solve_pose_direct(with.sensor, obs, po);
  ASSERT_EQ(pose.status, solver::PoseStatus::kOk);
  auto budget_has = [](const solver::LengthUncertainty& u, const std::string& source) {
    return std::any_of(u.budget.begin(), u.budget.end(), [&](const solver::BudgetLine& b) {
      return b.source == source && b.systematic && b.standard > 0;
    });
  };
  const auto u_with =
      pose_uncertainty(with, reference_contributions(with, q), pose, obs, leds, kSigmaY);
  const auto u_without =
      pose_uncertainty(without, reference_contributions(without, q), pose, obs, leds, kSigmaY);
  EXPECT_TRUE(budget_has(u_with.position_mm, "calibration"));
  EXPECT_TRUE(budget_has(u_with.attitude_rad, "calibration"));
  EXPECT_FALSE(budget_has(u_without.position_mm, "calibration"));
  EXPECT_GT(u_with.position_mm.expanded, u_without.position_mm.expanded);
  EXPECT_GT(u_with.attitude_rad.expanded, u_without.attitude_rad.expanded);
  // And the point error of a reconstructed LED.
  const auto rc = solver::reconstruct(with.sensor, obs[0].y_mm);
  ASSERT_EQ(rc.status, solver::ReconstructionStatus::kOk);
  const auto p_with = point_uncertainty(with, reference_contributions(with, q), T, obs[0],
                                        rc.p_body, leds[0], kSigmaY);
  const auto p_without = point_uncertainty(without, reference_contributions(without, q), T,
                                           obs[0], rc.p_body, leds[0], kSigmaY);
  EXPECT_TRUE(budget_has(p_with, "calibration"));
  EXPECT_FALSE(budget_has(p_without, "calibration"));
  EXPECT_GT(p_with.expanded, p_without.expanded);
}

}  // namespace
}  // namespace ypsrig::rig::engine
