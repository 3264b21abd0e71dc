// One imaging unit (ODIU): a cylindrical lens above a linear CCD, and the
// three equivalent models of SENSOR_MODEL.md (physical, dlt7, lcoef4).
//
// Frames: every point here is in the sensor's body frame B, mm. A unit's
// reading y is in mm along the CCD from its centre, positive towards O_B;
// pixels u are converted by CcdGeometry. Angles are radians.
// All functions are pure and thread-safe.
#pragma once

#include <array>
#include <cmath>
#include <optional>

#include "ypsrig/solver/geometry.hpp"

namespace ypsrig::solver {

// Effective-pixel geometry of a linear CCD and its raw line layout.
struct CcdGeometry {
  int effective_pixels = 3648;  // N
  double pitch_mm = 0.008;
  double margin_px = 0;  // excluded at each end for visibility

  // Raw line layout (TCD1304 defaults; HARDWARE.md).
  int raw_elements = 3694;
  int leading_elements = 32;  // raw element leading_elements + j is effective pixel j
  int shielded_first = 16;    // optically shielded dark reference, inclusive
  int shielded_last = 27;

  static CcdGeometry tcd1304() { return {}; }

  double half_length_mm() const { return effective_pixels * pitch_mm / 2.0; }
  // Half-length inside which a reading counts as visible.
  double usable_half_length_mm() const { return half_length_mm() - margin_px * pitch_mm; }
  // u = (N - 1)/2 - y / pitch; pixel j has its centre at u = j, pixel 0 nearest O_B.
  double u_from_y(double y_mm) const { return (effective_pixels - 1) / 2.0 - y_mm / pitch_mm; }
  double y_from_u(double u_px) const { return ((effective_pixels - 1) / 2.0 - u_px) * pitch_mm; }
};

// Physical parameters of one unit (SENSOR_MODEL.md table).
struct PhysicalUnit {
  double theta_rad = 0;   // azimuth of the outward arm direction a
  double c_mm = 55.4;     // radial position of the CCD centre along the arm
  double f_mm = 38.0;     // lens-to-CCD distance
  double h_mm = 38.0;     // height of the lens principal line above the CCD plane
  double y0_mm = 0;       // principal-point offset along the CCD
  double alpha_rad = 0;   // tilt about the cylinder axis e_x0
  double beta_rad = 0;    // tilt about the measuring axis e_y0
  double k3_per_mm2 = 0;  // cubic distortion: y = y0 + u + k3 u^3
};

// Index of each physical parameter in a flat parameter block (Ceres, covariances).
enum PhysicalParam : int { kTheta = 0, kC, kF, kH, kY0, kAlpha, kBeta, kK3, kPhysicalParamCount };
std::array<double, kPhysicalParamCount> to_array(const PhysicalUnit& u);
PhysicalUnit physical_from_array(const std::array<double, kPhysicalParamCount>& a);

// Unit frame (e_x cylinder axis, e_y measuring direction, e_z optical axis)
// after the tilts, and the lens principal point C, all in the body frame.
struct UnitFrame {
  Vec3 e_x, e_y, e_z;
  Vec3 C;  // mm
};
UnitFrame unit_frame(const PhysicalUnit& u);

// Templated physical projection, for automatic differentiation.
// params: kPhysicalParamCount values in PhysicalParam order; p: body point (mm).
// Writes y (mm) and the depth e_z·(P - C) (mm; the point is in front iff > 0).
template <typename T>
void physical_project(const T* params, const T* p, T* y_mm, T* depth_mm) {
  using std::cos;
  using std::sin;
  const T ct = cos(params[kTheta]), st = sin(params[kTheta]);
  const T ca = cos(params[kAlpha]), sa = sin(params[kAlpha]);
  const T cb = cos(params[kBeta]), sb = sin(params[kBeta]);
  // e_y0 = -a, e_z0 = (0,0,1), e_x0 = e_y0 x e_z0 = (-sin theta, cos theta, 0).
  const T ey0[3] = {-ct, -st, T(0)};
  const T ex0[3] = {-st, ct, T(0)};
  // M = Rot(e_y0, beta) Rot(e_x0, alpha):
  //   e_y = cos a e_y0 + sin a (cos b e_z0 + sin b e_x0)
  //   e_z = cos a (cos b e_z0 + sin b e_x0) - sin a e_y0
  T ey[3], ez[3];
  for (int k = 0; k < 3; ++k) {
    const T ez0k = (k == 2) ? T(1) : T(0);
    const T rot_z0 = cb * ez0k + sb * ex0[k];
    ey[k] = ca * ey0[k] + sa * rot_z0;
    ez[k] = ca * rot_z0 - sa * ey0[k];
  }
  const T C[3] = {params[kC] * ct, params[kC] * st, params[kH]};
  const T d[3] = {p[0] - C[0], p[1] - C[1], p[2] - C[2]};
  const T num = ey[0] * d[0] + ey[1] * d[1] + ey[2] * d[2];
  const T den = ez[0] * d[0] + ez[1] * d[1] + ez[2] * d[2];
  const T u = -params[kF] * num / den;
  *y_mm = params[kY0] + u + params[kK3] * u * u * u;
  *depth_mm = den;
}

// dlt7 (Wu Jian et al. 2004): y = (L1 X + L2 Y + L3 Z + L4) / (L5 X + L6 Y + L7 Z + 1).
// Stored as L[0..6] = L1..L7. A point is in front of the lens iff the
// denominator is negative (the body origin, behind every lens, gives +1).
struct Dlt7 {
  std::array<double, 7> L{};
};

// lcoef4 (paper eq. 3): L1 X + L2 Y + L3 Z + L4 = (1 - Z/f) y, f known.
struct Lcoef4 {
  std::array<double, 4> L{};
  double f_mm = 38.0;
};

// Exact dlt7 of a physical unit without its distortion (k3 ignored).
Dlt7 dlt7_from_physical(const PhysicalUnit& u);
// lcoef4 is dlt7 with L5 = L6 = 0, L7 = -1/f.
Dlt7 dlt7_from_lcoef4(const Lcoef4& m);
// lcoef4 of a physical unit per SENSOR_MODEL.md: (e_y.x, e_y.y, -y0/f, c + y0).
// Exact only for an aligned unit (alpha = beta = 0, h = f, k3 = 0).
Lcoef4 lcoef4_from_physical(const PhysicalUnit& u);

enum class UnitModelKind { kLcoef4, kDlt7, kPhysical };
const char* to_string(UnitModelKind kind);

// A calibrated unit of any of the three kinds, behind one projection.
class UnitModel final {
 public:
  static UnitModel from_physical(const PhysicalUnit& u);
  static UnitModel from_dlt7(const Dlt7& m);
  static UnitModel from_lcoef4(const Lcoef4& m);

  UnitModelKind kind() const { return kind_; }
  // Present only for kind() == kPhysical / kLcoef4.
  const std::optional<PhysicalUnit>& physical() const { return physical_; }
  const std::optional<Lcoef4>& lcoef4() const { return lcoef4_; }
  // The exact plane model of the undistorted reading (any kind).
  const Dlt7& linear() const { return linear_; }

  // Reading y (mm) of body point p, distortion included; nullopt when p is not
  // in front of the lens. Optional gradient dy/dp (1/1, body frame).
  std::optional<double> project_mm(const Vec3& p_body, Vec3* dy_dp = nullptr) const;
  // Maps a measured reading to the undistorted reading that linear() predicts.
  // Identity except for a physical unit with k3 != 0.
  double undistort_mm(double y_mm) const;
  // d(undistorted)/d(measured) at y_mm, for propagating image noise.
  double undistort_slope(double y_mm) const;

 private:
  UnitModelKind kind_ = UnitModelKind::kDlt7;
  std::optional<PhysicalUnit> physical_;
  UnitFrame frame_{};  // cached unit_frame(*physical_): projection is on the pose solver's hot path
  std::optional<Lcoef4> lcoef4_;
  Dlt7 linear_;
};

}  // namespace ypsrig::solver
