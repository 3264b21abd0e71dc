// The canonical run record: one per run, every report (JSON, JUnit XML, HTML,
// CSV) is derived from it and nothing else.
//
// Shape: OpenHTF's test record (dut_id, station_id, start/end times, outcome,
// outcome_details, metadata, phases with measurements, attachments,
// log_records), plus what an acceptance rig needs and OpenHTF leaves out:
// structured limits, marginal flags, retry counts, file hashes, and per-pose
// data (commanded/actual stage position, ground truth, solved pose, every
// unit's raw reading of every LED).
//
// Units: positions mm, angles rad, image coordinates px. Two clocks: *_millis
// are wall time, Unix epoch milliseconds (UTC); *_ns are station time, the
// rig clock's monotonic nanoseconds (on the simulated rig a simulated clock
// that runs much faster than the wall clock).
// A value that does not exist (not measured, not solved, unknown) is NaN and
// is written as JSON null.
//
// Plain value types; thread-compatible. Building a Record from the SQLite
// journal lives on the rig side (rig/report_loader.hpp).
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "ypsrig/reports/vocabulary.hpp"
#include "ypsrig/solver/pose_statistics.hpp"

namespace ypsrig::reports {

// kNaN, Outcome, LogLevel, Limits, Uncertainty, Decision, Observation and
// Pose: vocabulary.hpp.

// A unit of measure: UNECE Recommendation 20 common code and display suffix
// (OpenHTF's `units` object), e.g. {"millimetre", "MMT", "mm"}.
struct Unit {
  std::string name, code, suffix;
  bool operator==(const Unit&) const = default;
};
// The unit for a procedure's unit text ("mm", "deg", "rad", "px", "s", "%",
// "" ...); an unknown suffix keeps the suffix with an empty code.
Unit unit_for(const std::string& suffix);

struct Measurement {
  std::string name;
  double measured_value = kNaN;
  Unit units;
  Limits limits;
  std::string statistic;  // how the value reduces the poses: "max", "rms", ...
  std::string docstring;
  Outcome outcome = Outcome::kUnset;
  bool marginal = false;                     // passed within the marginal band of a bound
  int retry_count = 0;                       // attempt - 1 of the phase that measured it
  std::optional<Uncertainty> uncertainty{};  // nullopt: none (a count, an older record)
  Decision decision{};
};

// The depth bands of the per-depth error statistics and plots: 50 mm of the
// reference's z (the shipped acceptance splits its volume at 60 / 100 mm;
// finer bands stay populated with its 10-pose steps).
inline constexpr double kDepthBandMm = 50.0;

struct PoseSample {
  std::int64_t index = 0;
  int repeat = 0;
  StagePose commanded{}, actual{};  // foundation/axis.hpp
  Pose truth{}, solved{};
  std::string status;  // "ok" or why the solve failed
  std::int64_t t_ns = 0;
  std::vector<Observation> observations;
  // Expanded uncertainty (k = 2, 95 %) of the length of the position error
  // (mm) and of the rotation error angle (rad); NaN when not evaluated.
  double position_uncertainty_mm = kNaN;
  double rotation_uncertainty_rad = kNaN;

