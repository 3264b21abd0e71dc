#include <gtest/gtest.h>

#include <random>

#include "ypsrig/solver/fov.hpp"

namespace ypsrig::solver {
namespace {

Sensor fov_as_built_sensor() {
  auto units = nominal_y_units(YLayout{});
  units[0].alpha_rad = deg2rad(0.5);
  units[1].beta_rad = deg2rad(-0.4);
  units[2].f_mm *= 1.01;
  units[2].y0_mm = 0.2;
  units[2].h_mm = 37.5;
  units[1].k3_per_mm2 = 10e-3 / std::pow(14.592, 3);
  return sensor_from_physical("as-built", CcdGeometry::tcd1304(), units);
}

TEST(Fov, HalfSpacesAgreeWithTheProjection) {
  const Sensor s = fov_as_built_sensor();
  const FieldOfView fov(s);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> xy(-1500, 1500), z(-500, 4000);
  int visible = 0;
  for (int k = 0; k < 20000; ++k) {
    const Vec3 p(xy(rng), xy(rng), z(rng));
    const bool v = s.visible_on_all(p);
    visible += v ? 1 : 0;
    EXPECT_EQ(fov.visible(p), v) << p.transpose();
  }
  EXPECT_GT(visible, 1000);  // the sample exercised both sides of the boundary
}

TEST(Fov, VisibleLedsAtAPose) {
  const Sensor s = paper_prototype_sensor();
  const FieldOfView fov(s);
  const Rigid T = rigid_from_xyz_rpy(Vec3(100, 0, 50), {deg2rad(30), deg2rad(5), 0});
  const std::vector<Vec3> leds = {Vec3(100, 0, 2000), Vec3(5000, 0, 2000), Vec3(300, 200, 2000),
                                  Vec3(100, 0, -2000)};
  const std::vector<std::size_t> expected = {0, 2};
  EXPECT_EQ(visible_leds(s, T, leds), expected);
  EXPECT_EQ(fov.visible_leds(T, leds), expected);
  EXPECT_EQ(fov.count_visible(T, leds), 2u);
}

// The nominal Y: unit i sees a strip a_i . P in [c - L d / f, c + L d / f] at
// depth d = H - h below the lens. The three strips first meet at
// H0 = h + c f / L; just above, the region is the equilateral triangle
// a_i . P >= m with m = c - L d / f < 0: inradius |m|, area 3 sqrt(3) m^2.
TEST(Fov, LevelRegionGrowsFromAPointToATriangleToAHexagon) {
  const Sensor s = paper_prototype_sensor();
  const FieldOfView fov(s);
  const double L = s.ccd.usable_half_length_mm(), f = 38, h = 38, c = 55.4;
  const double H0 = h + c * f / L;
  EXPECT_TRUE(measurable_region_level(fov, H0 - 1).empty());
  const double H = 300, m = c - L * (H - h) / f;
  const MeasurableRegion tri = measurable_region_level(fov, H);
  ASSERT_EQ(tri.boundary.size(), 3u);
  constexpr double kRelTol = 1e-9;  // exact clipping: round-off only
  EXPECT_NEAR(tri.area_mm2, 3 * std::sqrt(3.0) * m * m, kRelTol * m * m);
  EXPECT_NEAR(tri.inscribed_radius_mm, -m, kRelTol * 100);
  EXPECT_NEAR(tri.bounding_radius_mm, -2 * m, kRelTol * 100);
  EXPECT_TRUE(tri.bounded);
  const MeasurableRegion hex = measurable_region_level(fov, 2000);
  EXPECT_EQ(hex.boundary.size(), 6u);
  EXPECT_GT(hex.area_mm2, tri.area_mm2);
  EXPECT_LT(hex.centroid.norm(), 1e-6);  // the Y is symmetric about O_B
}

TEST(Fov, RegionMatchesPointwiseVisibilityAtAPose) {
  const Sensor s = fov_as_built_sensor();
  const FieldOfView fov(s);
  const Rigid T = rigid_from_xyz_rpy(Vec3(-50, 80, 30), {deg2rad(70), deg2rad(6), deg2rad(-4)});
  const double z = 2200;
  const MeasurableRegion r = measurable_region(fov, T, z);
  ASSERT_FALSE(r.empty());
  // Grid count over the extent estimates the area; each boundary cell adds at
  // most one cell of error, ~perimeter/step cells in all.
  const double step = 10;
  const Rigid T_body_world = T.inverse();
  int inside = 0, agree = 0, total = 0;
  for (double x = r.min.x() - 50; x <= r.max.x() + 50; x += step) {
    for (double y = r.min.y() - 50; y <= r.max.y() + 50; y += step) {
      const bool v = s.visible_on_all(T_body_world.apply(Vec3(x, y, z)));
      inside += v ? 1 : 0;
      agree += v == r.contains(Vec2(x, y)) ? 1 : 0;
      ++total;
    }
  }
  double perimeter = 0;
  for (std::size_t i = 0; i < r.boundary.size(); ++i)
    perimeter += (r.boundary[(i + 1) % r.boundary.size()] - r.boundary[i]).norm();
  EXPECT_NEAR(inside * step * step, r.area_mm2, perimeter * step);
  EXPECT_GE(agree, total - static_cast<int>(perimeter / step));
}

TEST(Fov, SensorPositionsSeeingOneLedMirrorTheRegion) {
  // One LED at height H above a level sensor: the sensor positions that see
  // it are the measurable region at H, reflected through the LED.
  const Sensor s = paper_prototype_sensor();
  const FieldOfView fov(s);
  PositionGrid g;
  g.x_min_mm = g.y_min_mm = -1000;
  g.x_max_mm = g.y_max_mm = 1000;
  g.step_mm = 10;
  g.min_leds = 1;
  const double H = 1500;
  const auto map = sensor_positions_seeing(fov, {Vec3(0, 0, H)}, g);
  const MeasurableRegion r = measurable_region_level(fov, H);
  double perimeter = 0;
  for (std::size_t i = 0; i < r.boundary.size(); ++i)
    perimeter += (r.boundary[(i + 1) % r.boundary.size()] - r.boundary[i]).norm();
  EXPECT_NEAR(map.area_mm2, r.area_mm2, perimeter * g.step_mm);
  EXPECT_EQ(map.nx, 201);
  EXPECT_EQ(map.at(100, 100), 1);  // directly below the LED
  EXPECT_EQ(map.at(0, 0), 0);
  g.min_leds = 2;
  EXPECT_EQ(sensor_positions_seeing(fov, {Vec3(0, 0, H)}, g).cells_ok, 0);
}

}  // namespace
}  // namespace ypsrig::solver
