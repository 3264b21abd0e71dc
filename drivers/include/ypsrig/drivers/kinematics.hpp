// Stage kinematics T_base_flange(q), nominal or with small axis geometry
// errors — the one function that ground truth is computed with:
//   T_world_body = Y · T_base_flange(q) · X    (SENSOR_MODEL.md)
//
// Convention: the axes are stacked in kinematic order (axis.hpp): prismatic X,
// Y, Z move the carriage, then revolute yaw, pitch, roll rotate the flange.
// With no errors
//   T_base_flange(q) = Trans(x, y, z) · Rz(yaw) · Ry(pitch) · Rx(roll),
// so the rotation part equals the Euler Z-Y'-X'' matrix of geometry.hpp.
//
// Errors (AxisGeometry) model what a real stage has and its encoders do not
// see: a scale error of each axis, the direction of each prismatic axis or
// rotation axis tilted by small angles, and a rotation axis offset from the
// flange origin. The simulator builds the TRUE pose with them; the sequencer
// uses the nominal model (all zero) unless a calibrated one is known.
// Pure functions; thread-safe.
#pragma once

#include "ypsrig/drivers/axis.hpp"
#include "ypsrig/solver/geometry.hpp"

namespace ypsrig::drivers {

// Geometry error of one axis. All small; zero is the ideal axis.
struct AxisGeometry {
  double scale_error = 0;  // relative (1e-4 = 100 ppm): true travel = (1 + e) · q
  // Tilt of the axis direction (prismatic) or rotation axis (revolute) away
  // from its nominal direction, rad, as a small rotation vector about the two
  // axes perpendicular to it (e.g. for Z: about X then Y).
  double tilt_a_rad = 0;
  double tilt_b_rad = 0;
  // Revolute only: the rotation axis passes through this point (flange frame
  // before the rotation, mm) instead of the origin.
  solver::Vec3 pivot_offset_mm = solver::Vec3::Zero();
};

struct StageKinematics {
  AxisArray<AxisGeometry> axis;  // default: the ideal stage

  // Unit direction of an axis in its parent frame, after its tilt.
  solver::Vec3 direction(AxisKind a) const;
  // The pose of the flange in the base frame at axis positions q.
  solver::Rigid T_base_flange(const StagePose& q) const;
};

// The ideal stage: T_base_flange = Trans(x, y, z) · Rz(yaw) · Ry(pitch) · Rx(roll).
solver::Rigid nominal_T_base_flange(const StagePose& q);

}  // namespace ypsrig::drivers
