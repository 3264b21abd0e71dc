// The run journal: every run's record in one SQLite database, written as the
// run goes, so a crash loses nothing that was measured and a run can resume.
//
// Storage: SQLite in WAL mode. Each pose (its commanded and actual stage
// positions, ground truth, solved pose, every unit's reading of every LED and
// optionally the raw lines) is written in ONE transaction by commit_pose();
// when commit_pose() returns, the pose survives the process being killed
// (Durability::kProcessCrash, synchronous=NORMAL) or also a power cut
// (Durability::kPowerLoss, synchronous=FULL, the default).
//
// Schema (version kSchemaVersion; `sqlite3 FILE .schema` shows it): runs,
// steps (with their section and group), measurements, poses, observations,
// raw_lines; and what the run measured WITH, so that a record is rebuilt from
// the journal alone: sensor_models (every sensor model in use: the rig's
// nominal one, a calibration file, each calibrate step's result; the sensor
// itself as calibration-file text), placements (mount X and base Y: the rig
// file's, each calibrate or register step's), leds (world positions),
// attachments (the files the run used, hashed), log_records (the run's
// operator-visible events); pose_rig_state (the rig's state token of a pose,
// written in the pose's transaction) and resumes (which run continued which).
// A model or placement applies to the run's poses committed after it
// (PoseRecord::row_id > after_pose).
// Times: *_utc are ISO-8601 UTC wall-clock strings; *_ns are the run clock's
// monotonic nanoseconds. Positions in mm, angles in radians (the record's
// units; reports convert).
//
// Versions: 1 (no section/group, no models, logs, LEDs or attachments, no
// rig states or resumes); 2 (development files with only one of the two);
// 3 (no uncertainty or decision of measurements, no pose uncertainty; steps
// without their wall-clock times: "" when read; no run UUID and no outbox:
// an upgrade gives every run a random UUID); 4 (no rig qualification of runs:
// "" when read);
// open() upgrades an older file in place (new tables, new columns with
// defaults; nothing is lost) and refuses a newer one (kInvalidArgument).
//
// Lifecycle: open() creates or upgrades the file; the Journal owns the
// connection and closes it on destruction. Errors: Result with kIo (SQLite
// error text and the statement in Error::where) or kInvalidArgument (a run or
// pose that does not exist, a pose committed twice).
// Thread safety: one Journal per thread (thread-compatible); several
// processes may read the file while one writes (WAL).
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "ypsrig/foundation/axis.hpp"
#include "ypsrig/foundation/result.hpp"
#include "ypsrig/reports/vocabulary.hpp"

