#include "ypsrig/foundation/axis.hpp"

#include <numbers>

namespace ypsrig {

namespace {
constexpr const char* kNames[kAxisKindCount] = {"x", "y", "z", "yaw", "pitch", "roll"};
constexpr const char* kFileKeys[kAxisKindCount] = {"x",       "y",         "z",
                                                   "yaw_deg", "pitch_deg", "roll_deg"};
}  // namespace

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

const char* file_key(AxisKind a) {
  return kFileKeys[index_of(a)];
}

std::optional<AxisKind> axis_from_file_key(std::string_view key) {
  for (AxisKind a : kAllAxes)
    if (key == kFileKeys[index_of(a)]) return a;
  return std::nullopt;
}

double file_to_code(AxisKind a) {
  // The same double as solver::deg2rad(1.0).
  return is_prismatic(a) ? 1.0 : std::numbers::pi / 180.0;
}

}  // namespace ypsrig
