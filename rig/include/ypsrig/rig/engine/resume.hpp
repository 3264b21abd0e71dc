// Resume after a crash or a stop: which run continues, and which journaled
// poses a HardwareExecutor replays (HardwareExecutor::set_replay).
//
// Rules (`ypsrig run --resume RUN|last`):
// - RUN must be in the journal, with the same serial (the same unit), the
//   same procedure, rig and sensor files and the same calibration file, or
//   none as before (SHA-256);
//   "last" is the journal's newest run.
// - A run that finished PASS or FAIL is complete: refused. A run still
//   RUNNING (the process died: kill -9, power cut), ABORTED (stopped, with
//   or without teardown) or ERROR (a device fault) is resumed.
// - A run already resumed by another is refused (resume that one): a run
//   continues at most once, so the chain of resumes is a line.
// - The poses replayed are RUN's and those of every run it continued: a
//   resumed run commits its predecessor's poses again one by one as it
//   replays them, so a crash during that replay leaves the rest only in the
//   predecessor. Per step attempt they are merged by index (the newest run
//   winning) and taken up to the first gap.
// Errors: kInvalidArgument with the reason for a refusal (bad input), the
// journal's error otherwise. Thread-compatible (uses the Journal given).
#pragma once

#include <cstdint>
#include <string>

#include "ypsrig/rig/engine/measurement_path.hpp"
#include "ypsrig/rig/journal/journal.hpp"

namespace ypsrig::rig::engine {

struct ResumePlan {
  journal::RunId from = 0;  // the run continued
  HardwareExecutor::ReplayPoses replay;
  std::int64_t poses = 0;  // replayed in all
  bool tokens = false;     // the last replayed poses carry rig state tokens
};

// `which` is a run number or "last"; `id` the new run's identity (its file
// hashes are compared with the run's); `calibration_sha256` the calibration
// file's hash ("" = the rig's nominal sensor), compared with the sensor model
// the run journaled first.
Result<ResumePlan> plan_resume(journal::Journal& journal, const std::string& which,
                               const journal::RunIdentity& id,
                               const std::string& calibration_sha256 = "");

}  // namespace ypsrig::rig::engine
