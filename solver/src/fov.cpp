#include "ypsrig/solver/fov.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace ypsrig::solver {

std::vector<std::size_t> visible_leds(const Sensor& sensor, const Rigid& T_world_body,
                                      const std::vector<Vec3>& leds_world) {
  std::vector<std::size_t> out;
  const Rigid T_body_world = T_world_body.inverse();
  for (std::size_t k = 0; k < leds_world.size(); ++k)
    if (sensor.visible_on_all(T_body_world.apply(leds_world[k]))) out.push_back(k);
  return out;
}

FieldOfView::FieldOfView(const Sensor& sensor) {
  const double half = sensor.ccd.usable_half_length_mm();
  for (const UnitModel& m : sensor.units) {
    const auto& L = m.linear().L;
    const Vec3 num(L[0], L[1], L[2]), den(L[4], L[5], L[6]);
    // The plane model predicts the undistorted reading y_lin = num/den, with
    // den < 0 in front; the CCD's limits map to limits on y_lin.
    const double hi = m.undistort_mm(half), lo = m.undistort_mm(-half);
    planes_.push_back({-den, -1.0});                 // den < 0
    planes_.push_back({num - hi * den, L[3] - hi});  // y_lin <= hi (den < 0 flips)
    planes_.push_back({lo * den - num, lo - L[3]});  // y_lin >= lo
  }
}

bool FieldOfView::visible(const Vec3& p) const {
  for (const HalfSpace& h : planes_)
    if (!(h.n.dot(p) + h.c >= 0)) return false;
  return true;
}

std::size_t FieldOfView::count_visible(const Rigid& T_world_body,
                                       const std::vector<Vec3>& leds_world) const {
  const Mat3 Rt = T_world_body.R.transpose();
  std::size_t n = 0;
  for (const Vec3& a : leds_world) n += visible(Rt * (a - T_world_body.t)) ? 1 : 0;
  return n;
}

std::vector<std::size_t> FieldOfView::visible_leds(const Rigid& T_world_body,
                                                   const std::vector<Vec3>& leds_world) const {
  const Mat3 Rt = T_world_body.R.transpose();
  std::vector<std::size_t> out;
  for (std::size_t k = 0; k < leds_world.size(); ++k)
    if (visible(Rt * (leds_world[k] - T_world_body.t))) out.push_back(k);
  return out;
}

namespace {

double cross2(const Vec2& a, const Vec2& b) {
  return a.x() * b.y() - a.y() * b.x();
}

// Keeps the part of a convex polygon where a · p + c >= 0 (Sutherland–Hodgman).
std::vector<Vec2> clip(const std::vector<Vec2>& poly, const Vec2& a, double c) {
  std::vector<Vec2> out;
  const std::size_t n = poly.size();
  for (std::size_t i = 0; i < n; ++i) {
    const Vec2& p = poly[i];
    const Vec2& q = poly[(i + 1) % n];
    const double fp = a.dot(p) + c, fq = a.dot(q) + c;
    if (fp >= 0) out.push_back(p);
    if ((fp >= 0) != (fq >= 0)) out.push_back(p + (q - p) * (fp / (fp - fq)));
  }
  return out;
}

}  // namespace

bool MeasurableRegion::contains(const Vec2& xy) const {
  if (empty()) return false;
  for (std::size_t i = 0; i < boundary.size(); ++i) {
    const Vec2& p = boundary[i];
    const Vec2& q = boundary[(i + 1) % boundary.size()];
    if (cross2(q - p, xy - p) < 0) return false;
  }
  return true;
}

