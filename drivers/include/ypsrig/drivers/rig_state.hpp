// RigStateSnapshots — optional: a rig whose whole device state can be taken
// as an opaque token and given back later, possibly to a new process, so that
// a run resumed after a crash continues exactly where it stopped.
//
// Only a rig that can know its whole state offers it: the simulated rig (the
// world's motion, LEDs, faults and noise-stream counters, and its clock).
// Real hardware does not: its state is in the hardware, and a resumed run
// re-establishes it the ordinary way (homing, moving to the next pose). Code
// that uses it asks for it where the rig is built (rig_factory.hpp) and
// treats "none" as the normal case.
//
// Tokens are opaque, versioned bytes (the format belongs to the
// implementation); store them as they are (the journal keeps one per pose).
// A token is meant for the rig that produced it (same configuration);
// restore refuses any other with kInvalidArgument and leaves the state
// unchanged. Thread safety: as the devices of the rig (the sim world is
// thread-safe); do not restore while another thread drives the devices.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "ypsrig/foundation/result.hpp"

namespace ypsrig::drivers {

class RigStateSnapshots {
 public:
  virtual ~RigStateSnapshots() = default;
  // The rig's state now. Does not change it (no I/O, no motion).
  virtual Result<std::vector<std::uint8_t>> save_state() = 0;
  // Re-establishes the state `token` was taken in; the rig then behaves as it
  // did right after save_state() returned.
  virtual Result<void> restore_state(std::span<const std::uint8_t> token) = 0;
};

}  // namespace ypsrig::drivers
