// Store-and-forward of a station's finished runs to the results server.
//
// push() uploads every finished run (outcome not RUNNING) of the journal that
// the server has not acknowledged (the journal's outbox, keyed by
// ServerUrl::outbox_key()): identity, steps, measurements with limits and
// outcomes, poses, and the traceability (procedure, rig, sensor and
// calibration hashes, sensor models, placements, attachments' metadata) —
// the record as load_record() rebuilds it from the journal.
//
// Idempotent: a run is one server transaction keyed by its UUID (INSERT ...
// ON CONFLICT (run_uuid) DO NOTHING, then its rows): pushing twice, or again
// after a crash or a lost connection at any point, leaves exactly one copy.
// The outbox is written only after the server's COMMIT; a run committed but
// not acknowledged (crash in between) is found on the server next time and
// acknowledged without a second copy.
//
// A lost connection (Error::retryable) is retried: reconnect after a back-off
// and send the run again, up to PushOptions::attempts per run. Applies the
// schema migrations first (schema.hpp).
//
// Errors: a run that cannot be pushed stops the push: PushSummary::stopped
// holds why (kDisconnected: the server is away; kIo: it refused; journal
// errors as the journal gives them). Runs pushed before stay acknowledged.
// Thread safety: uses the Journal given; one push per journal at a time.
#pragma once

#include <chrono>
#include <functional>
#include <optional>
#include <string>

#include "ypsrig/results/server_url.hpp"
#include "ypsrig/rig/journal/journal.hpp"
#include "ypsrig/foundation/result.hpp"

namespace ypsrig::results {

struct PushOptions {
  int attempts = 4;                        // per run, the first included
  std::chrono::milliseconds backoff{250};  // before attempt k: k-1 times this
  // Test seams, called with the run's UUID: inside the run's transaction just
  // before COMMIT, and right after COMMIT before the outbox is written. An
  // error returned stops the push there, as a crash would.
  std::function<Result<void>(const std::string&run_uuid)> before_commit, after_commit;
};

struct PushSummary {
  int pending = 0;        // runs not acknowledged when the push started
  int inserted = 0;       // newly stored on the server
  int already_there = 0;  // found on the server (an earlier, unacknowledged push)
  int retries = 0;        // reconnections after a lost connection
  int schema_version = 0;
  std::optional<Error> stopped;  // why not every pending run was pushed
  bool complete() const { return !stopped; }
};

PushSummary push(rig::journal::Journal& journal, const ServerUrl& url,
                 const PushOptions& options = {});

}  // namespace ypsrig::results
