// Stage axes, axis positions and soft limits — the vocabulary shared by every
// Stage implementation, the kinematics and the rig file.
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
#include <string_view>
#include <vector>

namespace ypsrig::drivers {

// In kinematic order; the enumerator value is the index into AxisArray.
enum class AxisKind : int { kX = 0, kY, kZ, kYaw, kPitch, kRoll };
inline constexpr int kAxisKindCount = 6;
inline constexpr std::array<AxisKind, kAxisKindCount> kAllAxes = {
    AxisKind::kX, AxisKind::kY, AxisKind::kZ, AxisKind::kYaw, AxisKind::kPitch, AxisKind::kRoll};

constexpr bool is_prismatic(AxisKind a) {
  return static_cast<int>(a) < 3;
}
constexpr int index_of(AxisKind a) {
  return static_cast<int>(a);
}
// "x", "y", "z", "yaw", "pitch", "roll" (the names used in rig files).
const char* to_string(AxisKind a);
std::optional<AxisKind> axis_from_string(std::string_view name);
// "mm" or "rad": the unit of an axis value in code.
const char* unit_of(AxisKind a);

// One value per possible axis, indexed by AxisKind (mm or rad per axis).
template <typename T>
struct AxisArray {
  std::array<T, kAxisKindCount> v{};
  T& operator[](AxisKind a) { return v[index_of(a)]; }
  const T& operator[](AxisKind a) const { return v[index_of(a)]; }
};

// Positions of all six possible axes; an axis a stage does not have is fixed
// at 0 by its kinematics.
struct StagePose {
  double x_mm = 0, y_mm = 0, z_mm = 0;
  double yaw_rad = 0, pitch_rad = 0, roll_rad = 0;

  double get(AxisKind a) const;
  void set(AxisKind a, double value);  // mm or rad per axis
  bool operator==(const StagePose&) const = default;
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
