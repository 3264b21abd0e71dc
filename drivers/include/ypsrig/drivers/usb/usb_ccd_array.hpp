// UsbCcdArray — LinearCcdArray on the USB capture board (drivers/usb/PROTOCOL.md),
// through UsbLink (libusb). It has no idea whether the board is real or
// emulated.
//
// Lifecycle (device.hpp):
//   configure()  opens the board (VID:PID, serial), IDENTIFY, checks the
//                protocol version and that units / elements match the
//                expected geometry, STOPs any acquisition and sets the timing.
//   activate()   allows capture().
//   deactivate() STOPs the board (and a stream); cleanup() closes the link.
// capture() = ARM(1), TRIGGER, read one frame (so its integration starts after
// the call), then check it:
//   - a STALL on the frame endpoint: clear the halt and read again
//     (at most `max_stall_retries`);
//   - a short, malformed or CRC-failing frame: discard it (never a line from
//     it), count it, and take a fresh exposure (at most `max_frame_retries`;
//     then kProtocol, retryable);
//   - no frame in time: STOP (resynchronise) and kTimeout (retryable);
//   - a sequence step larger than 1 + the frames this capture discarded +
//     the frames the board says it dropped: the set is used (it passed its
//     checks) and flagged kLineSetSequenceGap, counted in stats().frames_lost;
//     board-side drops (overrun / dropped flags) give kLineSetOverrun;
//   - ARM refused (board still acquiring after an aborted capture): STOP and
//     ARM once more; any other failure but a disconnect STOPs the board;
//   - disconnect: kDisconnected (not retryable), and every later call
//     reports it until cleanup() + configure().
// Timestamps: LineSet::timestamp is on the injected Clock: the frame's
// device time (start of exposure) plus the host-minus-device clock offset
// plus the integration time (end of integration), never later than the time
// the frame was received. The offset is the tightest lower bound seen since
// configure(): an exposure starts after the TRIGGER (or the stream start)
// that asked for it, so offset >= host time before that command - the
// frame's device time, for every frame; the largest such bound is kept. A
// late-handled trigger (a loaded host or board) thus never makes a frame's
// stamp early, and the first quick one fixes the offset to within its
// latency. A device clock that goes back (a board reset) restarts it.
// Thread-compatible (one thread at a time), like UsbLink.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "ypsrig/drivers/linear_ccd_array.hpp"
#include "ypsrig/drivers/usb/usb_link.hpp"

namespace ypsrig::drivers {

struct UsbCcdArrayOptions {
  usb::UsbLinkOptions link;
  solver::CcdGeometry geometry = solver::CcdGeometry::tcd1304();  // per unit; must match IDENTIFY
  std::size_t expected_units = 3;
  std::uint32_t master_clock_hz = 2'000'000;
  Microseconds integration{std::chrono::milliseconds(5)};  // until set_integration_time()
  std::chrono::milliseconds control_timeout{200};
  int max_stall_retries = 2;
  int max_frame_retries = 2;
  int stream_transfers = 4;  // in flight while streaming (start_stream)
};

// What the driver saw since configure(), for records and tests.
struct UsbCaptureStats {
  std::uint64_t sets_delivered = 0;
  std::uint64_t frames_discarded = 0;  // failed a check (sum of the next three)
  std::uint64_t crc_errors = 0;
  std::uint64_t short_frames = 0;
  std::uint64_t malformed_frames = 0;         // long, bad magic / version / header / geometry
  std::uint64_t frames_lost = 0;              // lost in transport: sequence numbers never seen
  std::uint64_t frames_dropped_by_board = 0;  // the board's FIFO overflowed (dropped_count)
  std::uint64_t stalls_cleared = 0;
  std::uint64_t timeouts = 0;
};

class UsbCcdArray final : public LinearCcdArray {
 public:
  // No I/O. `clock` stamps the line sets and must outlive the device.
  UsbCcdArray(UsbCcdArrayOptions options, Clock& clock);
  ~UsbCcdArray() override;

  std::string name() const override;

  std::size_t unit_count() const override { return options_.expected_units; }
  const solver::CcdGeometry& geometry() const override { return options_.geometry; }
  // 10 us (TCD1304 shutter minimum) .. 1 s.
  IntegrationLimits integration_limits() const override;
  // 2^adc_bits - 1 from IDENTIFY; 65535 (a 16-bit board) until configured.
  std::uint16_t full_scale() const override;
  Result<void> set_integration_time(Microseconds t) override;
  Microseconds integration_time() const override { return integration_; }
  // begin_capture() (TRIGGER) + finish_capture() (the frame): the board
  // exposes and sends while the host computes.
  Result<LineSet> capture(Nanoseconds timeout) override;

  // Free-running acquisition (kActive): the board exposes back to back and
  // `stream_transfers` bulk transfers stay in flight. next() returns the sets
  // in order, with the same checks as capture() (a defective frame is skipped
  // and counted; a gap is flagged; a STALL is cleared and the stream
  // restarted, at most max_stall_retries times per call). capture() is refused (kState) while
  // streaming; stop_stream() returns the board to idle.
  Result<void> start_stream();
  Result<LineSet> next(Nanoseconds timeout);
  Result<void> stop_stream();
  bool streaming() const { return streaming_; }

  const usb::Identity& identity() const { return identity_; }  // valid once configured
  UsbCaptureStats stats() const { return stats_; }

 private:
  Result<void> on_configure() override;
  Result<void> on_activate() override;
  Result<void> on_deactivate() override;
  Result<void> on_cleanup() override;
  Result<void> on_begin_capture(Nanoseconds timeout) override;
  Result<LineSet> on_finish_capture(Nanoseconds timeout) override;
  Result<void> trigger();
  Result<void> vendor_out(usb::Request r, std::uint16_t value, std::span<const std::uint8_t> data);
  Result<std::vector<std::uint8_t>> vendor_in(usb::Request r, std::size_t length);
  Result<void> send_timing(Microseconds t);
  Result<void> arm(std::uint16_t frames);
  Result<void> require(LifecycleState s, const char* call) const;
  Result<void> require_link(const char* call) const;
  // Checks one received frame; on success fills `set` (sequence accounting
  // uses `discarded_before`, the frames this capture discarded before it).
  Result<LineSet> accept(std::span<const std::uint8_t> frame, std::uint64_t discarded_before);
  void count_defect(const Error& e);
  Error with_device(Error e) const;

  UsbCcdArrayOptions options_;
  Clock& clock_;
  std::unique_ptr<usb::UsbLink> link_;
  Microseconds integration_;
  usb::Identity identity_;
  usb::FrameGeometry frame_geometry_;
  std::vector<std::uint8_t> buffer_;         // capture(): one transfer
  std::vector<std::uint8_t> stream_buffer_;  // next(): the latest stream transfer
  std::vector<std::uint16_t> samples_;
  bool have_sequence_ = false;
  std::uint64_t last_sequence_ = 0;  // 64-bit unwrapped board counter
  Nanoseconds trigger_time_{0};
  // Host-minus-device clock offset (see Timestamps), unset until a frame.
  std::optional<Nanoseconds> clock_offset_;
  std::uint64_t last_ts_us_ = 0;
  bool streaming_ = false;
  UsbCaptureStats stats_;
};

}  // namespace ypsrig::drivers
