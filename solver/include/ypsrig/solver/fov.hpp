// Field of view: which LEDs a sensor sees, and the measurable region per
// height (the paper's Figs. 5–6), as numbers a planner and a report can use.
//
// "Visible" is SENSOR_MODEL.md's: in front of the lens and |y| within the
// CCD's usable half-length, on EVERY unit. For one unit that set is the
// intersection of three half-spaces of the body frame (the plane model's
// denominator sign and the two reading limits, undistorted), so in any plane
// the region seen by all units is a convex polygon; it is computed exactly by
// clipping, not sampled.
//
// Frames: LEDs and regions in the world frame (mm); the pose is T_world_body.
// All functions are pure and thread-safe; FieldOfView is immutable.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "ypsrig/solver/sensor.hpp"

namespace ypsrig::solver {

using Vec2 = Eigen::Vector2d;

// Indices (into leds_world, ascending) of the LEDs visible on all units of the
// sensor at T_world_body. Exactly Sensor::visible_on_all per LED.
std::vector<std::size_t> visible_leds(const Sensor& sensor, const Rigid& T_world_body,
                                      const std::vector<Vec3>& leds_world);

// A point p is seen by all units iff n_j · p_body + c_j >= 0 for every plane j.
struct HalfSpace {
  Vec3 n = Vec3::Zero();
  double c = 0;
};

// The sensor's visibility as half-spaces (3 per unit), precomputed once.
// Agrees with Sensor::visible_on_all except on the boundary itself (measure
// zero) and for a distortion so strong that y(u) is not monotone on the CCD.
class FieldOfView final {
 public:
  explicit FieldOfView(const Sensor& sensor);
  const std::vector<HalfSpace>& half_spaces() const { return planes_; }
  bool visible(const Vec3& p_body) const;
  std::vector<std::size_t> visible_leds(const Rigid& T_world_body,
                                        const std::vector<Vec3>& leds_world) const;
  std::size_t count_visible(const Rigid& T_world_body, const std::vector<Vec3>& leds_world) const;

 private:
  std::vector<HalfSpace> planes_;
};

// The region of the world plane Z = z_world_mm whose points the sensor sees
// on all units, at a pose. Empty when no point qualifies.
struct MeasurableRegion {
  double z_world_mm = 0;
  std::vector<Vec2> boundary;  // convex polygon, counter-clockwise, world XY (mm)
  double area_mm2 = 0;
  Vec2 centroid = Vec2::Constant(std::nan(""));  // world XY (mm)
  // Around the sensor's world XY position (t_world_body.xy): every point
  // within inscribed_radius_mm of it is visible (0 when it lies outside the
  // region), no point farther than bounding_radius_mm is.
  double inscribed_radius_mm = 0;
  double bounding_radius_mm = 0;
  Vec2 min = Vec2::Constant(std::nan("")), max = Vec2::Constant(std::nan(""));  // extent
  // False when the region reached the clipping square (max_extent_mm): the
  // true region is larger (a degenerate sensor, e.g. parallel units).
  bool bounded = true;

  bool empty() const { return boundary.size() < 3; }
  bool contains(const Vec2& xy_world_mm) const;
};

struct RegionOptions {
  double max_extent_mm = 1e5;  // half-side of the clipping square around the sensor
};

MeasurableRegion measurable_region(const FieldOfView& fov, const Rigid& T_world_body,
                                   double z_world_mm, const RegionOptions& options = {});
// The paper's Fig. 6: a level sensor at the world origin, LEDs at height_mm
// above its body origin.
MeasurableRegion measurable_region_level(const FieldOfView& fov, double height_mm,
                                         const RegionOptions& options = {});

// Converse: for fixed LEDs, which sensor positions (world XY, at a fixed body
// height and attitude) see at least min_leds LEDs. Sampled on a grid.
struct PositionGrid {
  double x_min_mm = -500, x_max_mm = 500, y_min_mm = -500, y_max_mm = 500;
  double step_mm = 10;
  double z_mm = 0;  // world Z of the body origin
  Mat3 R_world_body = Mat3::Identity();
  int min_leds = 3;
};

struct SensorPositionMap {
  PositionGrid grid;
  int nx = 0, ny = 0;                // cell (ix, iy) is at x_min + ix*step, y_min + iy*step
  std::vector<std::uint16_t> count;  // LEDs visible, row-major: count[iy * nx + ix]
  int cells_ok = 0;                  // cells with count >= min_leds
  double area_mm2 = 0;               // cells_ok * step^2

  int at(int ix, int iy) const { return count[static_cast<std::size_t>(iy * nx + ix)]; }
};

SensorPositionMap sensor_positions_seeing(const FieldOfView& fov,
                                          const std::vector<Vec3>& leds_world,
                                          const PositionGrid& grid);

}  // namespace ypsrig::solver
