#include "ypsrig/solver/motion_time.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>

namespace ypsrig::solver {

double trapezoid_time_s(double distance, double max_velocity, double max_acceleration) {
  assert(max_velocity > 0 && max_acceleration > 0);
  const double d = std::abs(distance);
  if (d == 0) return 0;
  // Triangle: the peak velocity sqrt(d·a) stays below the limit.
  if (d <= max_velocity * max_velocity / max_acceleration)
    return 2.0 * std::sqrt(d / max_acceleration);
  return d / max_velocity + max_velocity / max_acceleration;
}

double axis_move_time_s(const AxisMotion& axis, double distance) {
  const double d = std::abs(distance);
  double t = trapezoid_time_s(d, axis.max_velocity, axis.max_acceleration);
  const double scale =
      axis.ringing_reference > 0 ? std::min(1.0, d / axis.ringing_reference) : (d > 0 ? 1.0 : 0.0);
  const double amp = axis.ringing_amplitude * scale;
  if (amp > axis.in_position_window && axis.in_position_window > 0)
    t += axis.ringing_decay_s * std::log(amp / axis.in_position_window);
  return t + axis.settle_s;
}

double StageMotion::move_time_s(std::span<const double> from, std::span<const double> to) const {
  assert(from.size() == axes.size() && to.size() == axes.size());
  double t = 0;
  for (std::size_t i = 0; i < axes.size(); ++i)
    t = std::max(t, axis_move_time_s(axes[i], to[i] - from[i]));
  return t;
}

std::vector<double> StageMotion::travel_matrix(
    std::span<const double> start, const std::vector<std::vector<double>>& poses) const {
  const std::size_t n = poses.size() + 1;
  auto at = [&](std::size_t i) { return i == 0 ? start : std::span<const double>(poses[i - 1]); };
  std::vector<double> m(n * n, 0.0);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j) m[i * n + j] = m[j * n + i] = move_time_s(at(i), at(j));
  return m;
}

}  // namespace ypsrig::solver
