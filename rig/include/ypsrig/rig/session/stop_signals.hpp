// Stop requests by POSIX signal for a run in a process: SIGINT (Ctrl-C),
// SIGTERM, SIGHUP (the operator's terminal hung up) and SIGQUIT (Ctrl-\)
// alike. Once: terminate (the current step stops, teardown runs, the run is
// recorded ABORTED); twice: abort (straight to the safe state, no teardown).
// Until recording() nothing exists on disk and no device is up (validation,
// planning, the identity prompts), so a stop then ends the process at once
// with `early_exit_code`, nothing created, however long a check would still
// take (pass recording() as RunHooks::recording to RunSession::open).
//
// The signals are blocked in the constructing thread (create it before any
// other thread, so all threads inherit the mask) and taken by a thread of
// its own with sigwait: no handler, no global state. Each stop prints one
// line on stderr ("ypsrig: SIGINT: stopping after the current operation
// ..."). The destructor ends the thread and restores the signal mask. One
// StopSignals per process at a time.
#pragma once

#include <signal.h>

#include <functional>
#include <mutex>
#include <string>
#include <thread>

#include "ypsrig/rig/engine/sequencer.hpp"

namespace ypsrig::rig {

class StopSignals {
 public:
  // `terminate` / `abort` are called on the signal thread (thread-safe
  // targets: RunControl, RunSession::request_terminate / request_abort).
  StopSignals(std::function<void()> terminate, std::function<void()> abort, int early_exit_code);
  // The common case: stop requests go to `control`.
  StopSignals(engine::RunControl& control, int early_exit_code);
  ~StopSignals();
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;

  // From here on the run is being recorded: a stop is the run's to honour.
  // Thread-safe; returns after any early exit in progress would have happened.
  void recording();

  // "SIGINT", "SIGTERM", ... (glibc's abbreviation).
  static std::string name(int signal);

 private:
  sigset_t set_{}, old_{};
  std::mutex mutex_;
  bool recording_ = false;  // guarded by mutex_
  std::thread thread_;
};

}  // namespace ypsrig::rig
