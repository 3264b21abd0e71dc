// The lifecycle every hardware interface shares (ros2_control-like).
//
//   kUnconfigured --configure()--> kConfigured --activate()--> kActive
//        ^                           |    ^                        |
//        +--------cleanup()----------+    +-----deactivate()-------+
//
// - kUnconfigured: constructed; no I/O has happened (constructors never touch
//   hardware). Only configure() and the const descriptive accessors are allowed.
// - kConfigured: communication is up; the device may be read (status, positions,
//   read-back) but accepts no command that changes the outside world.
// - kActive: commands allowed (a stage is enabled, LEDs may be switched, the
//   CCD board captures).
//
// Device implements the transitions once; an implementation supplies only the
// I/O of each (on_configure(), ...). A call in the wrong state returns
// ErrorCode::kState (state_error) and changes nothing, without calling on_*:
// configure() needs kUnconfigured, activate() and cleanup() kConfigured,
// deactivate() kActive. Nothing ever quietly succeeds.
//
// THE FAILURE RULE (one for every device): when on_* returns an error, that
// error is returned and
//   - configure() leaves the device kUnconfigured (on_configure releases what
//     it opened),
//   - activate() leaves it kConfigured,
//   - deactivate() STILL takes it to kConfigured: on_deactivate did its best
//     to reach the safe state (stage stopped, LEDs off, capture stopped), and
//     a device that may not be safe accepts no more commands,
//   - cleanup() leaves it kConfigured.
// cleanup() from kActive is refused (deactivate first).
//
// Thread safety: a device object is used from one thread at a time
// (thread-compatible) unless its header says otherwise.
#pragma once

#include <string>
#include <vector>

#include "ypsrig/foundation/result.hpp"

namespace ypsrig::drivers {

enum class LifecycleState { kUnconfigured, kConfigured, kActive };
const char* to_string(LifecycleState s);

class Device {
 public:
  virtual ~Device() = default;
  Device() = default;
  Device(const Device&) = delete;
  Device& operator=(const Device&) = delete;

  // A short name for errors and records, e.g. "sim stage", "modbus stage 192.0.2.10".
  virtual std::string name() const = 0;
  LifecycleState state() const { return state_; }

  // The transitions, with the state checks and the failure rule above.
  Result<void> configure();
  Result<void> activate();
  Result<void> deactivate();
  Result<void> cleanup();

  // Faults the device recovered from by itself since the last call (a late
  // reply resynchronised and re-sent, ...), one line each, oldest first, for
  // the run's log. The default has none.
  virtual std::vector<std::string> take_recovered_faults() { return {}; }

 protected:
  // The I/O of each transition, called only from the right state; state()
  // still reports the state before the transition while they run.
  virtual Result<void> on_configure() = 0;   // communication up, read only
  virtual Result<void> on_activate() = 0;    // enable commands
  virtual Result<void> on_deactivate() = 0;  // reach the safe state, even when a step fails
  virtual Result<void> on_cleanup() = 0;     // communication down

 private:
  LifecycleState state_ = LifecycleState::kUnconfigured;
};

// The kState error every implementation returns for a call in the wrong state.
Error state_error(const std::string& device, const char* call, LifecycleState actual,
                  const char* required);

}  // namespace ypsrig::drivers
