// LedBank — the rig's LEDs, lit one at a time.
//
// LEDs are addressed by index 0..size()-1, in the order of the rig file; the
// names are for messages and records (the interface is not keyed by strings).
// Positions are not the bank's business: they come from the rig file.
//
// Lifecycle (device.hpp): kConfigured allows read_states() only; kActive allows
// switching. deactivate() switches every LED off first.
// Read-back reports the commanded outputs as the device reads them (coils):
// a dead LED still reads "on" — only the CCD can tell.
// Errors: kState, kInvalidArgument (index out of range; nothing switched),
// kTimeout (retryable), kIo / kProtocol / kDisconnected, kDevice.
// Thread-compatible.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "ypsrig/drivers/device.hpp"

namespace ypsrig::drivers {

class LedBank : public Device {
 public:
  // No I/O; any state.
  virtual std::size_t size() const = 0;
  virtual const std::vector<std::string>& led_names() const = 0;

  // kActive: LED `index` on and every other LED off, as one operation where
  // the device allows (otherwise: others off first, then this one on).
  virtual Result<void> set_only(std::size_t index) = 0;
  // kActive: every LED off.
  virtual Result<void> all_off() = 0;
  // kConfigured or kActive: the output state of every LED (true = on), size().
  virtual Result<std::vector<bool>> read_states() = 0;
};

}  // namespace ypsrig::drivers
