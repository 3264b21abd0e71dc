// Pins SENSOR_MODEL.md: frames, signs, pixel conversion and the equivalent
// linear models of the nominal Y.
#include <gtest/gtest.h>

#include <cmath>

#include "ypsrig/solver/reconstruction.hpp"
#include "ypsrig/solver/sensor.hpp"

namespace ypsrig::solver {
namespace {

// Coefficients are derived in closed form, so only round-off separates them.
constexpr double kExactTol = 1e-12;

TEST(Conventions, MeasuringDirectionsOfTheNominalY) {
  const auto units = nominal_y_units(YLayout{});
  ASSERT_EQ(units.size(), 3u);
  const Vec3 expected[3] = {
      {0, 1, 0}, {-std::sqrt(3.0) / 2, -0.5, 0}, {std::sqrt(3.0) / 2, -0.5, 0}};
  Vec3 sum = Vec3::Zero();
  for (int i = 0; i < 3; ++i) {
    const UnitFrame fr = unit_frame(units[i]);
    EXPECT_NEAR((fr.e_y - expected[i]).norm(), 0.0, kExactTol) << "unit " << i + 1;
    EXPECT_NEAR((fr.e_z - Vec3::UnitZ()).norm(), 0.0, kExactTol);
    // e_x = e_y x e_z, the cylinder axis.
    EXPECT_NEAR((fr.e_x - fr.e_y.cross(fr.e_z)).norm(), 0.0, kExactTol);
    sum += fr.e_y;
  }
  EXPECT_NEAR(sum.norm(), 0.0, kExactTol) << "a Y's measuring directions sum to zero";
}

TEST(Conventions, Lcoef4OfTheNominalY) {
  const auto units = nominal_y_units(YLayout{});
  const double h = std::sqrt(3.0) / 2;
  const std::array<std::array<double, 4>, 3> expected = {
      {{0, 1, 0, 55.4}, {-h, -0.5, 0, 55.4}, {h, -0.5, 0, 55.4}}};
  for (int i = 0; i < 3; ++i) {
    const Lcoef4 l = lcoef4_from_physical(units[i]);
    for (int k = 0; k < 4; ++k) EXPECT_NEAR(l.L[k], expected[i][k], kExactTol) << i << "," << k;
    EXPECT_DOUBLE_EQ(l.f_mm, 38.0);
  }
}

TEST(Conventions, LedStraightAboveTheOriginLandsOutsideTheCentre) {
  // P = (0, 0, Z): e_y.d = c, e_z.d = Z - f, so y = -f c / (Z - f): negative,
  // i.e. away from O_B, and u = (N-1)/2 - y/pitch above the centre pixel.
  const Sensor s = paper_prototype_sensor();
  const double Z = 2000.0, f = 38.0, c = 55.4;
  const double y_expected = -f * c / (Z - f);
  for (std::size_t i = 0; i < 3; ++i) {
    const auto y = s.reading_mm(i, Vec3(0, 0, Z));
    ASSERT_TRUE(y.has_value());
    EXPECT_NEAR(*y, y_expected, kExactTol);
    constexpr double kPixelTol = 1e-9;  // u ~ 2e3 px from y / 0.008 mm: round-off
    EXPECT_NEAR(s.ccd.u_from_y(*y), 1823.5 + (f * c / (Z - f)) / 0.008, kPixelTol);
  }
}

TEST(Conventions, PixelZeroIsTheInnerEnd) {
  const CcdGeometry ccd = CcdGeometry::tcd1304();
  EXPECT_DOUBLE_EQ(ccd.u_from_y(0.0), 1823.5);
  constexpr double kPixelTol = 1e-9;                                 // u ~ 2e3 px: round-off only
  EXPECT_NEAR(ccd.u_from_y(ccd.half_length_mm()), -0.5, kPixelTol);  // inner edge of pixel 0
  EXPECT_NEAR(ccd.y_from_u(ccd.u_from_y(3.21)), 3.21, kExactTol);
}

TEST(Conventions, PointMovingTowardsTheUnitOriginSideMovesImageOutwards) {
  // Unit 1 measures along +Y (towards O_B from its arm at -Y). A point moving
  // +Y moves the image to -y (inverted by the lens).
  const Sensor s = paper_prototype_sensor();
  const double y_a = *s.reading_mm(0, Vec3(0, 0, 2000));
  const double y_b = *s.reading_mm(0, Vec3(0, 10, 2000));
  EXPECT_LT(y_b, y_a);
}

TEST(Conventions, Dlt7OfPhysicalEqualsProjection) {
  PhysicalUnit u = nominal_y_units(YLayout{})[1];
  u.alpha_rad = 0.01;
  u.beta_rad = -0.02;
  u.h_mm = 37.5;
  u.y0_mm = 0.05;
  const UnitModel phys = UnitModel::from_physical(u);
  const UnitModel lin = UnitModel::from_dlt7(dlt7_from_physical(u));
  for (const Vec3& p : {Vec3(100, -200, 1800), Vec3(-300, 50, 2500), Vec3(0, 0, 500)}) {
    EXPECT_NEAR(*phys.project_mm(p), *lin.project_mm(p), kExactTol);
  }
}

TEST(Conventions, Lcoef4IsTheAlignedSpecialCaseOfDlt7) {
  const PhysicalUnit u = nominal_y_units(YLayout{})[2];
  const Dlt7 d = dlt7_from_physical(u);
  const Dlt7 l = dlt7_from_lcoef4(lcoef4_from_physical(u));
  for (int k = 0; k < 7; ++k) EXPECT_NEAR(d.L[k], l.L[k], kExactTol) << "L" << k + 1;
  EXPECT_NEAR(d.L[6], -1.0 / 38.0, kExactTol);
}

TEST(Conventions, BehindTheLensIsNotVisible) {
  const Sensor s = paper_prototype_sensor();
  EXPECT_FALSE(s.reading_mm(0, Vec3(0, 0, 10)).has_value());
  EXPECT_FALSE(s.units[0].project_mm(Vec3(0, 0, -100)).has_value());
  // Far off-axis: in front, but the image falls off the 29.18 mm CCD.
  EXPECT_TRUE(s.units[0].project_mm(Vec3(0, 3000, 600)).has_value());
  EXPECT_FALSE(s.reading_mm(0, Vec3(0, 3000, 600)).has_value());
}

TEST(Conventions, DistortionRoundTrip) {
  PhysicalUnit u = nominal_y_units(YLayout{})[0];
  u.k3_per_mm2 = 10e-3 / std::pow(14.592, 3);  // 10 µm at the CCD end
  u.y0_mm = 0.02;
  const UnitModel m = UnitModel::from_physical(u);
  const Vec3 p(150, -400, 1900);
  const double y = *m.project_mm(p);
  const double y_lin = *UnitModel::from_dlt7(m.linear()).project_mm(p);
  EXPECT_NEAR(m.undistort_mm(y), y_lin, kExactTol);
}

}  // namespace
}  // namespace ypsrig::solver
