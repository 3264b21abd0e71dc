// UsbBoardEmulator — the capture board's firmware as a state machine: the
// device side of drivers/usb/PROTOCOL.md, with no libusb and no umockdev.
//
// A transport adapter (the umockdev ioctl handler in tests/usb/) feeds it the
// USB requests a host makes: control transfers on EP0 (setup packet + OUT
// data → reply or STALL), bulk IN reads on EP 0x81 (→ one frame, nothing yet,
// STALL, or no device) and CLEAR_HALT. The lines of each exposure come from a
// LineRenderer (a test pattern, or the simulated world).
//
// Time: a frame is produced when the host reads and one is due (acquiring
// state). With a Clock (the rig's SimClock, shared with the SimWorld that
// renders the lines) the board takes the exposure and readout on that clock:
// it waits the integration time, renders the lines integrated over it (ending
// then), waits the readout, and stamps the frame with the clock's time (µs) at
// the exposure start. Without a Clock it keeps a virtual device clock that
// advances by the frame period max(integration, readout) per frame and never
// waits: an emulated capture is then as fast as the transport (benchmarks).
//
// Faults are requested from the test thread and act on the next matching
// request (one-shot unless stated): see the fault setters below.
//
// Thread safety: every public member is safe to call from any thread (one
// mutex); the renderer and the clock waits run with that mutex held, on the
// thread that makes the bulk request (so a fault set meanwhile waits for the
// frame in progress).
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <mutex>
#include <span>
#include <string>
#include <vector>

#include "ypsrig/drivers/clock.hpp"
#include "ypsrig/drivers/usb/protocol.hpp"

namespace ypsrig::drivers::sim {

class SimWorld;

struct UsbBoardConfig {
  std::string serial = "YPSB-000001";  // at most 16 ASCII characters
  std::string manufacturer = "ypsrig";
  std::string product = "YPS CCD capture board";
  std::uint8_t fw_major = 1, fw_minor = 0;
  std::uint16_t fw_patch = 0;
  std::uint8_t units = 3;
  std::uint16_t elements_per_line = 3694;
  std::uint8_t adc_bits = 16;
  std::uint32_t integration_us = 10'000;      // power-up value
  std::uint32_t master_clock_hz = 2'000'000;  // power-up value
};

// What the renderer is asked to draw: one exposure of all units.
struct BoardExposure {
  std::uint32_t sequence = 0;
  std::uint64_t start_us = 0;  // device clock
  std::uint32_t integration_us = 0;
  bool on_clock = false;  // start_us is the board's Clock (else a count of frame periods)
};
// Fills `samples` (units * elements, unit 0 first) with ADC codes of the
// exposure that has just ended; returns true if the sensor saturated (the
// board also flags samples at ADC full scale itself).
using LineRenderer = std::function<bool(const BoardExposure&, std::span<std::uint16_t> samples)>;

// A deterministic pattern: a dark level with a dip (light) whose position
// moves with the unit and the sequence number, so tests can tell frames apart.
LineRenderer test_pattern_renderer(std::uint16_t elements_per_line, std::uint8_t adc_bits);
// The lines a SimWorld renders for the exposure (SimWorld::render_lines),
// unit by unit. The world must outlive the renderer; its units and raw
// elements must match the board's config.
LineRenderer sim_world_renderer(SimWorld& world);

struct UsbSetup {
  std::uint8_t request_type = 0;
  std::uint8_t request = 0;
  std::uint16_t value = 0;
  std::uint16_t index = 0;
  std::uint16_t length = 0;
};

struct UsbControlReply {
  bool stall = false;
  bool no_device = false;
  std::vector<std::uint8_t> data;  // IN data (at most setup.length bytes)
};

enum class UsbBulkStatus {
  kData,      // `data` holds one whole transfer's worth (a frame, maybe faulted)
  kNothing,   // no frame due: the host's transfer stays pending (NAK)
  kStall,     // the endpoint is halted until clear_halt()
  kNoDevice,  // the board is gone
  kOverflow,  // the host's buffer is smaller than the frame (babble)
};

struct UsbBulkReply {
  UsbBulkStatus status = UsbBulkStatus::kNothing;
  std::vector<std::uint8_t> data;
};

// What the board has done, for tests to check the host's behaviour.
struct UsbBoardCounters {
  std::uint64_t frames_sent = 0;
  std::uint64_t clear_halts = 0;
  std::uint64_t control_requests = 0;
  std::uint64_t stalls_sent = 0;
};

class UsbBoardEmulator final {
 public:
  // `clock` may be null (virtual device time, no waiting); else it must
  // outlive the board.
  UsbBoardEmulator(UsbBoardConfig config, LineRenderer renderer, Clock* clock = nullptr);

