// Stage axes, axis positions and soft limits — the vocabulary shared by every
// Stage implementation, the kinematics and the rig file (the axes and the
// position itself: foundation/axis.hpp).
//
// Units: prismatic axes (x, y, z) in millimetres, revolute axes (yaw, pitch,
// roll) in RADIANS, as everywhere inside the code (files and reports use
// degrees; the rig loader converts). Field names carry the unit.
// Kinematic order (SENSOR_MODEL.md "Stage, mount and world"): prismatic X, Y,
// Z, then revolute yaw (about Z), pitch (about Y'), roll (about X''), i.e.
//   T_base_flange(q) = Trans(x, y, z) · Rz(yaw) · Ry(pitch) · Rx(roll).
// All types are plain values; thread-compatible.
#pragma once

#include <array>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "ypsrig/foundation/axis.hpp"

namespace ypsrig::drivers {

// The axes and the stage position are foundation's (foundation/axis.hpp),
// shared with the procedure language, the journal and the reports.
using ypsrig::axis_from_string;
using ypsrig::AxisKind;
using ypsrig::index_of;
using ypsrig::is_prismatic;
using ypsrig::kAllAxes;
using ypsrig::kAxisKindCount;
using ypsrig::StagePose;
using ypsrig::to_string;
using ypsrig::unit_of;

// One value per possible axis, indexed by AxisKind (mm or rad per axis).
template <typename T>
struct AxisArray {
  std::array<T, kAxisKindCount> v{};
  T& operator[](AxisKind a) { return v[index_of(a)]; }
  const T& operator[](AxisKind a) const { return v[index_of(a)]; }
};

// Readable form for messages: "x=12.000 mm, yaw=0.5000 rad (28.648 deg)" over the given axes.
std::string describe(const StagePose& q, const std::vector<AxisKind>& axes);

// Closed interval [min, max] in the axis' unit (mm or rad).
struct AxisRange {
  double min = 0;
  double max = 0;
  bool contains(double v) const { return v >= min && v <= max; }
};

// Soft limits: checked by every Stage before any command reaches the drive.
// An axis without a range is not limited by software (the rig file requires
// one for every configured axis, so in practice all are limited).
struct SoftLimits {
  AxisArray<std::optional<AxisRange>> range;

  // The first axis of `axes` whose target lies outside its range, if any.
  std::optional<AxisKind> first_violation(const StagePose& target,
                                          const std::vector<AxisKind>& axes) const;
};

// Degrees per radian: revolute axes are in degrees in rig files, drive
// registers and reports.
inline constexpr double kDegPerRad = 180.0 / std::numbers::pi;

}  // namespace ypsrig::drivers
