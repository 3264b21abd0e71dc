// Stage axes and a stage position — the one vocabulary the drivers, the
// procedure language, the engine, the journal and the reports share.
//
// Units: prismatic axes (x, y, z) in millimetres, revolute axes (yaw, pitch,
// roll) in RADIANS, as everywhere inside the code (files and reports use
// degrees; the loaders convert, with file_key() and file_to_code()).
// Kinematic order (SENSOR_MODEL.md "Stage, mount and world"): prismatic X, Y,
// Z, then revolute yaw (about Z), pitch (about Y'), roll (about X''), i.e.
//   T_base_flange(q) = Trans(x, y, z) · Rz(yaw) · Ry(pitch) · Rx(roll).
// Plain values and pure functions; thread-compatible.
#pragma once

#include <array>
#include <optional>
#include <string_view>

namespace ypsrig {

// In kinematic order; the enumerator value is the index into per-axis arrays
// (and the order of a pose's six numbers in the journal and the record).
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

// The key of an axis's value in the files (rig files, procedures, pose CSV
// columns), which give angles in degrees: "x", "y", "z" (mm), "yaw_deg",
// "pitch_deg", "roll_deg" (degrees).
const char* file_key(AxisKind a);
// The exact spelling of file_key(); nullopt for any other text ("yaw" too).
std::optional<AxisKind> axis_from_file_key(std::string_view key);
// A file value times this is the value in code: 1 (mm to mm) or pi / 180
// (degrees to rad).
double file_to_code(AxisKind a);

// A position of all six possible axes, commanded or actual: x, y, z (mm),
// yaw, pitch, roll (rad). An axis a stage does not have is 0 (its kinematics
// fix it there; a pose plan that does not mention it leaves it there). The
// six numbers in kAllAxes order are also the pose's stored form (journal
// columns, the record's arrays) and what the solver's motion model takes.
struct StagePose {
  std::array<double, kAxisKindCount> values{};

  double& operator[](AxisKind a) { return values[static_cast<std::size_t>(index_of(a))]; }
  double operator[](AxisKind a) const { return values[static_cast<std::size_t>(index_of(a))]; }
  bool operator==(const StagePose&) const = default;
};

}  // namespace ypsrig
