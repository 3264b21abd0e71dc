#include "ypsrig/rig/session/stop_signals.hpp"

#include <pthread.h>

#include <cstdlib>
#include <cstring>
#include <iostream>

namespace ypsrig::rig {

std::string StopSignals::name(int signal) {
  const char* abbrev = sigabbrev_np(signal);
  return abbrev ? std::string("SIG") + abbrev : "signal " + std::to_string(signal);
}

StopSignals::StopSignals(engine::RunControl& control, int early_exit_code)
    : StopSignals([&control] { control.request_terminate(); },
                  [&control] { control.request_abort(); }, early_exit_code) {}

StopSignals::StopSignals(std::function<void()> terminate, std::function<void()> abort,
                         int early_exit_code) {
  sigemptyset(&set_);
  // SIGUSR1 only ends the thread (the destructor sends it).
  for (int s : {SIGINT, SIGTERM, SIGHUP, SIGQUIT, SIGUSR1}) sigaddset(&set_, s);
  pthread_sigmask(SIG_BLOCK, &set_, &old_);
  thread_ = std::thread(
      [this, terminate = std::move(terminate), abort = std::move(abort), early_exit_code] {
        for (int presses = 0;;) {
          int sig = 0;
          if (sigwait(&set_, &sig) != 0 || sig == SIGUSR1) return;
          // Held across _Exit: recording() cannot return while an early exit runs.
          std::lock_guard lock(mutex_);
          if (!recording_) {
            std::cerr << "\nypsrig: " << name(sig)
                      << ": stopped before the run started; nothing was recorded\n";
            std::_Exit(early_exit_code);
          }
          if (++presses == 1) {
            std::cerr << "\nypsrig: " << name(sig)
                      << ": stopping after the current operation (teardown runs); again to abort\n";
            terminate();
          } else {
            std::cerr << "\nypsrig: " << name(sig) << ": aborting\n";
            abort();
          }
        }
      });
}

StopSignals::~StopSignals() {
  pthread_kill(thread_.native_handle(), SIGUSR1);
  thread_.join();
  pthread_sigmask(SIG_SETMASK, &old_, nullptr);
}

void StopSignals::recording() {
  std::lock_guard lock(mutex_);
  recording_ = true;
}

}  // namespace ypsrig::rig
