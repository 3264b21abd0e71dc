// What the operator station drives: one rig, one run at a time.
//
// The station (station.hpp) owns the state the browsers see; a RunBackend
// runs units on the rig and reports what happens through RunEvents. The real
// backend (rig_backend.hpp) adapts rig::RunSession; unit tests use a fake.
//
// Threads: RunBackend::run() is called on the station's worker thread, one
// run at a time, and calls RunEvents from that thread only. terminate() and
// abort() are called from the I/O thread while run() goes on: thread-safe.
// info() may be called from any thread at any time: thread-safe.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "ypsrig/rig/journal/journal.hpp"

namespace ypsrig::station {

// A procedure the station offers.
struct ProcedureInfo {
  std::string name;            // the procedure's own name (what /api/start names)
  std::string path;            // its file
  std::string serial_pattern;  // ECMAScript regex of its serial prompt; "" = any serial
};

struct DeviceStatus {
  std::string name;    // "stage", "leds", "ccd"
  bool up = false;     // reachable and in a usable lifecycle state
  std::string detail;  // driver and address, or why it is down
};

// What the station shows when no run goes on.
struct StationInfo {
  std::string rig_path, rig_sha256, rig_name;
  std::optional<std::string> calibration_path, calibration_sha256,
      calibration_created_utc;  // created_utc: ISO-8601, "" when the file has none
  std::vector<DeviceStatus> devices;
  std::vector<ProcedureInfo> procedures;
};

// A unit to run (checked by the station: the procedure is one of info()'s,
// the serial matches its pattern, both texts are acceptable operator text).
struct StartRequest {
  std::string serial, operator_name, procedure;
};

// A step of the procedure, as the run plans it.
struct PlannedStep {
  std::string name, kind;
};

// How a run ended. run_id = 0 when nothing was recorded (refused before the
// journal, e.g. a device that does not come up is still recorded: ERROR).
struct RunEnd {
  rig::journal::Outcome outcome = rig::journal::Outcome::kError;
  rig::journal::RunId run_id = 0;
  std::string message;  // the first problem, for the operator ("" on PASS)
};

// A prompt of the procedure, asked in the browser.
struct PromptQuestion {
  std::string text;
  std::string pattern;               // "" = any answer
  std::vector<std::string> choices;  // empty = free text
};

// Live events of one run (called on the worker thread, in run order).
class RunEvents {
 public:
  virtual ~RunEvents() = default;
  // Once, before the first step: the steps in run order, the limits the
  // error plot draws (NaN = none).
  virtual void planned(const std::vector<PlannedStep>& steps, double position_limit_mm,
                       double rotation_limit_deg) = 0;
  virtual void step_began(const std::string& step) = 0;
  virtual void step_ended(const std::string& step, rig::journal::Outcome outcome) = 0;
  // Pose `done` of `total` of `step` is committed; `eta_s` the run API's
  // estimate of the rest of the run (NaN = unknown).
  virtual void pose_done(const std::string& step, std::int64_t done, std::int64_t total,
                         double eta_s) = 0;
  // The measured errors of a committed pose (mm, degrees).
  virtual void pose_error(const std::string& step, std::int64_t pose, double position_mm,
                          double rotation_deg) = 0;
  // What the rig is doing now: "moving to pose 4", "LED 7", "capturing", ...
  virtual void activity(const std::string& what) = 0;
  // Blocks until the operator answers in a browser; nullopt when the run is
  // stopped first (the prompt then has no answer).
  virtual std::optional<std::string> ask(const PromptQuestion& q) = 0;
};

class RunBackend {
 public:
  virtual ~RunBackend() = default;
  virtual StationInfo info() = 0;
  // Runs one unit to its end: journal, devices up, steps, teardown, record,
  // devices back to their safe state. Never throws.
  virtual RunEnd run(const StartRequest& request, RunEvents& events) = 0;
  // Stop requests for the run going on (no-op when none): terminate stops
  // the current step and runs teardown (ABORTED); abort goes straight to the
  // safe state without teardown.
  virtual void terminate() = 0;
  virtual void abort() = 0;
};

}  // namespace ypsrig::station
