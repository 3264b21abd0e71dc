#include "ypsrig/rig/procedure/limits.hpp"

#include <fmt/format.h>
#include <cmath>

namespace ypsrig::rig::procedure {

std::string log_text(const Limits& l) {
  std::string s;
  if (l.equals) {
    s = fmt::format("== {:g}", *l.equals);
    if (l.tolerance > 0) s += fmt::format(" ± {:g}", l.tolerance);
  } else if (l.min && l.max) {
    s = fmt::format("[{:g}, {:g}]", *l.min, *l.max);
  } else if (l.min) {
    s = fmt::format(">= {:g}", *l.min);
  } else if (l.max) {
    s = fmt::format("<= {:g}", *l.max);
  } else {
    s = "no limit";
  }
  if (l.marginal > 0) s += fmt::format(" (marginal band {:g})", l.marginal);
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
