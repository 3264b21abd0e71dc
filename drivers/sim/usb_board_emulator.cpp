#include "ypsrig/drivers/sim/usb_board_emulator.hpp"

#include "ypsrig/drivers/sim/sim_world.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include "ypsrig/foundation/little_endian.hpp"

namespace ypsrig::drivers::sim {
namespace {

using usb::BoardError;
using usb::BoardState;
using usb::Request;

constexpr std::uint8_t kGetDescriptor = 0x06;
constexpr std::uint8_t kStringDescriptor = 0x03;

void put16(std::vector<std::uint8_t>& v, std::uint16_t x) {
  little_endian::append(v, x);
}

}  // namespace

LineRenderer test_pattern_renderer(std::uint16_t elements_per_line, std::uint8_t adc_bits) {
  const auto full = static_cast<double>((1u << adc_bits) - 1u);
  return [elements_per_line, full](const BoardExposure& e, std::span<std::uint16_t> samples) {
    const std::size_t units = samples.size() / elements_per_line;
    for (std::size_t u = 0; u < units; ++u) {
      // A Gaussian dip (the signal falls with light) at a position that moves
      // with the unit and the sequence number.
      const double centre =
          200.0 + 37.0 * static_cast<double>(u) + static_cast<double>((e.sequence * 13u) % 3000u);
      for (std::size_t i = 0; i < elements_per_line; ++i) {
        const double d = (static_cast<double>(i) - centre) / 6.0;
        const double v = full * (0.8 - 0.6 * std::exp(-0.5 * d * d));
        samples[u * elements_per_line + i] = static_cast<std::uint16_t>(std::lround(v));
      }
    }
    return false;
  };
}

LineRenderer sim_world_renderer(SimWorld& world) {
  return [&world](const BoardExposure& e, std::span<std::uint16_t> samples) {
    // On the board's clock (the world's, as every user of this renderer
    // gives it), the scene of the exposure itself: the handler thread may
    // render it late, and a moving stage would have moved on.
    const Microseconds integration(e.integration_us);
    const RenderedLines r =
        e.on_clock ? world.render_lines(integration, Microseconds(e.start_us) + integration)
                   : world.render_lines(integration);
    std::size_t at = 0;
    for (const auto& line : r.lines) {
      const std::size_t n = std::min(line.size(), samples.size() - at);
      std::copy_n(line.begin(), n, samples.begin() + static_cast<std::ptrdiff_t>(at));
      at += n;
    }
    return r.saturated;
  };
}

UsbBoardEmulator::UsbBoardEmulator(UsbBoardConfig config, LineRenderer renderer, Clock* clock)
    : config_(std::move(config)), renderer_(std::move(renderer)), clock_(clock) {
  timing_ = {config_.integration_us, config_.master_clock_hz};
  samples_.resize(std::size_t{config_.units} * config_.elements_per_line);
}

usb::Identity UsbBoardEmulator::identity() const {
  usb::Identity id;
  id.fw_major = config_.fw_major;
  id.fw_minor = config_.fw_minor;
  id.fw_patch = config_.fw_patch;
  id.units = config_.units;
  id.adc_bits = config_.adc_bits;
  id.elements_per_line = config_.elements_per_line;
  id.header_bytes = usb::kHeaderBytes;
  id.frame_bytes = static_cast<std::uint32_t>(
      usb::FrameGeometry{config_.units, config_.elements_per_line, usb::kHeaderBytes}
          .frame_bytes());
  id.serial = config_.serial.substr(0, usb::kSerialBytes);
  return id;
}

std::vector<std::uint8_t> UsbBoardEmulator::descriptors(std::uint16_t vid,
                                                        std::uint16_t pid) const {
  std::vector<std::uint8_t> d{18, 1};
  put16(d, 0x0200);                  // bcdUSB 2.0
  d.insert(d.end(), {0, 0, 0, 64});  // class per interface, EP0 max packet 64
  put16(d, vid);
  put16(d, pid);
  put16(d, static_cast<std::uint16_t>(config_.fw_major << 8 | config_.fw_minor));
  d.insert(d.end(), {1, 2, 3, 1});  // iManufacturer, iProduct, iSerialNumber, 1 configuration
  // Configuration: one interface, self-powered, 100 mA.
  d.insert(d.end(), {9, 2, 25, 0, 1, 1, 0, 0xC0, 50});
  // Interface 0: vendor class, one endpoint.
  d.insert(d.end(), {9, 4, usb::kInterface, 0, 1, 0xFF, 0, 0, 0});
  // EP 0x81 bulk IN, 512-byte packets.
  d.insert(d.end(), {7, 5, usb::kFrameEndpoint, 2});
  put16(d, static_cast<std::uint16_t>(usb::kMaxPacket));
  d.push_back(0);
  return d;
}

UsbControlReply UsbBoardEmulator::string_descriptor(std::uint8_t index,
                                                    std::uint16_t max_length) const {
  UsbControlReply r;
  std::string text;
  switch (index) {
    case 0:  // language list: en-US
      r.data = {4, kStringDescriptor, 0x09, 0x04};
      break;
    case 1:
      text = config_.manufacturer;
      break;
    case 2:
      text = config_.product;
      break;
    case 3:
      text = config_.serial.substr(0, usb::kSerialBytes);
      break;
    default:
      r.stall = true;
      return r;
  }
  if (index != 0) {
    r.data = {static_cast<std::uint8_t>(2 + 2 * text.size()), kStringDescriptor};
    for (char c : text) put16(r.data, static_cast<std::uint8_t>(c));  // UTF-16LE of ASCII
  }
  if (r.data.size() > max_length) r.data.resize(max_length);
  return r;
}

UsbControlReply UsbBoardEmulator::refuse(BoardError why) {
  last_error_ = why;
  ++counters_.stalls_sent;
  UsbControlReply r;
  r.stall = true;
  return r;
}

std::uint64_t UsbBoardEmulator::readout_us() const {
  // Readout of one line: 4 master clocks per element (TCD1304 data rate fM/4).
  return 4ull * config_.elements_per_line * 1'000'000ull /
         std::max<std::uint32_t>(timing_.master_clock_hz, 1);
}

std::uint64_t UsbBoardEmulator::frame_period_us() const {
  return std::max<std::uint64_t>(timing_.integration_us, readout_us());
}

UsbControlReply UsbBoardEmulator::control(const UsbSetup& s, std::span<const std::uint8_t> out) {
  std::lock_guard lock(mu_);
  ++counters_.control_requests;
  if (!connected_) {
    UsbControlReply r;
    r.no_device = true;
    return r;
  }
  if (s.request_type == 0x80 && s.request == kGetDescriptor &&
      (s.value >> 8) == kStringDescriptor) {
    return string_descriptor(static_cast<std::uint8_t>(s.value & 0xFF), s.length);
  }
  if (s.request_type == usb::kRequestTypeIn || s.request_type == usb::kRequestTypeOut) {
    return vendor(s, out);
  }
  UsbControlReply r;
  r.stall = true;  // standard requests other than strings are the USB stack's, not ours
  return r;
}

UsbControlReply UsbBoardEmulator::vendor(const UsbSetup& s, std::span<const std::uint8_t> out) {
  const bool in = s.request_type == usb::kRequestTypeIn;
  if (s.index != usb::kInterface) return refuse(BoardError::kOutOfRange);
  UsbControlReply ok;
  switch (static_cast<Request>(s.request)) {
    case Request::kIdentify: {
      if (!in || s.length < usb::kIdentityBytes) return refuse(BoardError::kBadLength);
      const auto b = usb::encode_identity(identity());
      ok.data.assign(b.begin(), b.end());
      return ok;
    }
    case Request::kGetStatus: {
      if (!in || s.length < usb::kStatusBytes) return refuse(BoardError::kBadLength);
      usb::Status st{state_,
                     last_error_,
                     sticky_flags_,
                     next_sequence_,
                     timing_.integration_us,
                     timing_.master_clock_hz};
      const auto b = usb::encode_status(st);
      ok.data.assign(b.begin(), b.end());
      last_error_ = BoardError::kNone;
      sticky_flags_ = 0;
      return ok;
    }
    case Request::kSetTiming: {
      if (in || out.size() != usb::kTimingBytes) return refuse(BoardError::kBadLength);
      if (state_ != BoardState::kIdle) return refuse(BoardError::kWrongState);
      const auto t = usb::decode_timing(out);
      if (!t) return refuse(BoardError::kBadLength);
      if (t->integration_us < usb::kMinIntegrationUs ||
          t->integration_us > usb::kMaxIntegrationUs ||
          t->master_clock_hz < usb::kMinMasterClockHz ||
          t->master_clock_hz > usb::kMaxMasterClockHz) {
        return refuse(BoardError::kOutOfRange);
      }
      timing_ = *t;
      return ok;
    }
    case Request::kArm:
      if (in || !out.empty()) return refuse(BoardError::kBadLength);
      if (state_ != BoardState::kIdle) return refuse(BoardError::kWrongState);
      state_ = BoardState::kArmed;
      free_running_ = s.value == 0;
      frames_left_ = s.value;
      return ok;
    case Request::kTrigger:
      if (in || !out.empty()) return refuse(BoardError::kBadLength);
      if (state_ != BoardState::kArmed) return refuse(BoardError::kWrongState);
      state_ = BoardState::kAcquiring;
      return ok;
    case Request::kStop:
      if (in || !out.empty()) return refuse(BoardError::kBadLength);
      state_ = BoardState::kIdle;
      frames_left_ = 0;
      free_running_ = false;
      withholding_ = false;
      return ok;
  }
  return refuse(BoardError::kUnknownRequest);
}

UsbBulkReply UsbBoardEmulator::bulk_in(std::uint8_t endpoint, std::size_t max_length) {
  std::lock_guard lock(mu_);
  UsbBulkReply r;
  if (!connected_) {
    r.status = UsbBulkStatus::kNoDevice;
    return r;
  }
  if (endpoint != usb::kFrameEndpoint) {
    r.status = UsbBulkStatus::kStall;
    return r;
  }
  if (halted_) {
    r.status = UsbBulkStatus::kStall;
    return r;
  }
  if (stall_next_) {
    stall_next_ = false;
    halted_ = true;
    ++counters_.stalls_sent;
    r.status = UsbBulkStatus::kStall;
    return r;
  }
  if (state_ != BoardState::kAcquiring || withholding_ || unresponsive_) return r;  // NAK
  if (withhold_next_) {
    withhold_next_ = false;
    withholding_ = true;  // until the host gives up on this transfer
    return r;
  }
  const usb::FrameGeometry g{config_.units, config_.elements_per_line, usb::kHeaderBytes};
  if (max_length < g.frame_bytes()) {
    r.status = UsbBulkStatus::kOverflow;
    return r;
  }

  usb::FrameHeader h;
  if (drop_next_ > 0) {
    // Exposures the FIFO had no room for: they took device time and numbers.
    h.flags |= usb::kFrameOverrun | usb::kFrameDropped;
    h.dropped_count = drop_next_;
    sticky_flags_ |= usb::kFrameOverrun | usb::kFrameDropped;
    next_sequence_ += drop_next_;
    device_time_us_ += frame_period_us() * drop_next_;
    drop_next_ = 0;
  }
  if (lose_next_ > 0) {
    // Frames the board sent but the host never got (transport loss).
    next_sequence_ += lose_next_;
    device_time_us_ += frame_period_us() * lose_next_;
    counters_.frames_sent += lose_next_;
    lose_next_ = 0;
  }
  if (clock_ != nullptr) {
    device_time_us_ = static_cast<std::uint64_t>(
        std::chrono::duration_cast<std::chrono::microseconds>(clock_->now()).count());
    clock_->sleep_for(std::chrono::microseconds(timing_.integration_us));
  }
  const BoardExposure e{next_sequence_, device_time_us_, timing_.integration_us, clock_ != nullptr};
  bool saturated = renderer_(e, samples_);
  if (clock_ != nullptr) {
    // The readout follows the exposure; the frame leaves when it is complete.
    clock_->sleep_for(std::chrono::microseconds(readout_us()));
  }
  const auto full = static_cast<std::uint16_t>((1u << config_.adc_bits) - 1u);
  saturated = saturated || std::any_of(samples_.begin(), samples_.end(),
                                       [full](std::uint16_t v) { return v >= full; });
  if (saturated) {
    h.flags |= usb::kFrameSaturated;
    sticky_flags_ |= usb::kFrameSaturated;
  }
  h.sequence = next_sequence_++;
  h.timestamp_us = device_time_us_;
  h.integration_us = timing_.integration_us;
  h.units = config_.units;
  h.elements_per_line = config_.elements_per_line;
  device_time_us_ += frame_period_us();
  r.data = usb::encode_frame(h, samples_);
  r.status = UsbBulkStatus::kData;

  if (corrupt_next_ > 0) {
    --corrupt_next_;
    r.data.back() ^= 0xA5;
  }
  if (truncate_armed_) {
    truncate_armed_ = false;
    r.data.resize(std::min(truncate_next_, r.data.size()));
  }
  ++counters_.frames_sent;
  if (!free_running_ && --frames_left_ == 0) state_ = BoardState::kIdle;
  if (disconnect_armed_ && frames_until_disconnect_ > 0 && --frames_until_disconnect_ == 0) {
    connected_ = false;  // this frame still went out; nothing after it
  }
  return r;
}

bool UsbBoardEmulator::clear_halt(std::uint8_t endpoint) {
  std::lock_guard lock(mu_);
  if (endpoint != usb::kFrameEndpoint) return false;
  halted_ = false;
  ++counters_.clear_halts;
  return true;
}

void UsbBoardEmulator::bulk_cancelled(std::uint8_t endpoint) {
  std::lock_guard lock(mu_);
  if (endpoint == usb::kFrameEndpoint) withholding_ = false;
}

bool UsbBoardEmulator::connected() const {
  std::lock_guard lock(mu_);
  return connected_;
}

void UsbBoardEmulator::stall_next_read() {
  std::lock_guard lock(mu_);
  stall_next_ = true;
}
void UsbBoardEmulator::set_unresponsive(bool on) {
  std::lock_guard lock(mu_);
  unresponsive_ = on;
}
void UsbBoardEmulator::withhold_next_frame() {
  std::lock_guard lock(mu_);
  withhold_next_ = true;
}
void UsbBoardEmulator::disconnect_after(std::uint64_t frames) {
  std::lock_guard lock(mu_);
  if (frames == 0) {
    connected_ = false;
    return;
  }
  disconnect_armed_ = true;
  frames_until_disconnect_ = frames;
}
void UsbBoardEmulator::corrupt_next_crc(std::uint32_t frames) {
  std::lock_guard lock(mu_);
  corrupt_next_ += frames;
}
void UsbBoardEmulator::truncate_next_frame(std::size_t bytes) {
  std::lock_guard lock(mu_);
  truncate_armed_ = true;
  truncate_next_ = bytes;
}
void UsbBoardEmulator::lose_frames_in_transport(std::uint32_t count) {
  std::lock_guard lock(mu_);
  lose_next_ += count;
}
void UsbBoardEmulator::drop_frames_on_board(std::uint16_t count) {
  std::lock_guard lock(mu_);
  drop_next_ = static_cast<std::uint16_t>(std::min<unsigned>(drop_next_ + count, 0xFFFFu));
}

UsbBoardCounters UsbBoardEmulator::counters() const {
  std::lock_guard lock(mu_);
  return counters_;
}

BoardState UsbBoardEmulator::state() const {
  std::lock_guard lock(mu_);
  return state_;
}

}  // namespace ypsrig::drivers::sim
