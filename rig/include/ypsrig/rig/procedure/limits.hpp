// Measurement limits, the decision rule and their verdicts
// (procedures/README.md, "Limits" and "Decision rules").
//
// The limits themselves are the record's (reports::Limits, vocabulary.hpp):
// a range [min, max] (either end may be open) or an equality with a
// tolerance. A value that passes but lies within `marginal` of a bound is a
// marginal pass: it counts as PASS and is flagged, so drift shows up before
// units start failing. Values are in the measurement's unit; NaN (nothing
// could be measured) always fails.
//
// Pure value types and functions; thread-safe.
#pragma once

#include <optional>
#include <string>

#include "ypsrig/reports/vocabulary.hpp"
#include "ypsrig/solver/uncertainty.hpp"

namespace ypsrig::rig::procedure {

// What an inconclusive decision (guarded rule, the value within the guard
// band of a limit) means: FAIL at once, or measure the step once more and
// FAIL if it is still inconclusive.
enum class OnInconclusive { kFail, kRetest };
const char* to_string(OnInconclusive o);

using reports::Limits;

// How a measured value is judged against its limits: simple acceptance, or
// guarded with a guard band of guard_band * U.
struct DecisionPolicy {
  solver::DecisionRule rule = solver::DecisionRule::kSimple;
  double guard_band = 1.0;  // multiple of U, >= 0 (guarded only)
  OnInconclusive inconclusive = OnInconclusive::kRetest;
};

// The run log's and the console's wording (journal log records keep it):
// "[0, 3]", "<= 3 (marginal band 1.5)", "== 4 ± 0.1", "no limit". The
// record's wording is Limits::describe().
std::string log_text(const Limits& limits);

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
