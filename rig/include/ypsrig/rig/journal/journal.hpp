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
// Schema (version 2; `sqlite3 FILE .schema` shows it): runs, steps,
// measurements, poses, observations, raw_lines; pose_rig_state (the rig's
// state token of a pose, written in the pose's transaction) and resumes
// (which run continued which), both added by version 2 — open() upgrades a
// version-1 file in place (the new tables start empty) and refuses a file of
// a newer version than it knows. Times: *_utc are ISO-8601 UTC
// wall-clock strings; *_ns are the run clock's monotonic nanoseconds.
// Positions in mm, angles in radians (the record's units; reports convert).
//
// Lifecycle: open() creates or upgrades the file; the Journal owns the
// connection and closes it on destruction. Errors: Result with kIo (SQLite
// error text and the statement in Error::where) or kInvalidArgument (a run or
// pose that does not exist, a pose committed twice).
// Thread safety: one Journal per thread (thread-compatible); several
// processes may read the file while one writes (WAL).
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "ypsrig/solver/result.hpp"

namespace ypsrig::rig::journal {

using RunId = std::int64_t;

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
};

// PASS / FAIL / ERROR / ABORTED, and RUNNING while a run or step is open.
enum class Outcome { kRunning, kPass, kFail, kError, kAborted };
const char* to_string(Outcome o);
std::optional<Outcome> outcome_from_string(const std::string& s);

struct RunSummary {
  RunId id = 0;
  RunIdentity identity;
  Outcome outcome = Outcome::kRunning;
  std::string finished_utc;
  std::string message;
};

struct StepRecord {
  std::string step;  // the procedure's unique step name
  std::string kind;  // "measure", "home", ...
  int attempt = 1;   // 1 = first try
  Outcome outcome = Outcome::kRunning;
  std::string message;
  std::int64_t started_ns = 0, finished_ns = 0;
};

struct MeasurementRecord {
  std::string step;
  int attempt = 1;
  std::string name;  // metric key, e.g. "point_error_mm"
  double value = 0;  // NaN is stored as NULL
  std::string unit;
  std::optional<double> min, max, equals;
  double tolerance = 0, marginal_band = 0;
  std::string statistic;  // "max", "rms", ...
  Outcome outcome = Outcome::kPass;
  bool marginal = false;
};

// One unit's reading of one LED at one pose.
struct Observation {
  int led = 0;         // index in the rig's LED bank
  int unit = 0;        // 0-based imaging unit
  double u_px = 0;     // NaN (stored NULL) when not seen
  std::string status;  // the peak finder's verdict: "ok", "too_dim", "saturated", ...
};

// A raw captured line; led = -1 is the dark line.
struct RawLine {
  int led = -1;
  int unit = 0;
  std::vector<std::uint16_t> counts;
};

// A 6-axis stage position (x, y, z mm; yaw, pitch, roll rad).
using AxisValues = std::array<double, 6>;
// A rigid pose: x, y, z (mm), qw, qx, qy, qz (Hamilton, w >= 0).
using PoseValues = std::array<double, 7>;

struct PoseRecord {
  std::string step;
  int attempt = 1;
  std::int64_t index = 0;  // 0-based order of the pose in the step (repeats included)
  int repeat = 0;          // which pass over the plan
  AxisValues commanded{}, actual{};
  PoseValues truth{};     // T_world_body from the stage (NaN when unknown)
  PoseValues solved{};    // the sensor's answer (NaN when unsolved)
  std::string status;     // the pose solve's verdict, "ok" or why not
  std::int64_t t_ns = 0;  // run clock at capture
  std::vector<Observation> observations;
  std::vector<RawLine> raw_lines;  // empty unless the step keeps them
  // The rig's state right after this pose (drivers/rig_state.hpp), opaque;
  // empty when the rig offers none. A resumed run gives it back to the rig.
  std::vector<std::uint8_t> rig_state;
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

 private:
  struct Impl;
  explicit Journal(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// SHA-256 of a file's bytes as 64 lower-case hex digits (traceability).
Result<std::string> sha256_file(const std::string& path);
std::string sha256_hex(const std::string& bytes);
// The current wall-clock time as ISO-8601 UTC with milliseconds.
std::string utc_now();

}  // namespace ypsrig::rig::journal
