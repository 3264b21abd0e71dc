#include "ypsrig/drivers/axis.hpp"

#include <cmath>
#include <cstdio>

#include "ypsrig/solver/geometry.hpp"

namespace ypsrig::drivers {

std::string describe(const StagePose& q, const std::vector<AxisKind>& axes) {
  std::string out;
  char buf[96];
  for (AxisKind a : axes) {
    if (!out.empty()) out += ", ";
    if (is_prismatic(a))
      std::snprintf(buf, sizeof buf, "%s=%.4f mm", to_string(a), q[a]);
    else
      std::snprintf(buf, sizeof buf, "%s=%.6f rad (%.4f deg)", to_string(a), q[a],
                    solver::rad2deg(q[a]));
    out += buf;
  }
  return out;
}

std::optional<AxisKind> SoftLimits::first_violation(const StagePose& target,
                                                    const std::vector<AxisKind>& axes) const {
  for (AxisKind a : axes) {
    const auto& r = range[a];
    const double v = target[a];
    if (!std::isfinite(v)) return a;
    if (r && !r->contains(v)) return a;
  }
  return std::nullopt;
}

}  // namespace ypsrig::drivers
