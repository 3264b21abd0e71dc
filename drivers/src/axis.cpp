#include "ypsrig/drivers/axis.hpp"

#include <cmath>
#include <cstdio>

#include "ypsrig/solver/geometry.hpp"

namespace ypsrig::drivers {

namespace {
constexpr const char* kNames[kAxisKindCount] = {"x", "y", "z", "yaw", "pitch", "roll"};
}

const char* to_string(AxisKind a) {
  return kNames[index_of(a)];
}

std::optional<AxisKind> axis_from_string(std::string_view name) {
  for (AxisKind a : kAllAxes)
    if (name == kNames[index_of(a)]) return a;
  return std::nullopt;
}

const char* unit_of(AxisKind a) {
  return is_prismatic(a) ? "mm" : "rad";
}

double StagePose::get(AxisKind a) const {
  switch (a) {
    case AxisKind::kX:
      return x_mm;
    case AxisKind::kY:
      return y_mm;
    case AxisKind::kZ:
      return z_mm;
    case AxisKind::kYaw:
      return yaw_rad;
    case AxisKind::kPitch:
      return pitch_rad;
    case AxisKind::kRoll:
      return roll_rad;
  }
  return 0;
}

void StagePose::set(AxisKind a, double value) {
  switch (a) {
    case AxisKind::kX:
      x_mm = value;
      break;
    case AxisKind::kY:
      y_mm = value;
      break;
    case AxisKind::kZ:
      z_mm = value;
      break;
    case AxisKind::kYaw:
      yaw_rad = value;
      break;
    case AxisKind::kPitch:
      pitch_rad = value;
      break;
    case AxisKind::kRoll:
      roll_rad = value;
      break;
  }
}

std::string describe(const StagePose& q, const std::vector<AxisKind>& axes) {
  std::string out;
  char buf[96];
  for (AxisKind a : axes) {
    if (!out.empty()) out += ", ";
    if (is_prismatic(a))
      std::snprintf(buf, sizeof buf, "%s=%.4f mm", to_string(a), q.get(a));
    else
      std::snprintf(buf, sizeof buf, "%s=%.6f rad (%.4f deg)", to_string(a), q.get(a),
                    solver::rad2deg(q.get(a)));
    out += buf;
  }
  return out;
}

std::optional<AxisKind> SoftLimits::first_violation(const StagePose& target,
                                                    const std::vector<AxisKind>& axes) const {
  for (AxisKind a : axes) {
    const auto& r = range[a];
    const double v = target.get(a);
    if (!std::isfinite(v)) return a;
    if (r && !r->contains(v)) return a;
  }
  return std::nullopt;
}

}  // namespace ypsrig::drivers