namespace ypsrig::rig::journal {

using RunId = std::int64_t;

inline constexpr int kSchemaVersion = 5;

enum class Durability { kProcessCrash, kPowerLoss };

// Identity and traceability of one run.
struct RunIdentity {
  std::string procedure_name, procedure_version;
  std::string serial, station, operator_name, software_version;
  std::string procedure_path, procedure_sha256;
  std::string rig_path, rig_sha256;
  std::string sensor_path, sensor_sha256;
  std::string calibration_date;  // of the calibration in use, "" = none
  std::string command_line;      // how the run was started (for resume)
  std::string started_utc;       // filled by begin_run() when empty
  // The rig qualification the run measured with (all "" = none): its file,
  // SHA-256, date and end of validity (ISO UTC), and how it stood when the
  // run began: "valid", or "expired" (used under the procedure's
  // `expired: warn`); "none" when the rig had none.
  std::string qualification_path, qualification_sha256;
  std::string qualification_utc, qualification_valid_until, qualification_status;
};

// The shared vocabulary (reports/vocabulary.hpp). The journal stores an
// outcome as its text: PASS / FAIL / ERROR / ABORTED, and RUNNING while a run
// or step is open; a level as DEBUG / INFO / WARNING / ERROR.
using reports::Decision;
using reports::Limits;
using reports::LogLevel;
using reports::Observation;
using reports::Outcome;
using reports::to_string;
using reports::Uncertainty;

struct RunSummary {
  RunId id = 0;
  RunIdentity identity;
  Outcome outcome = Outcome::kRunning;
  std::string finished_utc;
  std::string message;
  // The run's stable identity (random UUID v4, lower-case, set by
  // begin_run()): the same run on every server it is pushed to.
  std::string uuid;
};

struct StepRecord {
  std::string step;  // the procedure's unique step name
  std::string kind;  // "measure", "home", ...
  int attempt = 1;   // 1 = first try
  Outcome outcome = Outcome::kRunning;
  std::string message;
  std::int64_t started_ns = 0, finished_ns = 0;  // the run's (station) clock
  std::string section;  // "setup" | "main" | "teardown" ("" in version-1 files)
  // The section and the enclosing step groups, dot-separated, e.g.
  // "main.repeatability-group" ("" in version-1 files).
  std::string group;
  // Wall-clock times, stamped by begin_step() and finish_step() ("" in
  // files before version 4, and while the step runs).
  std::string started_utc, finished_utc;
};

struct MeasurementRecord {
  std::string step;
  int attempt = 1;
  std::string name;  // metric key, e.g. "point_error_mm"
  double value = 0;  // NaN is stored as NULL
  std::string unit;
  Limits limits;          // columns lim_min, lim_max, lim_equals, tolerance, marginal_band
  std::string statistic;  // "max", "rms", ...
  Outcome outcome = Outcome::kPass;
  bool marginal = false;
  // Conformity (README "Uncertainty and decision rules"; reports/vocabulary.hpp).
  // nullopt when the metric has none (counts) or the file predates it
  // (columns u_standard, u_expanded, u_k; table measurement_budget).
  std::optional<Uncertainty> uncertainty{};
  // Columns rule, guard_band, acc_min, acc_max, pfa and decision (the
  // outcome; "" in older files).
  Decision decision{};
};

// A raw captured line; led = -1 is the dark line.
struct RawLine {
  int led = -1;
  int unit = 0;
  std::vector<std::uint16_t> counts;
};

// A rigid pose as the record holds it (reports/vocabulary.hpp).
using PoseValues = reports::Pose;

struct PoseRecord {
  std::string step;
  int attempt = 1;
  std::int64_t index = 0;           // 0-based order of the pose in the step (repeats included)
  int repeat = 0;                   // which pass over the plan
  StagePose commanded{}, actual{};  // foundation/axis.hpp
  PoseValues truth{};               // T_world_body from the stage (NaN when unknown)
  PoseValues solved{};              // the sensor's answer (NaN when unsolved)
  std::string status;               // the pose solve's verdict, "ok" or why not
  std::int64_t t_ns = 0;            // run clock at capture
  // Expanded uncertainty (k = 2, 95 %) of the length of the position error
  // (mm) and of the attitude error angle (rad); NaN when not evaluated.
  double position_uncertainty_mm = std::nan("");
  double attitude_uncertainty_rad = std::nan("");
  std::vector<Observation> observations;
  std::vector<RawLine> raw_lines;  // empty unless the step keeps them
  // The rig's state right after this pose (drivers/rig_state.hpp), opaque;
  // empty when the rig offers none. A resumed run gives it back to the rig.
  std::vector<std::uint8_t> rig_state;
  // The journal's row id, increasing in commit order over the whole file
  // (set by poses(); ignored by commit_pose()).
  std::int64_t row_id = 0;
};

// A sensor model the run measured with, from the pose after `after_pose` on.
struct SensorModelRecord {
  std::string
      source;        // "rig" (the rig file's sensor), "calibration" (a file), "calibrate" (a step)
  std::string step;  // the calibrate step ("" otherwise)
  int attempt = 0;
  std::int64_t after_pose = 0;  // set by add_sensor_model(): the last pose row id before it
  std::string path, sha256;     // the file it came from ("" for a step's result)
  std::string created_utc;      // the calibration's date ("" for a nominal sensor)
  std::string model;            // "physical" | "dlt7" | "lcoef4"
  int points = 0;               // calibration points (0 for a nominal sensor)
  std::string design_verdict, design_message;  // "" for a nominal sensor
  bool joint_mount_base = false;               // a calibrate step estimated X/Y jointly
  // The sensor itself, as a calibration file's text (fixtures/README.md,
  // "Calibration files"): ccd, every unit's parameters, rms_px, points_used.
  std::string sensor_text;
};

// Mount X (T_flange_body) and base Y (T_world_base) in use from the pose after
// `after_pose` on.
struct PlacementRecord {
  std::string source;  // "rig", "calibrate" or "register"
  std::string step;
  int attempt = 0;
  std::int64_t after_pose = 0;  // set by add_placement()
  PoseValues mount{}, base{};   // x, y, z (mm), qw, qx, qy, qz
  double rms_mm = 0;            // register fit residual (NaN when not fitted)
};

struct LedRecord {
  int led = 0;  // LedBank index
  std::string name;
  std::array<double, 3> position_world_mm{};
};

// A file the run used (procedure, rig, sensor, calibration).
struct AttachmentRecord {
  std::string name, path, mimetype, sha256;
  std::int64_t size = -1;
};

// An event of the run: retries, timeouts, recovered faults, warnings, the
// operator's prompts and answers; a row of log_records. Not
// reports::LogRecord, which is the report's (OpenHTF's) view with a logger
// name and epoch ms and no attempt or run clock: rig/report_loader.cpp
// derives those from these rows.
struct LogRecord {
  std::string utc;  // wall clock; filled by add_log() when empty
  std::int64_t t_ns = 0;
  LogLevel level = LogLevel::kInfo;
  std::string step;  // "" = the run itself
  int attempt = 0;
  std::string message;
};

// Where a run stopped: the last pose committed in the last step that has one.
struct ResumePoint {
  std::string step;
  int attempt = 1;
  std::int64_t last_index = -1;  // -1 = the step has no pose yet
};

class Journal {
 public:
  static Result<Journal> open(const std::string& path, Durability d = Durability::kPowerLoss);
  // For readers (`ypsrig report`): opens an existing file read-only and
  // changes nothing in it (no table, no upgrade, no WAL switch). A file that
  // is not a ypsrig journal of schema kSchemaVersion is refused with
  // kInvalidArgument and left untouched; the write methods then fail.
  static Result<Journal> open_read_only(const std::string& path);
  ~Journal();
  Journal(Journal&&) noexcept;
  Journal& operator=(Journal&&) noexcept;
  Journal(const Journal&) = delete;
  Journal& operator=(const Journal&) = delete;

