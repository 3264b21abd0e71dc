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
// A call in the wrong state returns ErrorCode::kState and changes nothing;
// nothing ever quietly succeeds. configure() on a configured device, and
// activate() on an active one, also return kState. A failed configure()
// leaves the device kUnconfigured; a failed activate() leaves it kConfigured.
// deactivate() brings the device to a safe state first (stage stopped, LEDs
// off). cleanup() from kActive is refused (deactivate first).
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
  virtual LifecycleState state() const = 0;

  virtual Result<void> configure() = 0;
  virtual Result<void> activate() = 0;
  virtual Result<void> deactivate() = 0;
  virtual Result<void> cleanup() = 0;

  // Faults the device recovered from by itself since the last call (a late
  // reply resynchronised and re-sent, ...), one line each, oldest first, for
  // the run's log. The default has none.
  virtual std::vector<std::string> take_recovered_faults() { return {}; }
};

// The kState error every implementation returns for a call in the wrong state.
Error state_error(const std::string& device, const char* call, LifecycleState actual,
                  const char* required);

}  // namespace ypsrig::drivers
