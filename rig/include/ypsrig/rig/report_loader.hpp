// Journal (SQLite) -> canonical run record (ypsrig::reports::Record): the
// adapter between the sequencer's journal and the report writers.
//
// What the journal holds is copied as is (identity, steps, measurements,
// poses, observations). What it does not hold is looked up, best effort, in
// the files the run names: the procedure (step sections/groups) and the rig
// (LED positions, the sensor model, from which per-observation image
// residuals at the solved pose are computed). A file that no longer loads
// leaves those fields empty; it is not an error.
//
// Errors: Result with kInvalidArgument for a run the journal does not have,
// kIo for a database error. Thread safety: uses the Journal given
// (thread-compatible).
#pragma once

#include <string>

#include "ypsrig/reports/record.hpp"
#include "ypsrig/rig/journal/journal.hpp"
#include "ypsrig/solver/result.hpp"

namespace ypsrig::rig {

struct RecordLoadOptions {
  bool with_files = true;  // read the procedure and rig files the run names
};

Result<reports::Record> load_record(journal::Journal& journal, journal::RunId run,
                                    const RecordLoadOptions& options = {});

reports::Outcome to_report_outcome(journal::Outcome o);

}  // namespace ypsrig::rig
