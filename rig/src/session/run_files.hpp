// The files around one run (private to RunSession): what a refused run
// created is removed again, the lock a live run holds, and what the run
// measures with into the journal.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "ypsrig/foundation/result.hpp"
#include "ypsrig/rig/config/config_error.hpp"
#include "ypsrig/rig/config/calibration_file.hpp"
#include "ypsrig/rig/config/rig_file.hpp"
#include "ypsrig/rig/journal/journal.hpp"
#include "ypsrig/rig/procedure/procedure.hpp"
#include "ypsrig/rig/engine/measurement_path.hpp"
#include "ypsrig/rig/engine/sequencer.hpp"

namespace ypsrig::rig::session_files {

// Where a command-line option's error is.
inline const SourceLocation kCommandLine{"command line", 0, 0};

// SHA-256 of a file, "" for no file (or one that cannot be read: the run's
// own checks have read it already).
std::string sha_or_empty(const std::string& path);
// Input files are recorded by absolute path (traceability: the record names
// the file wherever it is read); "" stays "".
std::string absolute_or_empty(const std::string& path);

// What a refused run created is removed again: folders it made for --out (or
// --db) while still empty, a journal file it made. Nothing else is touched.
class CreatedPaths {
 public:
  // Creates `dir` and its missing parents; ConfigError (bad input) naming
  // `option` when that is impossible or ypsrig cannot write there.
  void folder(const std::string& dir, const std::string& option);
  // `file` is about to be created unless it exists.
  void file(const std::string& file);
  // The run is recorded: everything stays.
  void keep();
  CreatedPaths() = default;
  CreatedPaths(const CreatedPaths&) = delete;
  CreatedPaths& operator=(const CreatedPaths&) = delete;
  ~CreatedPaths();

 private:
  std::vector<std::filesystem::path> folders_;  // deepest first
  std::vector<std::string> files_;
};

// The lock a live run holds on DB.run-N.lock (flock: the kernel releases it
// when the process ends, kill -9 and power cut included), so that a resume of
// a run whose process still runs, which would drive the rig twice, is
// refused. The file is removed when the run ends normally; a killed run's is
// left unlocked, and removed by the resume.
class RunLock {
 public:
  static std::string path(const std::string& db, journal::RunId run);
  // Takes the lock of a new run. Not being able to create the file (a
  // read-only folder) does not stop the run: there is then nothing to guard.
  void hold(const std::string& file);
  // True when a live process holds `file`; a stale (unlocked) file is removed.
  static bool held_by_another(const std::string& file);
  RunLock() = default;
  RunLock(const RunLock&) = delete;
  RunLock& operator=(const RunLock&) = delete;
  ~RunLock();

 private:
  int fd_ = -1;
  std::string path_;
};

// What the run measures with, into the journal before the first pose: the
// sensor model (calibration or nominal), the rig's X and Y, the LEDs, the
// files (hashed), so that its record is rebuilt from the journal alone.
Result<void> journal_what_the_run_uses(journal::Journal& j, journal::RunId run,
                                       const std::string& procedure_path,
                                       const std::string& rig_path, const RigDescription& desc,
                                       const std::optional<CalibrationFile>& calibration,
                                       const std::string& calibration_path);

// The rig qualification a run measures with (run_qualification.cpp): the
// request's `--qualification` (checked against the rig's name and LEDs),
// else the rig file's, weighed by the procedure's policy. A usable one
// replaces the rig's LED positions and their u_mm in `desc` and adds its
// stage term to desc.uncertainty; `desc.qualification_file` is left naming
// the file used ("" = none). Fills the identity's qualification fields and
// returns what the run's log should say. Throws ConfigError: a procedure
// that refuses a missing or expired qualification, --qualification for a
// procedure that writes one, or a qualification of another rig.
struct QualificationNote {
  journal::LogLevel level;
  std::string message;
};
std::vector<QualificationNote> use_qualification(const procedure::Procedure& proc,
                                                 const std::string& requested,
                                                 RigDescription& desc, journal::RunIdentity& id);

// The qualification a passed run of a procedure that `writes` one
// establishes, at `now_millis`, with the golden sensor's calibration
// `calibration_path` ("" = its nominal model): the model's LEDs as the run left them (a
// survey step's re-survey), the last `stage_repeatability_*` measurements of
// the steps that count, every measured value as evidence.
QualificationFile qualification_of_run(const procedure::Procedure& proc, const RigDescription& desc,
                                       const journal::RunIdentity& id, const std::string& uuid,
                                       journal::RunId run, const std::string& journal_path,
                                       const std::string& calibration_path,
                                       const engine::RigModel& model,
                                       const engine::RunReport& report, std::int64_t now_millis);

}  // namespace ypsrig::rig::session_files