MeasurableRegion measurable_region(const FieldOfView& fov, const Rigid& T_world_body,
                                   double z_world_mm, const RegionOptions& opt) {
  MeasurableRegion r;
  r.z_world_mm = z_world_mm;
  const Vec2 s = T_world_body.t.head<2>();
  const double E = opt.max_extent_mm;
  std::vector<Vec2> poly = {s + Vec2(-E, -E), s + Vec2(E, -E), s + Vec2(E, E), s + Vec2(-E, E)};
  // n · R^T (P - t) + c = (R n) · P - (R n) · t + c, with P = (x, y, z_world).
  for (const HalfSpace& h : fov.half_spaces()) {
    const Vec3 nw = T_world_body.R * h.n;
    const double c = nw.z() * z_world_mm - nw.dot(T_world_body.t) + h.c;
    poly = clip(poly, nw.head<2>(), c);
    if (poly.size() < 3) return r;
  }
  // Drop the near-duplicate vertices clipping leaves where a line passes through a corner.
  std::vector<Vec2> clean;
  const double eps = 1e-9 * E;
  for (const Vec2& p : poly)
    if (clean.empty() || (p - clean.back()).norm() > eps) clean.push_back(p);
  while (clean.size() > 1 && (clean.front() - clean.back()).norm() <= eps) clean.pop_back();
  if (clean.size() < 3) return r;
  r.boundary = std::move(clean);

  double a2 = 0;
  Vec2 cg = Vec2::Zero();
  r.min = Vec2::Constant(std::numeric_limits<double>::infinity());
  r.max = -r.min;
  const std::size_t n = r.boundary.size();
  for (std::size_t i = 0; i < n; ++i) {
    const Vec2& p = r.boundary[i];
    const Vec2& q = r.boundary[(i + 1) % n];
    const double w = cross2(p, q);
    a2 += w;
    cg += (p + q) * w;
    r.min = r.min.cwiseMin(p);
    r.max = r.max.cwiseMax(p);
    r.bounding_radius_mm = std::max(r.bounding_radius_mm, (p - s).norm());
    if ((p - s).cwiseAbs().maxCoeff() >= E * (1 - 1e-9)) r.bounded = false;
  }
  r.area_mm2 = a2 / 2;
  r.centroid = cg / (3 * a2);
  if (r.contains(s)) {
    double d = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < n; ++i) {
      const Vec2& p = r.boundary[i];
      const Vec2 e = r.boundary[(i + 1) % n] - p;
      d = std::min(d, cross2(e, s - p) / e.norm());
    }
    r.inscribed_radius_mm = d;
  }
  return r;
}

MeasurableRegion measurable_region_level(const FieldOfView& fov, double height_mm,
                                         const RegionOptions& options) {
  return measurable_region(fov, Rigid::identity(), height_mm, options);
}

SensorPositionMap sensor_positions_seeing(const FieldOfView& fov,
                                          const std::vector<Vec3>& leds_world,
                                          const PositionGrid& grid) {
  SensorPositionMap m;
  m.grid = grid;
  m.nx = static_cast<int>(std::floor((grid.x_max_mm - grid.x_min_mm) / grid.step_mm + 1e-9)) + 1;
  m.ny = static_cast<int>(std::floor((grid.y_max_mm - grid.y_min_mm) / grid.step_mm + 1e-9)) + 1;
  m.count.assign(static_cast<std::size_t>(m.nx * m.ny), 0);
  Rigid T{grid.R_world_body, Vec3::Zero()};
  for (int iy = 0; iy < m.ny; ++iy) {
    for (int ix = 0; ix < m.nx; ++ix) {
      T.t = Vec3(grid.x_min_mm + ix * grid.step_mm, grid.y_min_mm + iy * grid.step_mm, grid.z_mm);
      const auto c = static_cast<std::uint16_t>(
          std::min<std::size_t>(fov.count_visible(T, leds_world), 0xFFFF));
      m.count[static_cast<std::size_t>(iy * m.nx + ix)] = c;
      if (c >= grid.min_leds) ++m.cells_ok;
    }
  }
  m.area_mm2 = m.cells_ok * grid.step_mm * grid.step_mm;
  return m;
}

}  // namespace ypsrig::solver
