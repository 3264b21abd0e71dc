// RunSession — one run of a procedure on a rig, as a library object: what
// `ypsrig run`, the operator station and the tests share (the CLI only
// parses and prints).
//
// Lifecycle: open() → run() → (destructor). open() loads and checks
// everything (procedure, rig, calibration, the prompts' answers, every pose
// against the soft limits and the field of view) before anything is created
// or any device is touched; asks the Operator for the identity prompts
// (serial, operator, station) the request does not answer; then — from
// RunHooks::recording on — opens the journal, records the run's identity and
// what it measures with, plans a resume. run() brings the devices up (an
// ActiveRig), runs the sequencer, closes the run in the journal, and writes
// the run record (OUT/run-N.json, the canonical record, byte-identical to
// `ypsrig report N --format json`). Once run() has returned, the devices are
// deactivated and the record is closed on EVERY exit path: PASS, FAIL,
// ERROR, a stop, an exception (from a device, the journal or an observer: the
// run is then recorded ERROR). A session opened and never run is recorded
// ABORTED ("closed before it ran") by its destructor.
//
// Errors of open(): the message is the whole text for the operator, one
// problem per line. kInvalidArgument = bad input (exit 2): each line names
// the file, line, field or option, the value and what was expected; nothing
// was created and no device touched. Any other code: a failure (the journal,
// the disk; exit 3); the run, if it was begun, is recorded ERROR. Values of
// the request are named by the command-line option that carries them
// (--serial, --answer KEY, --db, ...): a station maps them onto its fields.
//
// Threading: open() and run() on one thread (any thread: the "run thread";
// a station runs them on a worker). request_terminate() and
// request_abort() are thread-safe and may be called at any time from any
// thread, also before run(): terminate = the current step stops at its next
// check, teardown runs, ABORTED; abort = the same without teardown. Both
// cancel an Operator prompt in progress. Events (RunObserver) and prompts
// (Operator) are called on the run thread. The accessors are for the run
// thread, or any thread once run() has returned.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include "ypsrig/foundation/result.hpp"
#include "ypsrig/reports/record.hpp"
#include "ypsrig/rig/engine/measurement_path.hpp"
#include "ypsrig/rig/engine/sequencer.hpp"
#include "ypsrig/rig/journal/journal.hpp"
#include "ypsrig/rig/rig_factory.hpp"
#include "ypsrig/rig/session/operator.hpp"
#include "ypsrig/rig/session/run_events.hpp"

namespace ypsrig::rig {

// What to run: file paths as given (recorded as absolute paths, hashed).
struct RunRequest {
  std::string procedure, rig;
  std::string calibration;          // "" = the rig file's `calibration:`, else the nominal sensor
  std::string qualification;        // "" = the rig file's `qualification:`, else none
  std::string out = "runs";         // folder of the record (and of the journal by default); created
  std::string db;                   // journal file; "" = OUT/journal.db
  std::string station = "unknown";  // unless a prompt `into: station` is answered
  // Prompt answers by the prompt's `into` or step name: "serial" and
  // "operator" fill the identity (the record's serial and operator), "station"
  // too; others are the procedure's own fields. Each is checked against its
  // prompt's pattern before anything is recorded.
  std::map<std::string, std::string> answers;
  // Asks nothing: a prompt without an answer refuses the run (bad input).
  bool batch = false;
  std::string resume;  // "" = a new run; a run number or "last" (engine/resume.hpp)
  journal::Durability durability = journal::Durability::kPowerLoss;
  // How the run was started, recorded (" --resume N" is appended); "" =
  // "ypsrig run PROCEDURE --rig RIG [--calibration CAL]".
  std::string command_line;
  RigFactoryOptions rig_options;
};

// Who is told and asked; all optional (null: nobody), none owned; each must
// outlive the session.
struct RunHooks {
  Operator* op = nullptr;  // prompts (null, or batch: each needs an answer, else open() refuses)
  RunObserver* observer = nullptr;  // live events
  // Stop requests made before open() returns (signals during validation) go
  // here; null = the session's own RunControl.
  engine::RunControl* control = nullptr;
  // Called once, just before the first file is created (StopSignals::recording).
  std::function<void()> recording;
};

struct RunResult {
  journal::RunId run = 0;
  engine::RunReport report;  // outcome, message, steps with their measurements
  bool brought_up = false;   // false: the devices could not be brought up (ERROR)
  std::string journal_path;
  std::string record_path;  // OUT/run-N.json (written unless record_problem says why not)
  std::optional<reports::Record> record{};  // the canonical record (as written)
  std::string record_problem;               // why the record could not be loaded or written
  std::string journal_problem;  // why the run\'s end could not be journaled ("" = it was)
};

class ActiveRig;

class RunSession {
 public:
  static Result<std::unique_ptr<RunSession>> open(const RunRequest& request,
                                                  const RunHooks& hooks = {});
  ~RunSession();
  RunSession(const RunSession&) = delete;
  RunSession& operator=(const RunSession&) = delete;

  // Runs once (a second call is a programming error). Never throws for a
  // failure of the run: that is its outcome.
  RunResult run();

  // Thread-safe, any time.
  void request_terminate();
  void request_abort();

  journal::RunId run_id() const;
  const journal::RunIdentity& identity() const;
  const std::string& journal_path() const;
  journal::Journal& journal();  // e.g. to push the journal after the run
  const RigDescription& rig() const;
  const procedure::Procedure& procedure() const;
  // The rig's devices (their lifecycle state for a station's status; the sim
  // world's truth for tests). Read from another thread only while no run runs.
  const RigDevices& devices() const;

 private:
  struct State;
  explicit RunSession(std::unique_ptr<State> state);
  std::unique_ptr<State> s_;
};

// The devices of a run while it runs: bring_up() configures and activates
// them; the destructor drives them to the safe state (LEDs off, stage
// stopped) and deactivates every device still active — on every exit path,
// exceptions included (OpenHTF's plug teardown in a `finally`). Failures of
// deactivate() there are ignored (nothing more can be done; the safe state
// came first). Thread-compatible.
class ActiveRig {
 public:
  ActiveRig(RigDevices& devices, engine::HardwareExecutor& executor);
  ~ActiveRig();
  ActiveRig(const ActiveRig&) = delete;
  ActiveRig& operator=(const ActiveRig&) = delete;
  Result<void> bring_up();
  // The safe state was reached by other means (Sequencer::run() ends in it):
  // the destructor then only deactivates.
  void safe_state_reached();

 private:
  RigDevices& devices_;
  engine::HardwareExecutor& executor_;
  bool safe_ = false;
};

}  // namespace ypsrig::rig
