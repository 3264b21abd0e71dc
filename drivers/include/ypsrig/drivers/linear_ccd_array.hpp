// LinearCcdArray — a board reading N linear CCDs (one per imaging unit) in
// sync: one capture returns one line per unit, integrated over the same
// interval.
//
// Lines are RAW: ADC counts of every output element (CcdGeometry::raw_elements,
// 3694 for a TCD1304: leading dummy/shielded elements, effective pixels,
// trailing), in output order. The signal FALLS with light (SENSOR_MODEL.md);
// inverting against the shielded dark reference is the peak finder's job.
//
// Lifecycle (device.hpp): kConfigured allows set_integration_time() and the
// accessors; kActive allows capture() and begin_capture()/finish_capture().
// deactivate() stops streaming.
// Errors: kState, kInvalidArgument (integration time outside
// integration_limits(); nothing changed), kTimeout (retryable: no complete line
// set within the timeout), kProtocol (corrupted frame: CRC, length, header),
// kIo / kDisconnected, kDevice (the board reported an error).
// Thread-compatible.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include "ypsrig/drivers/clock.hpp"
#include "ypsrig/drivers/device.hpp"
#include "ypsrig/solver/unit_model.hpp"

namespace ypsrig::drivers {

using Microseconds = std::chrono::microseconds;

// Flags of one line set (bit mask).
enum LineSetFlag : std::uint32_t {
  kLineSetSaturated = 1u << 0,    // some element of some line hit the ADC or sensor saturation
  kLineSetOverrun = 1u << 1,      // the board dropped at least one set before this one
  kLineSetSequenceGap = 1u << 2,  // the host saw a sequence gap (sets lost in transport)
  kLineSetTestPattern = 1u << 3,  // lines are a board test pattern, not light
};

struct LineSet {
  std::uint64_t sequence = 0;   // board counter, +1 per integrated set; a gap = sets lost
  Nanoseconds timestamp{0};     // end of integration, in the time of the Clock the device was given
  Microseconds integration{0};  // integration time these lines were exposed for
  std::uint32_t flags = 0;      // LineSetFlag bits
  std::vector<std::vector<std::uint16_t>> lines;  // [unit][raw element], ADC counts

  bool has(LineSetFlag f) const { return (flags & f) != 0; }
};

struct IntegrationLimits {
  Microseconds min{10};  // TCD1304 electronic shutter minimum
  Microseconds max{1000000};
};

class LinearCcdArray : public Device {
 public:
  // No I/O; any state.
  virtual std::size_t unit_count() const = 0;
  virtual const solver::CcdGeometry& geometry() const = 0;  // raw layout of every line
  virtual IntegrationLimits integration_limits() const = 0;
  virtual std::uint16_t full_scale() const = 0;  // largest ADC count (e.g. 65535 or 4095)

  // kConfigured or kActive: integration time of the following captures.
  virtual Result<void> set_integration_time(Microseconds t) = 0;
  // The integration time that is set. No I/O; any state.
  virtual Microseconds integration_time() const = 0;
  // kActive: one synchronised line set whose integration STARTED after this
  // call (so an LED switched before the call is in it). Waits at most
  // `timeout` of the device's clock.
  virtual Result<LineSet> capture(Nanoseconds timeout) = 0;

  // capture() in two halves, so that the host computes while the board
  // integrates and reads out a set: begin_capture() starts one line set whose
  // integration starts after the call (the LEDs as they are then: they must
  // not change before finish_capture() returns) and returns without waiting
  // for it; finish_capture() waits for it, at most `timeout` of the device's
  // clock from begin_capture(), and returns it. In between the caller makes
  // no other call on this device. Errors: kState (begin while begun, finish
  // without begin, not kActive), then the capture's own. A failed
  // begin_capture() leaves nothing begun; finish_capture() ends what was
  // begun, whatever it returns. Implementations without overlap keep the
  // default: the whole capture() inside finish_capture().
  Result<void> begin_capture(Nanoseconds timeout);
  Result<LineSet> finish_capture();
  bool capture_begun() const { return begun_.has_value(); }

 protected:
  // Called by begin_capture()/finish_capture() after their state checks.
  virtual Result<void> on_begin_capture(Nanoseconds) { return {}; }
  virtual Result<LineSet> on_finish_capture(Nanoseconds timeout) { return capture(timeout); }

 private:
  std::optional<Nanoseconds> begun_;  // the timeout of the capture begun
};

}  // namespace ypsrig::drivers
