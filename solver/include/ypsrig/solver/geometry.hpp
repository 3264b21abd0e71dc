// Rigid transforms, quaternions and Euler angles per SENSOR_MODEL.md.
//
// A transform is named by its two frames: T_world_body maps body coordinates
// to world coordinates, p_W = R_WB · p_B + t_WB. Millimetres and radians.
// Quaternions are Hamilton, (w, x, y, z), active, with w >= 0 on output.
// Euler angles (reports only): R = Rz(yaw) · Ry(pitch) · Rx(roll), intrinsic
// Z-Y'-X'', yaw in (-pi, pi].
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace ypsrig::solver {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Quat = Eigen::Quaterniond;

// A rigid transform between two named frames (the name lives in the variable).
struct Rigid {
  Mat3 R = Mat3::Identity();
  Vec3 t = Vec3::Zero();  // mm

  Vec3 apply(const Vec3& p) const { return R * p + t; }
  Rigid inverse() const { return {R.transpose(), -R.transpose() * t}; }
  Rigid operator*(const Rigid& o) const { return {R * o.R, R * o.t + t}; }
  static Rigid identity() { return {}; }
};

struct EulerZyx {
  double yaw_rad = 0;    // about Z, (-pi, pi]
  double pitch_rad = 0;  // about Y', [-pi/2, pi/2]
  double roll_rad = 0;   // about X''
};

Mat3 rotation_from_euler(const EulerZyx& e);
EulerZyx euler_from_rotation(const Mat3& R);
// Unit quaternion with w >= 0.
Quat canonical_quaternion(const Mat3& R);
// Rotation vector (axis * angle, rad) of R.
Vec3 rotation_vector(const Mat3& R);
Mat3 rotation_from_vector(const Vec3& omega_rad);
// The cross-product matrix: cross_matrix(v) * w = v x w.
Mat3 cross_matrix(const Vec3& v);
// Angle of R_a^T R_b, rad, in [0, pi].
double rotation_angle_between(const Mat3& R_a, const Mat3& R_b);
Rigid rigid_from_xyz_rpy(const Vec3& xyz_mm, const EulerZyx& rpy);

constexpr double kPi = 3.14159265358979323846;
constexpr double deg2rad(double deg) {
  return deg * kPi / 180.0;
}
constexpr double rad2deg(double rad) {
  return rad * 180.0 / kPi;
}

}  // namespace ypsrig::solver
