// The console of the command line: results on stdout (what a script reads:
// the outcome, where the record is), progress and logs on stderr (so
// `2>/dev/null` hides them). Colour only on a terminal and only when NO_COLOR
// is unset or empty (no-color.org).
//
// Two clocks (the same figures as the record's): "station time" is the rig's
// clock — the simulated clock on a simulated rig, where a move of 2 s takes a
// few real milliseconds — and "wall time" is real time. Where they are the
// same clock (real hardware) only wall time is shown.
//
// A closed stdout or stderr (`ypsrig run ... | head -1`) is not an error:
// the streams just stop printing (SIGPIPE is ignored by `ypsrig run`).
// Thread-compatible (the run's thread prints; the signal thread uses
// std::cerr directly).
#pragma once

#include <chrono>
#include <cstdint>
#include <iosfwd>
#include <map>
#include <string>

#include "ypsrig/rig/engine/sequencer.hpp"
#include "ypsrig/rig/session/run_events.hpp"

namespace ypsrig::cli {

// A duration rounded for reading: "0.4 ms", "12 ms", "3.4 s", "2 min 05 s",
// "1 h 02 min". Negative or NaN: "0 ms".
std::string format_duration(double seconds);

// Whether `fd` gets colour: a terminal, and NO_COLOR unset or empty.
bool colour_for(int fd);

// `text` in the colour of outcome `o` when `colour` (green PASS, red FAIL,
// bold red ERROR and ABORTED; yellow for a marginal PASS).
std::string paint(const std::string& text, rig::journal::Outcome o, bool marginal, bool colour);

// The display of `ypsrig run`: a RunObserver (session/run_events.hpp) on
// the run's thread. With `progress` false (--batch) it prints only what a
// batch log needs too (a resume's summary line).
class RunConsole final : public rig::RunObserver {
 public:
  explicit RunConsole(bool progress);

  // "resuming run 3 as run 4: 12 poses from the journal; ..." (stderr); the
  // run's clocks start.
  void run_started(const rig::RunStarted& e) override;
  void step_begins(const rig::StepBegins& e) override;
  // One line per step attempt, on stderr: "[3] main accuracy (measure,
  // attempt 1): PASS  station 12.4 s, wall 21 ms" (the attempt's own
  // duration, from step_begins()).
  void step_ends(const rig::engine::StepReport& s) override;
  // Progress of a step with poses, on stderr: pose k of n, the step's real
  // elapsed time and ETA (and its station time). On a terminal one line
  // rewritten in place; otherwise only the last pose's line.
  void pose_committed(const rig::PoseCommitted& e) override;
  // Station time per pose step against its lower bound (stdout).
  void step_timing(const rig::engine::StepTiming& t) override;

  // Station and wall time since run_started ("station 1 min 52 s, wall 0.4 s").
  std::string elapsed() const;

 private:
  using WallClock = std::chrono::steady_clock;
  std::string both(double station_s, double wall_s) const;
  double station_since(drivers::Nanoseconds t0) const;

  bool progress_;
  const drivers::Clock* station_ = nullptr;  // from run_started
  bool simulated_ = false;
  bool err_terminal_, err_colour_;
  drivers::Nanoseconds station_t0_{0};
  WallClock::time_point wall_t0_;
  struct Start {
    drivers::Nanoseconds station;
    WallClock::time_point wall;
  };
  std::map<std::string, Start> started_;  // by step name (groups nest)
  std::size_t steps_ = 0;
};

}  // namespace ypsrig::cli