  const UsbBoardConfig& config() const { return config_; }
  usb::Identity identity() const;
  // The descriptors a USB stack would read (device + configuration with one
  // vendor interface and bulk IN EP 0x81), VID:PID from the arguments.
  std::vector<std::uint8_t> descriptors(std::uint16_t vid, std::uint16_t pid) const;

  // EP0: standard GET_DESCRIPTOR(string) and the vendor requests of PROTOCOL.md.
  UsbControlReply control(const UsbSetup& setup, std::span<const std::uint8_t> out_data);
  // One bulk IN transfer of at most `max_length` bytes on `endpoint`.
  UsbBulkReply bulk_in(std::uint8_t endpoint, std::size_t max_length);
  // CLEAR_FEATURE(ENDPOINT_HALT). False for an unknown endpoint.
  bool clear_halt(std::uint8_t endpoint);
  // The host gave up on a pending transfer (timeout or cancel).
  void bulk_cancelled(std::uint8_t endpoint);
  bool connected() const;

  // --- faults (one-shot unless stated) ---
  // The next bulk read STALLs the endpoint (stays halted until clear_halt()).
  void stall_next_read();
  // While on, no frame is sent at all (the board stops answering on EP 0x81).
  void set_unresponsive(bool on);
  // The next frame due is never sent: the host's read stays pending until the
  // host gives up; the exposure is lost (its sequence number is not used).
  void withhold_next_frame();
  // After `frames` more frames the board disconnects (0: at once); sticky.
  void disconnect_after(std::uint64_t frames);
  // The next `frames` frames have a wrong CRC.
  void corrupt_next_crc(std::uint32_t frames = 1);
  // The next frame is cut after `bytes` bytes (a short transfer).
  void truncate_next_frame(std::size_t bytes);
  // `count` frames are lost in transport before the next one (sequence gap,
  // no dropped flag: the board does not know).
  void lose_frames_in_transport(std::uint32_t count);
  // The board's FIFO overflowed: `count` frames dropped before the next one
  // (sequence gap WITH overrun + dropped flags and dropped_count).
  void drop_frames_on_board(std::uint16_t count);

  UsbBoardCounters counters() const;
  usb::BoardState state() const;

 private:
  UsbControlReply vendor(const UsbSetup& s, std::span<const std::uint8_t> out);
  UsbControlReply refuse(usb::BoardError why);
  UsbControlReply string_descriptor(std::uint8_t index, std::uint16_t max_length) const;
  std::uint64_t frame_period_us() const;
  std::uint64_t readout_us() const;

  mutable std::mutex mu_;
  UsbBoardConfig config_;
  LineRenderer renderer_;
  Clock* clock_ = nullptr;
  bool unresponsive_ = false;
  usb::BoardState state_ = usb::BoardState::kIdle;
  usb::BoardError last_error_ = usb::BoardError::kNone;
  std::uint16_t sticky_flags_ = 0;
  usb::Timing timing_;
  std::uint32_t next_sequence_ = 0;
  std::uint64_t device_time_us_ = 0;
  std::uint32_t frames_left_ = 0;  // in acquiring; 0 = free-running
  bool free_running_ = false;
  bool halted_ = false;
  bool connected_ = true;
  // faults
  bool stall_next_ = false;
  bool withhold_next_ = false;
  bool withholding_ = false;
  std::uint32_t corrupt_next_ = 0;
  std::size_t truncate_next_ = 0;
  bool truncate_armed_ = false;
  std::uint32_t lose_next_ = 0;
  std::uint16_t drop_next_ = 0;
  bool disconnect_armed_ = false;
  std::uint64_t frames_until_disconnect_ = 0;
  UsbBoardCounters counters_;
  std::vector<std::uint16_t> samples_;
};

}  // namespace ypsrig::drivers::sim
