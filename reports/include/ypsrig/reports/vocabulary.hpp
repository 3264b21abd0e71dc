// The words the run's records share, defined once: outcomes, log levels,
// measurement limits, uncertainty and decision, a unit's reading of an LED
// and rigid poses (stage axes and positions are foundation's: AxisKind,
// StagePose). reports/ is the
// lowest module that needs them (rig/ depends on reports/; reports/ on
// neither rig/ nor drivers/): the procedure, the journal, the engine and the
// report writers all use these, so no converter sits between copies.
//
// Text spellings are the record's and the journal's ("PASS", "WARNING", ...)
// and never change (goldens, journal files). Plain value types and pure
// functions; thread-safe.
#pragma once

#include <array>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "ypsrig/foundation/axis.hpp"

namespace ypsrig::reports {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The union of OpenHTF's test, phase and measurement outcomes. The engine
// and the journal use kPass, kFail, kError, kAborted and kRunning (a run or
// step still open); kTimeout (a step ran past its timeout, OpenHTF's test
// outcome TIMEOUT), kSkip (a step that never ran) and kUnset come from the
// record.
enum class Outcome { kPass, kFail, kError, kAborted, kTimeout, kRunning, kSkip, kUnset };
// "PASS", "FAIL", "ERROR", "ABORTED", "TIMEOUT", "RUNNING", "SKIP", "UNSET".
const char* to_string(Outcome o);
// The exact spelling of to_string(); nullopt for any other text.
std::optional<Outcome> parse_outcome(std::string_view text);

// Python logging's levels, valued as its numbers (OpenHTF's log records
// carry them).
enum class LogLevel {
  kNotSet = 0,
  kDebug = 10,
  kInfo = 20,
  kWarning = 30,
  kError = 40,
  kCritical = 50
};
// "NOTSET", "DEBUG", "INFO", "WARNING", "ERROR", "CRITICAL".
const char* to_string(LogLevel l);
// The exact spelling of to_string(); nullopt for any other text.
std::optional<LogLevel> parse_log_level(std::string_view text);

// A measurement's limits (procedures/README.md, "Limits"): a range [min,
// max] (either end may be open) or an equality with a tolerance, and a
// marginal band inside each bound (a pass within it is flagged marginal).
// In the measurement's unit. The procedure holds them with its decision rule
// (rig/procedure/limits.hpp: evaluate()), the journal stores them, the
// record carries them.
struct Limits {
  std::optional<double> min;     // value >= min passes
  std::optional<double> max;     // value <= max passes
  std::optional<double> equals;  // |value - equals| <= tolerance passes
  double tolerance = 0.0;        // for `equals`, >= 0
  double marginal = 0.0;         // band inside each bound, >= 0; 0 = never marginal

  bool empty() const { return !min && !max && !equals; }
  // The validator strings OpenHTF's InRange writes: "0 <= x <= 3",
  // "0 <= Marginal:0.5 <= x <= Marginal:2.5 <= 3" (a marginal band inside
  // each bound), "x == 4" (equals, no tolerance), "3.9 <= x <= 4.1" (equals
  // with a tolerance). In record.cpp, with the record's number format.
  std::vector<std::string> validators() const;
  // The record's wording: "[0, 3]", "<= 3", "== 4 ± 0.1", "none" (record.cpp).
  std::string describe() const;
  bool operator==(const Limits&) const = default;
};

// Measurement uncertainty of a value (README "Uncertainty and decision
// rules"): standard u, expanded U = k u (95 %), and the budget whose lines
// combine in quadrature to u. Same unit as the value.
struct BudgetLine {
  std::string source{};  // "image_noise", "stage", "registration", "led_survey", ...
  double standard = kNaN;
  bool operator==(const BudgetLine&) const = default;
};
struct Uncertainty {
  double standard = kNaN, expanded = kNaN, coverage_factor = 2;
  std::vector<BudgetLine> budget{};
  bool operator==(const Uncertainty&) const = default;
};
// How the value was judged against its limits (the engine decides with
// solver::decide(); the journal stores this, outcome in column `decision`).
struct Decision {
  std::string rule = "simple";  // "simple" (ILAC-G8) | "guarded" (ISO 14253-1)
  double guard_band = 0;        // w = guard_band * U; 0 for simple
  std::optional<double> acceptance_min{}, acceptance_max{};
  double pfa = 0;         // specific probability of false accept (JCGM 106)
  std::string outcome{};  // "accept" | "reject" | "inconclusive" ("" = not recorded)
  bool operator==(const Decision&) const = default;
  // "[a, b]", "<= b", ">= a" or "-" (no acceptance limit); vocabulary.cpp.
  std::string describe_acceptance() const;
};

// One unit's reading of one LED at one pose.
struct Observation {
  int led = 0;         // index in the rig's LED bank
  int unit = 0;        // 0-based imaging unit
  double u_px = kNaN;  // NaN (journal: NULL) when not seen
  std::string status;  // the peak finder's verdict: "ok", "too_dim", "saturated", ...
  // observed - predicted from the solved pose (px); NaN if unknown. Derived
  // by the record loader, not stored in the journal.
  double residual_px = kNaN;
};

// A rigid pose: x, y, z (mm); qw, qx, qy, qz (Hamilton, w >= 0). T_world_body.
using Pose = std::array<double, 7>;

}  // namespace ypsrig::reports
