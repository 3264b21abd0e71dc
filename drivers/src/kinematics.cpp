#include "ypsrig/drivers/kinematics.hpp"

namespace ypsrig::drivers {

using solver::Mat3;
using solver::Rigid;
using solver::Vec3;

namespace {

// Nominal direction of each axis and the two perpendicular axes its tilts are about.
struct AxisFrame {
  Vec3 dir, perp_a, perp_b;
};
AxisFrame axis_frame(AxisKind a) {
  switch (a) {
    case AxisKind::kX:
    case AxisKind::kRoll:
      return {Vec3::UnitX(), Vec3::UnitY(), Vec3::UnitZ()};
    case AxisKind::kY:
    case AxisKind::kPitch:
      return {Vec3::UnitY(), Vec3::UnitZ(), Vec3::UnitX()};
    case AxisKind::kZ:
    case AxisKind::kYaw:
      return {Vec3::UnitZ(), Vec3::UnitX(), Vec3::UnitY()};
  }
  return {Vec3::UnitX(), Vec3::UnitY(), Vec3::UnitZ()};
}

Mat3 rot(const Vec3& axis, double angle_rad) {
  return Eigen::AngleAxisd(angle_rad, axis).toRotationMatrix();
}

}  // namespace

Vec3 StageKinematics::direction(AxisKind a) const {
  const AxisFrame f = axis_frame(a);
  const AxisGeometry& g = axis[a];
  const Vec3 tilt = g.tilt_a_rad * f.perp_a + g.tilt_b_rad * f.perp_b;
  return solver::rotation_from_vector(tilt) * f.dir;
}

Rigid StageKinematics::T_base_flange(const StagePose& q) const {
  Rigid T;
  for (AxisKind a : {AxisKind::kX, AxisKind::kY, AxisKind::kZ})
    T.t += direction(a) * ((1.0 + axis[a].scale_error) * q[a]);
  // Revolute joints in order, each about its (tilted) axis through its pivot:
  // Trans(p) · Rot · Trans(-p) in the frame left by the previous joint.
  for (AxisKind a : {AxisKind::kYaw, AxisKind::kPitch, AxisKind::kRoll}) {
    const AxisGeometry& g = axis[a];
    const double angle = (1.0 + g.scale_error) * q[a];
    const Mat3 R = rot(direction(a), angle);
    const Rigid joint{R, g.pivot_offset_mm - R * g.pivot_offset_mm};
    T = T * joint;
  }
  return T;
}

Rigid nominal_T_base_flange(const StagePose& q) {
  return StageKinematics{}.T_base_flange(q);
}

}  // namespace ypsrig::drivers
