// Measurement limits and their verdicts (procedures/README.md, "Limits").
//
// A limit is a range [min, max] (either end may be open) or an equality with
// a tolerance. A value that passes but lies within `marginal` of a bound is a
// marginal pass: it counts as PASS and is flagged, so drift shows up before
// units start failing. Values are in the measurement's unit; NaN (nothing
// could be measured) always fails.
//
// Pure value types and functions; thread-safe.
#pragma once

#include <optional>
#include <string>

#include "ypsrig/solver/uncertainty.hpp"

namespace ypsrig::rig::procedure {

// What an inconclusive decision (guarded rule, the value within the guard
// band of a limit) means: FAIL at once, or measure the step once more and
// FAIL if it is still inconclusive.
enum class OnInconclusive { kFail, kRetest };
const char* to_string(OnInconclusive o);

struct Limits {
  std::optional<double> min;     // value >= min passes
  std::optional<double> max;     // value <= max passes
  std::optional<double> equals;  // |value - equals| <= tolerance passes
  double tolerance = 0.0;        // for `equals`, >= 0
  double marginal = 0.0;         // band inside each bound, >= 0; 0 = never marginal
  // The decision rule (procedures/README.md, "Decision rules"): simple
  // acceptance, or guarded with a guard band of guard_band * U.
  solver::DecisionRule rule = solver::DecisionRule::kSimple;
  double guard_band = 1.0;  // multiple of U, >= 0 (guarded only)
  OnInconclusive inconclusive = OnInconclusive::kRetest;

  bool empty() const { return !min && !max && !equals; }
  // "[0, 3] mm", "<= 3", "== 4 ± 0" — for messages and reports.
  std::string describe() const;
};

struct Verdict {
  bool pass = false;
  bool marginal = false;  // only ever true when pass is true
};

// Precondition: limits were validated (min <= max, bands >= 0). Empty limits
// pass every finite value (a measurement recorded for information only).
Verdict evaluate(const Limits& limits, double value);

// The tolerance interval of the limits (equals ± tolerance, or [min, max]).
solver::Tolerance tolerance_of(const Limits& limits);

}  // namespace ypsrig::rig::procedure
