// Internal to the solver: what counts as a reading of an LED by one unit.
#pragma once

#include <cmath>
#include <optional>

namespace ypsrig::solver::detail {

// A unit saw the LED: a value, and a finite one (NaN marks "not seen" too).
inline bool seen(const std::optional<double>& u) {
  return u && std::isfinite(*u);
}

}  // namespace ypsrig::solver::detail
