#include "ypsrig/solver/geometry.hpp"

#include <algorithm>
#include <cmath>

namespace ypsrig::solver {

Mat3 rotation_from_euler(const EulerZyx& e) {
  return (Eigen::AngleAxisd(e.yaw_rad, Vec3::UnitZ()) *
          Eigen::AngleAxisd(e.pitch_rad, Vec3::UnitY()) *
          Eigen::AngleAxisd(e.roll_rad, Vec3::UnitX()))
      .toRotationMatrix();
}

EulerZyx euler_from_rotation(const Mat3& R) {
  EulerZyx e;
  e.pitch_rad = std::asin(std::clamp(-R(2, 0), -1.0, 1.0));
  if (std::abs(R(2, 0)) < 1.0 - 1e-12) {
    e.yaw_rad = std::atan2(R(1, 0), R(0, 0));
    e.roll_rad = std::atan2(R(2, 1), R(2, 2));
  } else {
    // Gimbal lock: only yaw - roll (or yaw + roll) is defined; put it all in yaw.
    e.roll_rad = 0;
    e.yaw_rad = std::atan2(-R(0, 1), R(1, 1));
  }
  if (e.yaw_rad <= -kPi) e.yaw_rad += 2 * kPi;
  return e;
}

Quat canonical_quaternion(const Mat3& R) {
  Quat q(R);
  q.normalize();
  if (q.w() < 0) q.coeffs() *= -1;
  return q;
}

Mat3 cross_matrix(const Vec3& v) {
  Mat3 m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

Vec3 rotation_vector(const Mat3& R) {
  Eigen::AngleAxisd aa(R);
  return aa.axis() * aa.angle();
}

Mat3 rotation_from_vector(const Vec3& omega_rad) {
  const double angle = omega_rad.norm();
  if (angle < 1e-300) return Mat3::Identity();
  return Eigen::AngleAxisd(angle, omega_rad / angle).toRotationMatrix();
}

double rotation_angle_between(const Mat3& R_a, const Mat3& R_b) {
  const double c = ((R_a.transpose() * R_b).trace() - 1.0) / 2.0;
  return std::acos(std::clamp(c, -1.0, 1.0));
}

Rigid rigid_from_xyz_rpy(const Vec3& xyz_mm, const EulerZyx& rpy) {
  return {rotation_from_euler(rpy), xyz_mm};
}

}  // namespace ypsrig::solver
