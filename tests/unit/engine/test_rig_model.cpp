// RigModel::from: what a run measures with, from the rig file and a calibration.
#include <gtest/gtest.h>

#include "support/paths.hpp"
#include "ypsrig/rig/config/calibration_file.hpp"
#include "ypsrig/rig/config/rig_file.hpp"
#include "ypsrig/rig/engine/measurement_path.hpp"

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

}  // namespace
}  // namespace ypsrig::rig::engine
