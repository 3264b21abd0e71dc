// The words the run's records share, defined once: outcomes, log levels, a
// unit's reading of an LED, stage axes and rigid poses. reports/ is the lowest
// module that needs them (rig/ depends on reports/; reports/ on neither rig/
// nor drivers/): the journal, the engine and the report writers all use
// these, so no converter sits between copies.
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

// Python logging's levels (OpenHTF's log records carry their numbers 0, 10,
// 20, 30, 40, 50).
enum class LogLevel { kNotSet, kDebug, kInfo, kWarning, kError, kCritical };
// "NOTSET", "DEBUG", "INFO", "WARNING", "ERROR", "CRITICAL".
const char* to_string(LogLevel l);
// The exact spelling of to_string(); nullopt for any other text.
std::optional<LogLevel> parse_log_level(std::string_view text);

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

// A 6-axis stage position: x, y, z (mm); yaw, pitch, roll (rad).
using Axes = std::array<double, 6>;
// A rigid pose: x, y, z (mm); qw, qx, qy, qz (Hamilton, w >= 0). T_world_body.
using Pose = std::array<double, 7>;

}  // namespace ypsrig::reports
