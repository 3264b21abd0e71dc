// UsbLink — the only code in ypsrig that calls libusb. It opens one USB device
// by VID:PID (and serial number), claims one interface, and moves bytes:
// control transfers, synchronous bulk reads and an asynchronous bulk stream
// with several transfers in flight. It knows nothing about the board's
// protocol (that is UsbCcdArray's job).
//
// Errors (every call returns Result; the code is the contract):
//   kTimeout      retryable   — no answer within the timeout
//   kDevice       retryable   — the endpoint STALLed (LIBUSB_ERROR_PIPE /
//                               LIBUSB_TRANSFER_STALL); clear_halt() it
//   kDisconnected not retryable — the device is gone (LIBUSB_ERROR_NO_DEVICE);
//                               from then on every call fails the same way
//                               without touching libusb
//   kProtocol     not retryable — the device sent more than the buffer (overflow)
//   kIo           otherwise (open failures: not found, access, busy, ...)
// Error::where names the endpoint ("ep 0x81", "ep0 request 0x01") or "open".
//
// Lifecycle: open() returns a ready link (interface claimed) or an error,
// never a half-open object; the destructor stops any stream, releases the
// interface and closes the device.
//
// Threads: libusb events are handled only inside the calls below, in the
// caller's thread; no background thread. Thread-compatible: use one link
// from one thread at a time.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "ypsrig/drivers/usb/protocol.hpp"
#include "ypsrig/foundation/result.hpp"

namespace ypsrig::drivers::usb {

using Milliseconds = std::chrono::milliseconds;

struct UsbLinkOptions {
  std::uint16_t vid = kDefaultVid;
  std::uint16_t pid = kDefaultPid;
  std::string serial;  // iSerialNumber to match; empty: the first device with VID:PID
  std::uint8_t interface_number = kInterface;
  std::string device_name = "ccd board";  // Error::device of every error
};

struct UsbStreamStats {
  std::uint64_t completed = 0;  // transfers that came back with data
  int max_in_flight = 0;        // most transfers submitted at the same time
};

class UsbLink final {
 public:
  // Finds, opens and claims. kIo when no device matches (message lists what
  // was seen), the device cannot be opened or the interface is busy.
  static Result<std::unique_ptr<UsbLink>> open(const UsbLinkOptions& options);
  ~UsbLink();
  UsbLink(const UsbLink&) = delete;
  UsbLink& operator=(const UsbLink&) = delete;

  const std::string& serial() const;  // the device's iSerialNumber ("" if none)
  const UsbLinkOptions& options() const;
  bool disconnected() const;

  // Control transfer on EP0 with data stage IN: returns the bytes received
  // (<= data.size()). `request_type` must have the IN bit (0x80) set.
  Result<std::size_t> control_in(std::uint8_t request_type, std::uint8_t request,
                                 std::uint16_t value, std::uint16_t index,
                                 std::span<std::uint8_t> data, Milliseconds timeout);
  // Control transfer with data stage OUT (or none). All bytes or an error.
  Result<void> control_out(std::uint8_t request_type, std::uint8_t request, std::uint16_t value,
                           std::uint16_t index, std::span<const std::uint8_t> data,
                           Milliseconds timeout);

  // One synchronous bulk IN transfer: the number of bytes received. A timeout
  // discards the transfer (any partial data is dropped and reported as kTimeout).
  Result<std::size_t> bulk_in(std::uint8_t endpoint, std::span<std::uint8_t> data,
                              Milliseconds timeout);
  // CLEAR_FEATURE(ENDPOINT_HALT) on `endpoint`.
  Result<void> clear_halt(std::uint8_t endpoint);

  // Starts `in_flight` (>= 1) bulk IN transfers of `transfer_bytes` each on
  // `endpoint`; each is resubmitted as soon as its data has been taken by
  // read_stream(), so up to `in_flight` stay queued at the device. kState if a
  // stream is already running.
  Result<void> start_stream(std::uint8_t endpoint, std::size_t transfer_bytes, int in_flight);
  // The next completed transfer's bytes, in completion order, into `out`
  // (resized). kTimeout (retryable) if none completes within `timeout`; a
  // failed transfer (stall, disconnect) ends the stream and returns its error.
  Result<std::size_t> read_stream(std::vector<std::uint8_t>& out, Milliseconds timeout);
  // Cancels every transfer and waits (bounded) until libusb gave them back.
  // Safe to call when no stream runs.
  void stop_stream();
  bool streaming() const;
  UsbStreamStats stream_stats() const;

  struct Impl;

 private:
  explicit UsbLink(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ypsrig::drivers::usb
