// Journal (SQLite) -> canonical run record (ypsrig::reports::Record): the
// adapter between the sequencer's journal and the report writers.
//
// Everything comes from the journal alone: identity, steps with their
// section/group, measurements, poses, observations, log records, the files
// the run used (attachments, hashed), the LEDs, and every sensor model and
// X/Y the run measured with (the calibration in use, each calibrate and
// register step's result, each from the pose it took effect). The
// per-observation image residuals are observed - predicted at the solved pose
// with the sensor model in use AT THAT POSE.
//
// Version-1 journals (before those tables) lack groups, LEDs and models: with
// `with_files` they are then looked up, best effort, in the procedure and rig
// files the run names (a warning log record says so); a file that no longer
// loads leaves those fields empty; it is not an error.
//
// Errors: Result with kInvalidArgument for a run the journal does not have,
// kIo for a database error or a journaled sensor model that does not read
// back. Thread safety: uses the Journal given (thread-compatible).
#pragma once

#include <string>

#include "ypsrig/foundation/result.hpp"
#include "ypsrig/reports/record.hpp"
#include "ypsrig/rig/journal/journal.hpp"

namespace ypsrig::rig {

struct RecordLoadOptions {
  // Version-1 journals only: read the procedure and rig files the run names.
  bool with_files = true;
};

Result<reports::Record> load_record(journal::Journal& journal, journal::RunId run,
                                    const RecordLoadOptions& options = {});

}  // namespace ypsrig::rig
