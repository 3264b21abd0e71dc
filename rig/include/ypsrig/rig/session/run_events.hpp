// Live events of a run (RunSession), for displays: the console of
// `ypsrig run`, the operator station's page. Nothing here decides anything:
// the record (journal) is the truth, these only show it as it happens.
//
// Order, on one run: run_started; then per step attempt step_begins, the
// step's activity and pose_committed events, step_timing (pose steps),
// step_ends; finally run_finished (always, once run_started was sent, also
// after an ERROR, an exception or a stop). A group's step_begins comes before
// its children's, its step_ends after them.
//
// Threading: every event is called on the thread that runs
// RunSession::run(), synchronously (the run waits for it: keep it short, no
// I/O that can block). An observer read by another thread (an HTTP server)
// guards its own state. An exception thrown by an observer ends the run
// ERROR (teardown and the safe state still happen); one from run_finished
// is ignored (the run is closed and recorded by then).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "ypsrig/drivers/clock.hpp"
#include "ypsrig/rig/engine/measurement_path.hpp"
#include "ypsrig/rig/engine/sequencer.hpp"
#include "ypsrig/rig/journal/journal.hpp"

namespace ypsrig::rig {

// One step of the procedure as it will run (groups flattened after their
// group, in run order).
struct PlannedStep {
  std::string name, kind;  // kind: "measure", "home", "group", ...
  std::string section;     // "setup" | "main" | "teardown"
  std::string group;       // section and enclosing groups, dot-separated ("main.g")
  std::int64_t poses = 0;  // poses of one attempt (plan × repeat); 0 = no poses
};

struct RunStarted {
  journal::RunIdentity identity;  // serial, operator, station, procedure, hashes, ...
  journal::RunId run = 0;
  std::string journal_path, record_path;  // the record is written when the run ends
  std::string rig_name;
  std::optional<journal::RunId> resumed_from{};  // --resume: the run continued
  std::int64_t replayed_poses = 0;               // poses taken from the journal (resume)
  bool exact_resume = false;                     // the rig's state is restored after them
  std::vector<PlannedStep> steps;
  // For a live error plot: the tightest upper limit of the procedure's
  // position_error_mm (mm) and attitude_error_deg (deg) measurements
  // (nullopt: none declared).
  std::optional<double> position_limit_mm{}, attitude_limit_deg{};
  // The rig's clock ("station time"); `simulated`: not real time (a sim rig,
  // where a 2 s move takes milliseconds). Valid while the session exists.
  const drivers::Clock* station_clock = nullptr;
  bool simulated = false;
};

struct StepBegins {
  std::string step, kind, section;
};

// A pose committed: PoseProgress plus where the run's clock is (ETA: wall
// time is the observer's own).
struct PoseCommitted {
  engine::PoseProgress pose;
  drivers::Nanoseconds station_now{0};
};

// What the rig does now, with the position in the step: `pose` (1-based) of
// `poses` is the pose being acquired (0 of 0 outside a pose step); `led` and
// `led_name` while flashing; `text` the prompt's question while waiting for
// an answer.
struct ActivityEvent {
  engine::ActivityKind kind = engine::ActivityKind::kMoving;
  std::string step;
  std::int64_t pose = 0, poses = 0;
  int led = -1;
  std::string led_name, text;
};

// A measurement that did not pass, for the verdict display.
struct FailedMeasurement {
  std::string step, name, unit;
  double value = 0;   // NaN = not measured
  std::string limit;  // procedure::log_text(), e.g. "<= 0.5"
};

struct RunFinished {
  journal::RunId run = 0;
  engine::Outcome outcome = engine::Outcome::kError;
  bool marginal = false;
  std::string message;  // the first problem ("" for PASS)
  std::vector<FailedMeasurement> failed;
  std::string record_path;  // "" when the record could not be written
};

// Implement what is needed; every event is ignored by default.
class RunObserver {
 public:
  virtual ~RunObserver() = default;
  virtual void run_started(const RunStarted&) {}
  virtual void step_begins(const StepBegins&) {}
  // The attempt's outcome, message and measurements (value, limits,
  // verdict, uncertainty, decision).
  virtual void step_ends(const engine::StepReport&) {}
  virtual void pose_committed(const PoseCommitted&) {}
  virtual void activity(const ActivityEvent&) {}
  // Station time of a pose step attempt against its lower bound.
  virtual void step_timing(const engine::StepTiming&) {}
  virtual void run_finished(const RunFinished&) {}
};

}  // namespace ypsrig::rig