  bool solved_ok() const;
  // solved - truth position (mm); NaN when either is missing.
  std::array<double, 3> position_error_mm() const;
  double position_error_norm_mm() const;
  // Angle of truth^-1 * solved (rad); NaN when either is missing.
  double rotation_error_rad() const;
};

// One execution of one procedure step (a retry is a second Phase with
// attempt 2, as OpenHTF repeats phase records). A step of the procedure that
// never ran (the run ended before it) is a Phase with outcome kSkip,
// attempt 0 and no times.
// One flash of a track step (its attached `<step>-<attempt>.track.csv`):
// world frame, mm, degrees, ms; NaN where the filter had no estimate.
struct TrackSample {
  double t_s = 0;
  double x = 0, y = 0;            // tracked sensor origin
  double true_x = 0, true_y = 0;  // the stage's truth at the flash
  double position_error_mm = 0, attitude_error_deg = 0, latency_ms = 0;
};

struct Phase {
  std::string name;
  std::string kind;   // "measure", "home", "prompt", "group", ...
  std::string group;  // the procedure section or step group; JUnit testsuite
  int attempt = 1;
  Outcome outcome = Outcome::kUnset;
  std::string message;
  std::int64_t start_ns = 0, end_ns = 0;  // station time
  // Wall time (epoch ms). While the journal records only station time, the
  // loader estimates it as the run's start plus the station-clock offset and
  // sets wall_time_estimated.
  std::int64_t start_time_millis = 0, end_time_millis = 0;
  bool wall_time_estimated = false;
  bool never_ran() const { return attempt == 0; }
  std::int64_t duration_ns() const { return end_ns > start_ns ? end_ns - start_ns : 0; }
  std::vector<Measurement> measurements;
  std::vector<PoseSample> poses;
  // A track step's flashes, when its per-flash file is still there and
  // unchanged (read for the HTML report; not in the JSON record, which names
  // the file among the attachments).
  std::vector<TrackSample> track;
};

// ASTM E2919-style statistics of a phase's solved poses against their
// reference (solver/pose_statistics.hpp; depth bands of 50 mm); nullopt for
// a phase without solved poses. Derived: written into the JSON record, never
// read back.
std::optional<solver::PoseErrorStatistics> phase_statistics(const Phase& p);

// A file the run used or wrote, by reference (path and hashes; the bytes
// are not copied into the record).
struct Attachment {
  std::string name, path, mimetype;
  std::string sha256;  // of the file's bytes, hex
  std::int64_t size = -1;
  std::string sha1;  // OpenHTF's hash; "" when the file no longer has the recorded sha256
  std::string step;  // the phase it belongs to; "" = an input of the whole run
  int attempt = 0;
};

// OpenHTF's log record: the report's view of the run's events, holding only
// what the JSON carries (so from_json gives it back whole). Not the journal's
// LogRecord (a stored row keyed by step attempt, with the ISO wall time and
// the run clock): the loader derives these from those rows (logger
// "ypsrig.phase.<step>" or "ypsrig.run", epoch ms) and adds its own notes
// (logger "ypsrig.report"), which no step logged.
struct LogRecord {
  LogLevel level = LogLevel::kInfo;  // JSON: OpenHTF's numbers 10, 20, 30, 40
  std::string logger;
  std::string message;
  std::int64_t timestamp_millis = 0;
};

// An imaging unit of the sensor model the run used (paper-style coefficient
// tables).
struct UnitModelInfo {
  std::string name, model;                   // model: "physical", "dlt7", "lcoef4"
  std::map<std::string, double> parameters;  // the model's parameters, by name
  double rms_px = kNaN;                      // calibration residual RMS, if known
  int points_used = 0;                       // calibration points this unit saw
  bool operator==(const UnitModelInfo&) const = default;
};

// A sensor model the run measured with: the calibration in use at the start
// (a calibration file, or the rig's nominal sensor) and each calibrate step's
// result, which replaces it for the poses that follow.
struct SensorModelInfo {
  std::string source;  // "rig" (nominal sensor), "calibration" (a file), "calibrate" (a step)
  std::string step;    // the calibrate step, "" otherwise
  int attempt = 0;
  std::string path, sha256;  // the file it came from or was written to
  std::string created_utc;   // the calibration's date ("" for a nominal sensor)
  std::string model;         // "physical", "dlt7", "lcoef4"
  int points = 0;            // calibration points (0 for a nominal sensor)
  std::string design_verdict, design_message;
  bool joint_mount_base = false;  // X and Y were estimated with it
  std::vector<UnitModelInfo> units;
  bool operator==(const SensorModelInfo&) const = default;
};

// Mount X (T_flange_body) and base Y (T_world_base) in use from a step on:
// the rig file's, or estimated by a calibrate or register step.
struct PlacementInfo {
  std::string source;  // "rig", "calibrate", "register"
  std::string step;
  int attempt = 0;
  Pose mount{}, base{};
  double rms_mm = kNaN;  // the register fit's residual
};

struct Record {
  std::string dut_id, station_id;
  std::int64_t start_time_millis = 0, end_time_millis = 0;
  Outcome outcome = Outcome::kUnset;
  struct Detail {
    std::string code, description;
  };
  std::vector<Detail> outcome_details;
  // Identity and traceability: procedure, versions, operator, file paths and
  // their SHA-256, calibration date, run id, ...
  std::map<std::string, std::string> metadata;
  std::vector<Phase> phases;
  std::vector<Attachment> attachments;
  std::vector<LogRecord> log_records;
  // For the plots: LED positions (world mm) and the sensor model in use at
  // the end of the run (the coefficient tables).
  std::vector<std::array<double, 3>> leds_world_mm;
  std::vector<UnitModelInfo> sensor_units;
  // Every sensor model and X/Y the run measured with, in the order they took
  // effect (the first: the calibration in use at the start).
  std::vector<SensorModelInfo> sensor_models;
  std::vector<PlacementInfo> placements;

  bool marginal() const;  // any passing measurement flagged marginal
};

// Epoch milliseconds <-> ISO-8601 UTC ("2026-12-12T08:00:00.123Z"). Parsing
// returns nullopt for text that is not such a time.

// Shortest text that reads back to the same double ("nan", "inf", "-inf" for
// the non-finite).
std::string format_double(double v);

}  // namespace ypsrig::reports
