// Pins the kinematic convention of kinematics.hpp and axis.hpp: the nominal
// stage is Trans(x, y, z) · Rz(yaw) · Ry(pitch) · Rx(roll), and small axis
// errors move the flange by the amounts they should.
#include <gtest/gtest.h>

#include "ypsrig/drivers/axis.hpp"
#include "ypsrig/drivers/kinematics.hpp"

namespace ypsrig::drivers {
namespace {

using solver::deg2rad;
using solver::Vec3;

// Closed-form compositions: only round-off separates them.
constexpr double kExactTol = 1e-12;

TEST(Kinematics, NominalIsTranslationThenEulerZyx) {
  StagePose q;
  q[AxisKind::kX] = 10;
  q[AxisKind::kY] = -20;
  q[AxisKind::kZ] = 30;
  q[AxisKind::kYaw] = deg2rad(30);
  q[AxisKind::kPitch] = deg2rad(-10);
  q[AxisKind::kRoll] = deg2rad(5);
  const solver::Rigid T = nominal_T_base_flange(q);
  EXPECT_NEAR((T.t - Vec3(10, -20, 30)).norm(), 0, kExactTol);
  const solver::Mat3 R =
      solver::rotation_from_euler({q[AxisKind::kYaw], q[AxisKind::kPitch], q[AxisKind::kRoll]});
  EXPECT_NEAR((T.R - R).norm(), 0, kExactTol);
}

TEST(Kinematics, YawTurnsTheFlangeAboutBaseZ) {
  StagePose q;
  q[AxisKind::kYaw] = deg2rad(90);
  const solver::Rigid T = nominal_T_base_flange(q);
  // A point 100 mm along flange X ends up on base Y.
  EXPECT_NEAR((T.apply(Vec3(100, 0, 0)) - Vec3(0, 100, 0)).norm(), 0, kExactTol);
}

TEST(Kinematics, ScaleErrorStretchesTravel) {
  StageKinematics k;
  k.axis[AxisKind::kX].scale_error = 1e-3;
  StagePose q;
  q[AxisKind::kX] = 200;
  EXPECT_NEAR(k.T_base_flange(q).t.x(), 200.2, kExactTol);
}

TEST(Kinematics, TiltedZAxisLeansTheCarriage) {
  StageKinematics k;
  k.axis[AxisKind::kZ].tilt_a_rad = 1e-3;  // about X: Z leans towards -Y
  StagePose q;
  q[AxisKind::kZ] = 100;
  const Vec3 t = k.T_base_flange(q).t;
  EXPECT_NEAR(t.y(), -100 * std::sin(1e-3), kExactTol);
  EXPECT_NEAR(t.z(), 100 * std::cos(1e-3), kExactTol);
}

TEST(Kinematics, YawPivotOffsetMovesTheFlangeOnACircle) {
  StageKinematics k;
  k.axis[AxisKind::kYaw].pivot_offset_mm = Vec3(5, 0, 0);
  StagePose q;
  q[AxisKind::kYaw] = deg2rad(180);
  // Rotating 180 deg about a pivot at x = 5 carries the flange origin to x = 10.
  constexpr double kRotationTol = 1e-9;  // mm: cos/sin of pi are off by ~1e-16, times 5 mm
  EXPECT_NEAR((k.T_base_flange(q).t - Vec3(10, 0, 0)).norm(), 0, kRotationTol);
  q[AxisKind::kYaw] = 0;
  EXPECT_NEAR(k.T_base_flange(q).t.norm(), 0, kExactTol) << "no offset at zero";
}

TEST(Axis, NamesRoundTripAndUnits) {
  for (AxisKind a : kAllAxes) {
    auto back = axis_from_string(to_string(a));
    ASSERT_TRUE(back);
    EXPECT_EQ(*back, a);
  }
  EXPECT_FALSE(axis_from_string("w"));
  EXPECT_STREQ(unit_of(AxisKind::kZ), "mm");
  EXPECT_STREQ(unit_of(AxisKind::kPitch), "rad");
}

TEST(Axis, SoftLimitsNameTheFirstViolation) {
  SoftLimits lim;
  lim.range[AxisKind::kX] = AxisRange{-100, 100};
  lim.range[AxisKind::kYaw] = AxisRange{-1, 1};
  StagePose q;
  q[AxisKind::kX] = 50;
  q[AxisKind::kYaw] = 2;
  const std::vector<AxisKind> axes = {AxisKind::kX, AxisKind::kYaw};
  EXPECT_EQ(lim.first_violation(q, axes), AxisKind::kYaw);
  q[AxisKind::kYaw] = 0.5;
  EXPECT_FALSE(lim.first_violation(q, axes));
  q[AxisKind::kX] = std::nan("");
  EXPECT_EQ(lim.first_violation(q, axes), AxisKind::kX) << "NaN is never inside";
}

}  // namespace
}  // namespace ypsrig::drivers
