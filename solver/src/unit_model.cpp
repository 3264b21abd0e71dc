#include "ypsrig/solver/unit_model.hpp"

#include <cmath>

namespace ypsrig::solver {

std::array<double, kPhysicalParamCount> to_array(const PhysicalUnit& u) {
  std::array<double, kPhysicalParamCount> a{};
  a[kTheta] = u.theta_rad;
  a[kC] = u.c_mm;
  a[kF] = u.f_mm;
  a[kH] = u.h_mm;
  a[kY0] = u.y0_mm;
  a[kAlpha] = u.alpha_rad;
  a[kBeta] = u.beta_rad;
  a[kK3] = u.k3_per_mm2;
  return a;
}

PhysicalUnit physical_from_array(const std::array<double, kPhysicalParamCount>& a) {
  return {a[kTheta], a[kC], a[kF], a[kH], a[kY0], a[kAlpha], a[kBeta], a[kK3]};
}

UnitFrame unit_frame(const PhysicalUnit& u) {
  const Vec3 a(std::cos(u.theta_rad), std::sin(u.theta_rad), 0);
  const Vec3 ey0 = -a, ez0 = Vec3::UnitZ();
  const Vec3 ex0 = ey0.cross(ez0);
  const Mat3 M =
      (Eigen::AngleAxisd(u.beta_rad, ey0) * Eigen::AngleAxisd(u.alpha_rad, ex0)).toRotationMatrix();
  return {M * ex0, M * ey0, M * ez0, u.c_mm * a + u.h_mm * ez0};
}

Dlt7 dlt7_from_physical(const PhysicalUnit& u) {
  // y = y0 - f (e_y.P - e_y.C) / (e_z.P - e_z.C); divide through by -e_z.C so
  // the denominator's constant is 1.
  const UnitFrame fr = unit_frame(u);
  const double s = -fr.e_z.dot(fr.C);
  const Vec3 num = (u.y0_mm * fr.e_z - u.f_mm * fr.e_y) / s;
  const double num0 = (u.f_mm * fr.e_y.dot(fr.C) - u.y0_mm * fr.e_z.dot(fr.C)) / s;
  const Vec3 den = fr.e_z / s;
  return {{num.x(), num.y(), num.z(), num0, den.x(), den.y(), den.z()}};
}

Dlt7 dlt7_from_lcoef4(const Lcoef4& m) {
  // L1 X + L2 Y + L3 Z + L4 = (1 - Z/f) y  =>  y = (...) / (-Z/f + 1).
  return {{m.L[0], m.L[1], m.L[2], m.L[3], 0.0, 0.0, -1.0 / m.f_mm}};
}

Lcoef4 lcoef4_from_physical(const PhysicalUnit& u) {
  const Vec3 ey = -Vec3(std::cos(u.theta_rad), std::sin(u.theta_rad), 0);
  return {{ey.x(), ey.y(), -u.y0_mm / u.f_mm, u.c_mm + u.y0_mm}, u.f_mm};
}

const char* to_string(UnitModelKind kind) {
  switch (kind) {
    case UnitModelKind::kLcoef4:
      return "lcoef4";
    case UnitModelKind::kDlt7:
      return "dlt7";
    case UnitModelKind::kPhysical:
      return "physical";
  }
  return "?";
}

UnitModel UnitModel::from_physical(const PhysicalUnit& u) {
  UnitModel m;
  m.kind_ = UnitModelKind::kPhysical;
  m.physical_ = u;
  m.frame_ = unit_frame(u);
  m.linear_ = dlt7_from_physical(u);
  return m;
}

UnitModel UnitModel::from_dlt7(const Dlt7& d) {
  UnitModel m;
  m.kind_ = UnitModelKind::kDlt7;
  m.linear_ = d;
  return m;
}

UnitModel UnitModel::from_lcoef4(const Lcoef4& l) {
  UnitModel m;
  m.kind_ = UnitModelKind::kLcoef4;
  m.lcoef4_ = l;
  m.linear_ = dlt7_from_lcoef4(l);
  return m;
}

std::optional<double> UnitModel::project_mm(const Vec3& p, Vec3* dy_dp) const {
  if (physical_) {
    const PhysicalUnit& pu = *physical_;
    const UnitFrame& fr = frame_;
    const Vec3 d = p - fr.C;
    const double den = fr.e_z.dot(d);
    if (!(den > 0)) return std::nullopt;
    const double num = fr.e_y.dot(d);
    const double u = -pu.f_mm * num / den;
    const double y = pu.y0_mm + u + pu.k3_per_mm2 * u * u * u;
    if (dy_dp) {
      const Vec3 du_dp = -pu.f_mm * (fr.e_y * den - fr.e_z * num) / (den * den);
      *dy_dp = (1.0 + 3.0 * pu.k3_per_mm2 * u * u) * du_dp;
    }
    return y;
  }
  const auto& L = linear_.L;
  const double num = L[0] * p.x() + L[1] * p.y() + L[2] * p.z() + L[3];
  const double den = L[4] * p.x() + L[5] * p.y() + L[6] * p.z() + 1.0;
  if (!(den < 0)) return std::nullopt;
  if (dy_dp) {
    const Vec3 dn(L[0], L[1], L[2]), dd(L[4], L[5], L[6]);
    *dy_dp = (dn * den - dd * num) / (den * den);
  }
  return num / den;
}

double UnitModel::undistort_mm(double y_mm) const {
  if (!physical_ || physical_->k3_per_mm2 == 0.0) return y_mm;
  // Solve u + k3 u^3 = y - y0 by Newton from u = y - y0; k3 u^2 << 1 on a real lens.
  const double k3 = physical_->k3_per_mm2, r = y_mm - physical_->y0_mm;
  double u = r;
  for (int it = 0; it < 8; ++it) {
    const double g = u + k3 * u * u * u - r;
    const double step = g / (1.0 + 3.0 * k3 * u * u);
    u -= step;
    if (std::abs(step) < 1e-15) break;
  }
  return physical_->y0_mm + u;
}

double UnitModel::undistort_slope(double y_mm) const {
  if (!physical_ || physical_->k3_per_mm2 == 0.0) return 1.0;
  const double u = undistort_mm(y_mm) - physical_->y0_mm;
  return 1.0 / (1.0 + 3.0 * physical_->k3_per_mm2 * u * u);
}

}  // namespace ypsrig::solver
