#include "ypsrig/foundation/axis.hpp"

#include <numbers>

namespace ypsrig {

namespace {
constexpr const char* kNames[kAxisKindCount] = {"x", "y", "z", "yaw", "pitch", "roll"};
constexpr const char* kFileKeys[kAxisKindCount] = {"x",       "y",         "z",
                                                   "yaw_deg", "pitch_deg", "roll_deg"};

// The axis whose entry in `table` is `text`.
std::optional<AxisKind> axis_in(const char* const (&table)[kAxisKindCount], std::string_view text) {
  for (AxisKind a : kAllAxes)
    if (text == table[index_of(a)]) return a;
  return std::nullopt;
}
}  // namespace

const char* to_string(AxisKind a) {
  return kNames[index_of(a)];
}

std::optional<AxisKind> axis_from_string(std::string_view name) {
  return axis_in(kNames, name);
}

const char* unit_of(AxisKind a) {
  return is_prismatic(a) ? "mm" : "rad";
}

const char* file_key(AxisKind a) {
  return kFileKeys[index_of(a)];
}

std::optional<AxisKind> axis_from_file_key(std::string_view key) {
  return axis_in(kFileKeys, key);
}

double file_to_code(AxisKind a) {
  // The same double as solver::deg2rad(1.0).
  return is_prismatic(a) ? 1.0 : std::numbers::pi / 180.0;
}

}  // namespace ypsrig
