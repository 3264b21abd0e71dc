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

namespace ypsrig::rig::procedure {

struct Limits {
  std::optional<double> min;     // value >= min passes
  std::optional<double> max;     // value <= max passes
  std::optional<double> equals;  // |value - equals| <= tolerance passes
  double tolerance = 0.0;        // for `equals`, >= 0
  double marginal = 0.0;         // band inside each bound, >= 0; 0 = never marginal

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

}  // namespace ypsrig::rig::procedure
