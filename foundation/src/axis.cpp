#include "ypsrig/foundation/axis.hpp"

namespace ypsrig {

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

}  // namespace ypsrig
