// The sequencer: runs a validated procedure's steps and decides the outcome.
//
// Outcomes (OpenHTF's vocabulary): a measurement outside its limits is FAIL;
// an unexpected error (device, I/O, timeout) is ERROR; a run stopped on
// request is ABORTED; otherwise PASS. A pass inside a marginal band is still
// PASS and is flagged.
//
// Control flow:
// - setup, then main, then teardown. Teardown ALWAYS runs once setup has
//   started, except after abort(). A non-PASS setup step skips main.
// - In main a FAIL does not stop the run (every measurement gets recorded);
//   an ERROR or ABORTED ends main and goes to teardown.
// - Decisions: each measurement is judged by its limit's decision rule with
//   the uncertainty the executor reports (simple: inside the limits passes;
//   guarded: inside the limits by the guard band passes, beyond them by it
//   fails, between is inconclusive and FAILs). A step that FAILs only by
//   inconclusive decisions whose limits say `inconclusive: retest` runs once
//   more (an attempt on top of any retry), then the last attempt stands.
// - Retry (of a step, or of a group `steps:`) re-runs it after `delay` while
//   it ends FAIL or ERROR, up to `limit` extra attempts; when exhausted the
//   last outcome stands (on_exhausted: fail / error), or the run is stopped
//   with teardown (abort), or the step is recorded but does not count
//   (continue). ABORTED is never retried.
// - Timeouts are cooperative on the injected Clock: the executor checks
//   StepContext::interruption() between operations (poses, LEDs); a step
//   still running past its deadline ends ERROR "timeout" (retryable).
// - terminate(): the current step stops at its next check, teardown runs,
//   the run is ABORTED. abort(): the same stop, but straight to the safe
//   state without teardown. Both are thread-safe (RunControl), e.g. from a
//   signal handler thread.
// - EVERY exit path (normal end, FAIL, ERROR, abort, an exception from the
//   executor) ends with StepExecutor::safe_state(): LEDs off, stage stopped.
//   A step stopped by terminate() or abort() also calls it at once, when the
//   executor returns (before the journal, before teardown).
//
// The journal (optional) gets each step attempt (with its section and group)
// and measurement as it ends, and log records: a step that did not pass,
// each retry and how retries ended, a step that recovered on a later attempt,
// every prompt with its answer (or why there was none), stop requests. Poses
// are committed by the executor. Thread-compatible (one run at a time).
#pragma once

#include <atomic>
#include <functional>
#include <iosfwd>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "ypsrig/drivers/clock.hpp"
#include "ypsrig/rig/journal/journal.hpp"
#include "ypsrig/rig/procedure/procedure.hpp"

namespace ypsrig::rig::engine {

using drivers::Nanoseconds;
using journal::LogLevel;
using journal::Outcome;

// Stop requests from outside the run (operator, signal handler). Thread-safe.
class RunControl {
 public:
  void request_terminate() { terminate_.store(true); }
  void request_abort() { abort_.store(true); }
  bool terminate_requested() const { return terminate_.load(); }
  bool abort_requested() const { return abort_.load(); }
  bool stop_requested() const { return terminate_requested() || abort_requested(); }

 private:
  std::atomic<bool> terminate_{false}, abort_{false};
};

// What the rig is doing at a moment of a run, for displays (never for
// decisions): reported by the executor through StepContext::activity() and
// by the sequencer for waits and prompts.
enum class ActivityKind {
  kHoming,         // the stage homes
  kMoving,         // the stage moves to the next pose and settles
  kCapturingDark,  // all LEDs off, the dark line set
  kFlashing,       // one LED lit (Activity::led), its line set captured
  kSolving,        // reconstruct and solve the pose just acquired
  kWaiting,        // a wait step
  kPrompt,         // waiting for the operator's answer to a prompt
};
const char* to_string(ActivityKind k);

struct Activity {
  ActivityKind kind = ActivityKind::kMoving;
  int led = -1;  // LedBank index while kFlashing, else -1
};

// A pose committed to the journal (measure, register, calibrate): `done` of
// `total` of the step attempt. The errors of the solved pose against the
// stage's ground truth (measure steps, when the pose was solved; else
// nullopt): position mm, attitude deg.
struct PoseProgress {
  std::string step;
  std::int64_t done = 0, total = 0;
  std::optional<double> position_error_mm{}, attitude_error_deg{};
};

// What an executor sees while it runs one attempt of one leaf step.
struct StepContext {
  const procedure::Step& step;
  int attempt = 1;  // 1-based, per step name over the whole run
  drivers::Clock& clock;
  Nanoseconds deadline;  // on clock; Nanoseconds::max() = none
  const RunControl& control;
  journal::Journal* journal = nullptr;  // nullable
  journal::RunId run = 0;
  // Poses of this step attempt already in the journal (resume): skip them.
  std::int64_t first_pose = 0;
  // In teardown only abort stops a step (terminate is what started teardown).
  bool in_teardown = false;
  // Progress of a step with poses: called after pose `done` of `total` is
  // committed (nullable; SequencerOptions::on_pose).
  const std::function<void(const std::string& step, std::int64_t done, std::int64_t total)>*
      on_pose = nullptr;
  // Filled by the executor (optional): the uncertainty of each declared
  // measurement's value, in the order of the values (nullopt: none, e.g. a
  // count). The decision rules use it; empty = no uncertainty known.
  std::vector<std::optional<solver::LengthUncertainty>> uncertainties{};
  // Displays (nullable; SequencerOptions::on_pose_progress, on_activity).
  const std::function<void(const PoseProgress&)>* on_pose_progress = nullptr;
  const std::function<void(const Activity&)>* on_activity = nullptr;

