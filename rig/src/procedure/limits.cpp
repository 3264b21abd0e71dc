#include "ypsrig/rig/procedure/limits.hpp"

#include <fmt/format.h>
#include <cmath>

namespace ypsrig::rig::procedure {

std::string Limits::describe() const {
  std::string s;
  if (equals) {
    s = fmt::format("== {:g}", *equals);
    if (tolerance > 0) s += fmt::format(" ± {:g}", tolerance);
  } else if (min && max) {
    s = fmt::format("[{:g}, {:g}]", *min, *max);
  } else if (min) {
    s = fmt::format(">= {:g}", *min);
  } else if (max) {
    s = fmt::format("<= {:g}", *max);
  } else {
    s = "no limit";
  }
  if (marginal > 0) s += fmt::format(" (marginal band {:g})", marginal);
  return s;
}

const char* to_string(OnInconclusive o) {
  return o == OnInconclusive::kRetest ? "retest" : "fail";
}

solver::Tolerance tolerance_of(const Limits& l) {
  if (l.equals) return {*l.equals - l.tolerance, *l.equals + l.tolerance};
  return {l.min, l.max};
}

Verdict evaluate(const Limits& l, double v) {
  if (std::isnan(v)) return {false, false};
  Verdict out{true, false};
  if (l.equals) {
    const double d = std::abs(v - *l.equals);
    out.pass = d <= l.tolerance;
    out.marginal = out.pass && l.marginal > 0 && d > l.tolerance - l.marginal;
    return out;
  }
  if (l.min) {
    if (v < *l.min) return {false, false};
    if (l.marginal > 0 && v < *l.min + l.marginal) out.marginal = true;
  }
  if (l.max) {
    if (v > *l.max) return {false, false};
    if (l.marginal > 0 && v > *l.max - l.marginal) out.marginal = true;
  }
  if (!std::isfinite(v) && l.empty()) out.pass = false;
  return out;
}

}  // namespace ypsrig::rig::procedure
