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
// Units: positions mm, angles rad, image coordinates px, times: *_millis are
// Unix epoch milliseconds (UTC), *_ns the run clock's monotonic nanoseconds.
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

namespace ypsrig::reports {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The union of OpenHTF's test, phase and measurement outcomes.
enum class Outcome { kPass, kFail, kError, kAborted, kRunning, kSkip, kUnset };
const char* to_string(Outcome o);
// Throws std::invalid_argument naming the text and what was expected.
Outcome outcome_from_string(const std::string& s);

// A unit of measure: UNECE Recommendation 20 common code and display suffix
// (OpenHTF's `units` object), e.g. {"millimetre", "MMT", "mm"}.
struct Unit {
  std::string name, code, suffix;
  bool operator==(const Unit&) const = default;
};
// The unit for a procedure's unit text ("mm", "deg", "rad", "px", "s", "%",
// "" ...); an unknown suffix keeps the suffix with an empty code.
Unit unit_for(const std::string& suffix);

// Structured limits (the procedure's), in the measurement's unit.
struct Limits {
  std::optional<double> min, max, equals;
  double tolerance = 0;  // for equals
  double marginal = 0;   // band inside each bound flagged as marginal
  bool empty() const { return !min && !max && !equals; }
  // OpenHTF-style validator strings, e.g. "0 <= x <= 3", "x == 4 +/- 0.1".
  std::vector<std::string> validators() const;
  // "[0, 3]", "<= 3", "== 4 ± 0.1", "none".
  std::string describe() const;
  bool operator==(const Limits&) const = default;
};

struct Measurement {
  std::string name;
  double measured_value = kNaN;
  Unit units;
  Limits limits;
  std::string statistic;  // how the value reduces the poses: "max", "rms", ...
  std::string docstring;
  Outcome outcome = Outcome::kUnset;
  bool marginal = false;  // passed within the marginal band of a bound
  int retry_count = 0;    // attempt - 1 of the phase that measured it
};

// One unit's reading of one LED at one pose.
struct Observation {
  int led = 0, unit = 0;
  double u_px = kNaN;         // NaN: not seen
  double residual_px = kNaN;  // observed - predicted from the solved pose, NaN if unknown
  std::string status;         // peak finder's verdict
};

// x, y, z (mm); yaw, pitch, roll (rad).
using Axes = std::array<double, 6>;
// x, y, z (mm); qw, qx, qy, qz (Hamilton, w >= 0). T_world_body.
using Pose = std::array<double, 7>;

struct PoseSample {
  std::int64_t index = 0;
  int repeat = 0;
  Axes commanded{}, actual{};
  Pose truth{}, solved{};
  std::string status;  // "ok" or why the solve failed
  std::int64_t t_ns = 0;
  std::vector<Observation> observations;

  bool solved_ok() const;
  // solved - truth position (mm); NaN when either is missing.
  std::array<double, 3> position_error_mm() const;
  double position_error_norm_mm() const;
  // Angle of truth^-1 * solved (rad); NaN when either is missing.
  double rotation_error_rad() const;
};

// One execution of one procedure step (a retry is a second Phase with
// attempt 2, as OpenHTF repeats phase records).
struct Phase {
  std::string name;
  std::string kind;   // "measure", "home", "prompt", ...
  std::string group;  // the procedure section or step group; JUnit testsuite
  int attempt = 1;
  Outcome outcome = Outcome::kUnset;
  std::string message;
  std::int64_t start_ns = 0, end_ns = 0;  // station time: the run's clock (simulated on a sim rig)
  // Wall time, Unix epoch ms (0 = unknown: journals before version 4).
  std::int64_t start_time_millis = 0, end_time_millis = 0;
  std::vector<Measurement> measurements;
  std::vector<PoseSample> poses;
};

struct Attachment {
  std::string name, path, mimetype;
  std::string sha256;  // of the file's bytes, hex
  std::int64_t size = -1;
};

struct LogRecord {
  std::string level;  // "DEBUG", "INFO", "WARNING", "ERROR"; JSON: OpenHTF's 10, 20, 30, 40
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
std::string iso_utc(std::int64_t millis);
std::optional<std::int64_t> parse_iso_utc(const std::string& s);

// Shortest text that reads back to the same double ("nan", "inf", "-inf" for
// the non-finite).
std::string format_double(double v);

}  // namespace ypsrig::reports