  // Pose `done` of `total` is committed (with its errors when known).
  void pose_done(std::int64_t done, std::int64_t total,
                 std::optional<double> position_error_mm = std::nullopt,
                 std::optional<double> attitude_error_deg = std::nullopt) const {
    if (on_pose && *on_pose) (*on_pose)(step.name, done, total);
    if (on_pose_progress && *on_pose_progress)
      (*on_pose_progress)({step.name, done, total, position_error_mm, attitude_error_deg});
  }
  // The executor starts doing `kind` (with LED `led` while flashing).
  void activity(ActivityKind kind, int led = -1) const {
    if (on_activity && *on_activity) (*on_activity)(Activity{kind, led});
  }

  // kAborted when a stop was requested, kTimeout (retryable) past the
  // deadline; nullopt to carry on. Call between operations.
  std::optional<Error> interruption() const;

  // A log record of this step attempt in the journal (no-op without one),
  // e.g. a recovered fault at LogLevel::kWarning.
  Result<void> log(LogLevel level, const std::string& message) const;
};

// Executes the hardware steps (home, leds, measure, calibrate, register,
// check); the sequencer itself does wait, prompt and groups.
class StepExecutor {
 public:
  virtual ~StepExecutor() = default;
  // Returns one value per MeasurementSpec the step declares, in order (NaN
  // when it could not be measured: that measurement FAILs), or the error
  // that stopped the step (ERROR; kAborted -> ABORTED).
  virtual Result<std::vector<double>> execute(StepContext& ctx) = 0;
  // Drives the hardware to its safe state: LEDs off, stage stopped. Called on
  // every exit path; must not throw and must work in any device state.
  virtual void safe_state() noexcept = 0;
};

struct MeasurementResult {
  procedure::MeasurementSpec spec;
  double value = 0;
  procedure::Verdict verdict;  // pass = the decision rule accepted the value
  std::optional<solver::LengthUncertainty> uncertainty{};
  solver::DecisionResult decision{};
};

struct StepReport {
  std::string step, kind, section;
  int attempts = 0;
  Outcome outcome = Outcome::kRunning;
  bool counts = true;  // false for on_exhausted: continue
  std::string message;
  std::vector<MeasurementResult> measurements;  // of the last attempt
  bool marginal() const;
};

struct RunReport {
  Outcome outcome = Outcome::kRunning;
  std::string message;  // the first problem, for the operator
  bool teardown_ran = false;
  std::vector<StepReport> steps;  // in execution order (groups: their children after them)
  std::map<std::string, std::string> fields;  // prompt answers by `into`
  bool marginal() const;
};

struct SequencerOptions {
  // Prompt answers by the prompt's `into` field or its step name. In batch
  // mode a prompt without an answer is an ERROR; otherwise it asks on `out`
  // and reads a line from `in`. An answer that does not match the prompt's
  // pattern, or is not acceptable operator text, is FAIL.
  std::map<std::string, std::string> answers;
  bool batch = true;
  std::istream* in = nullptr;
  std::ostream* out = nullptr;
  // Interactive prompts: an answer that does not match the pattern or is not
  // acceptable operator text (operator_text.hpp) is asked again, up to this
  // many times in all; the last one stands (a FAIL if it still does not).
  int prompt_asks = 1;
  // When set (and not batch), prompts without an answer in `answers` are
  // asked through it instead of `in`/`out`: it returns the operator's answer
  // or nullopt (none: the step ERRORs), calling `refused` for every answer it
  // refused and asked again (logged as a WARNING of the step).
  using Refused = std::function<void(const std::string& answer, const std::string& why)>;
  std::function<std::optional<std::string>(
      const procedure::Step& step, const procedure::PromptStep& prompt, const Refused& refused)>
      ask;
  // Called when a step attempt starts (with its name) and after it ends
  // (progress display).
  std::function<void(const std::string& step)> on_step_begin;
  std::function<void(const StepReport&)> on_step;
  // Called after every committed pose of a measure or register step.
  std::function<void(const std::string& step, std::int64_t done, std::int64_t total)> on_pose;
  // The same with the pose's errors, and what the rig is doing (displays).
  std::function<void(const PoseProgress&)> on_pose_progress;
  std::function<void(const Activity&)> on_activity;
};

class Sequencer {
 public:
  // All references must outlive the Sequencer; `journal` may be null.
  Sequencer(const procedure::Procedure& procedure, StepExecutor& executor, drivers::Clock& clock,
            RunControl& control, journal::Journal* journal = nullptr, journal::RunId run = 0);
  RunReport run(const SequencerOptions& options = {});

 private:
  struct Impl;
  const procedure::Procedure& procedure_;
  StepExecutor& executor_;
  drivers::Clock& clock_;
  RunControl& control_;
  journal::Journal* journal_;
  journal::RunId run_;
};

}  // namespace ypsrig::rig::engine