  const std::string& path() const;
  // "wal" when the database is in WAL mode (always, after open()).
  Result<std::string> journal_mode();

  Result<RunId> begin_run(const RunIdentity& id);
  // begin_run() and "this run continues run `from`" in one transaction (so a
  // crash never leaves a resumed run without its link). kInvalidArgument when
  // `from` is not in the journal.
  Result<RunId> begin_resumed_run(const RunIdentity& id, RunId from);
  // The run `run` continues (nullopt: it was started afresh) ...
  Result<std::optional<RunId>> resumed_from(RunId run);
  // ... and the run that continues `run` (nullopt: none yet).
  Result<std::optional<RunId>> resumed_by(RunId run);
  Result<void> finish_run(RunId run, Outcome outcome, const std::string& message);
  Result<RunSummary> run(RunId run);
  Result<std::vector<RunSummary>> runs();

  // A step attempt: begin inserts it RUNNING, finish sets its outcome.
  Result<void> begin_step(RunId run, const StepRecord& step);
  Result<void> finish_step(RunId run, const StepRecord& step);
  Result<std::vector<StepRecord>> steps(RunId run);

  Result<void> add_measurement(RunId run, const MeasurementRecord& m);
  Result<std::vector<MeasurementRecord>> measurements(RunId run);

  // One transaction: the pose, its observations, raw lines and rig state.
  // Refuses a pose (run, step, attempt, index) that is already there.
  Result<void> commit_pose(RunId run, const PoseRecord& pose);
  // Poses of one step attempt, in index order (observations and rig state
  // included, raw lines only when with_raw).
  Result<std::vector<PoseRecord>> poses(RunId run, const std::string& step, int attempt,
                                        bool with_raw = false);
  Result<std::int64_t> pose_count(RunId run);
  Result<std::int64_t> observation_count(RunId run);
  // The last committed pose of the run; nullopt when no pose was committed.
  Result<std::optional<ResumePoint>> resume_point(RunId run);

  // What the run measured with. add_* stamp `after_pose` with the run's last
  // committed pose row id (0 = before any pose). Read back in insertion order.
  Result<void> add_sensor_model(RunId run, const SensorModelRecord& m);
  Result<std::vector<SensorModelRecord>> sensor_models(RunId run);
  Result<void> add_placement(RunId run, const PlacementRecord& p);
  Result<std::vector<PlacementRecord>> placements(RunId run);
  Result<void> set_leds(RunId run, const std::vector<LedRecord>& leds);
  Result<std::vector<LedRecord>> leds(RunId run);
  Result<void> add_attachment(RunId run, const AttachmentRecord& a);
  Result<std::vector<AttachmentRecord>> attachments(RunId run);
  Result<void> add_log(RunId run, const LogRecord& l);
  Result<std::vector<LogRecord>> logs(RunId run);
  // The outbox (rig/results): which finished runs (outcome not RUNNING) the
  // results server `server` (an opaque key, e.g. "host:port/db") has not yet
  // acknowledged, in run order; acknowledge() records that it has (again:
  // no-op).
  Result<std::vector<RunId>> not_acknowledged(const std::string& server);
  Result<void> acknowledge(RunId run, const std::string& server);

  // The file's schema version (kSchemaVersion after open()).
  Result<int> schema_version();

 private:
  struct Impl;
  explicit Journal(std::unique_ptr<Impl> impl);
  Result<std::int64_t> last_pose_row(RunId run);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ypsrig::rig::journal
