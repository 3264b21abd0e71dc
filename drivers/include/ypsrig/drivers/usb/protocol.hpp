// The capture board's USB protocol, version 1 (drivers/usb/PROTOCOL.md): its
// constants and the codec of its control payloads and bulk frames, shared by
// the host driver (UsbCcdArray) and the device-side emulator.
//
// Pure functions over byte spans, no I/O; thread-safe. Every multi-byte field
// is little-endian on the wire, independent of the host's byte order.
// Decoding never trusts the input: any length, magic, version, geometry or CRC
// mismatch is a typed FrameDefect (check_frame) or a kProtocol Error naming the
// defect (decode_frame); garbage never reads out of bounds.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "ypsrig/foundation/result.hpp"

namespace ypsrig::drivers::usb {

inline constexpr std::uint16_t kDefaultVid = 0x1d50;
inline constexpr std::uint16_t kDefaultPid = 0x6130;
inline constexpr std::uint16_t kProtocolVersion = 1;
inline constexpr std::uint8_t kInterface = 0;
inline constexpr std::uint8_t kFrameEndpoint = 0x81;  // bulk IN
inline constexpr std::size_t kMaxPacket = 512;        // high-speed bulk

// bmRequestType of vendor requests addressed to the interface.
inline constexpr std::uint8_t kRequestTypeIn = 0xC1;
inline constexpr std::uint8_t kRequestTypeOut = 0x41;

enum class Request : std::uint8_t {
  kIdentify = 0x01,
  kSetTiming = 0x02,
  kArm = 0x03,
  kTrigger = 0x04,
  kStop = 0x05,
  kGetStatus = 0x06,
};

enum class BoardState : std::uint8_t { kIdle = 0, kArmed = 1, kAcquiring = 2 };

enum class BoardError : std::uint8_t {
  kNone = 0,
  kUnknownRequest = 1,
  kBadLength = 2,
  kOutOfRange = 3,
  kWrongState = 4,
};
const char* to_string(BoardError e);

// Frame flag bits (header offset 24) and GET_STATUS sticky flags.
enum FrameFlag : std::uint16_t {
  kFrameSaturated = 1u << 0,
  kFrameOverrun = 1u << 1,
  kFrameDropped = 1u << 2,
};

inline constexpr std::uint32_t kFrameMagic = 0x46535059;  // "YPSF" little-endian
inline constexpr std::size_t kHeaderBytes = 32;
inline constexpr std::size_t kCrcBytes = 4;
inline constexpr std::size_t kIdentityBytes = 32;
inline constexpr std::size_t kStatusBytes = 16;
inline constexpr std::size_t kTimingBytes = 8;
inline constexpr std::size_t kSerialBytes = 16;

// Value ranges the board accepts (SET_TIMING).
inline constexpr std::uint32_t kMinIntegrationUs = 10;
inline constexpr std::uint32_t kMaxIntegrationUs = 10'000'000;
inline constexpr std::uint32_t kMinMasterClockHz = 800'000;
inline constexpr std::uint32_t kMaxMasterClockHz = 4'000'000;

// CRC-32 (IEEE 802.3 / zlib: reflected 0xEDB88320, init and final XOR
// 0xFFFFFFFF). Table-driven, so the drivers library needs no zlib.
std::uint32_t crc32(std::span<const std::uint8_t> bytes);

// IDENTIFY payload.
struct Identity {
  std::uint16_t protocol_version = kProtocolVersion;
  std::uint8_t fw_major = 0, fw_minor = 0;
  std::uint16_t fw_patch = 0;
  std::uint8_t units = 0;
  std::uint8_t adc_bits = 16;
  std::uint16_t elements_per_line = 0;
  std::uint16_t header_bytes = kHeaderBytes;
  std::uint32_t frame_bytes = 0;
  std::string serial;  // ASCII, at most kSerialBytes characters

  bool operator==(const Identity&) const = default;
};
std::array<std::uint8_t, kIdentityBytes> encode_identity(const Identity& id);
// kProtocol on a short payload; a serial is read up to its first NUL.
Result<Identity> decode_identity(std::span<const std::uint8_t> bytes);
// kProtocol when the identity is not version 1 or its sizes disagree
// (frame_bytes != header + units * elements * 2 + 4, units 0 or > 8, ...).
Result<void> validate_identity(const Identity& id);

// GET_STATUS payload.
struct Status {
  BoardState state = BoardState::kIdle;
  BoardError last_error = BoardError::kNone;
  std::uint16_t sticky_flags = 0;
  std::uint32_t next_sequence = 0;
  std::uint32_t integration_us = 0;
  std::uint32_t master_clock_hz = 0;

  bool operator==(const Status&) const = default;
};
std::array<std::uint8_t, kStatusBytes> encode_status(const Status& s);
Result<Status> decode_status(std::span<const std::uint8_t> bytes);

// SET_TIMING payload.
struct Timing {
  std::uint32_t integration_us = 0;
  std::uint32_t master_clock_hz = 0;

  bool operator==(const Timing&) const = default;
};
std::array<std::uint8_t, kTimingBytes> encode_timing(const Timing& t);
Result<Timing> decode_timing(std::span<const std::uint8_t> bytes);

// Frame header fields (all of version 1).
struct FrameHeader {
  std::uint16_t version = kProtocolVersion;
  std::uint16_t header_bytes = kHeaderBytes;
  std::uint32_t sequence = 0;
  std::uint64_t timestamp_us = 0;  // device clock at the start of the exposure
  std::uint32_t integration_us = 0;
  std::uint16_t flags = 0;  // FrameFlag bits
  std::uint8_t units = 0;
  std::uint16_t elements_per_line = 0;
  std::uint16_t dropped_count = 0;

  bool operator==(const FrameHeader&) const = default;
};

// What the host expects every frame to look like (from IDENTIFY).
struct FrameGeometry {
  std::uint8_t units = 0;
  std::uint16_t elements_per_line = 0;
  std::uint16_t header_bytes = kHeaderBytes;

  std::size_t line_samples() const { return std::size_t{units} * elements_per_line; }
  std::size_t frame_bytes() const { return header_bytes + line_samples() * 2 + kCrcBytes; }
};

// Size of a frame of this geometry rounded up to whole packets: the length a
// host submits its bulk transfers with.
std::size_t transfer_bytes(const FrameGeometry& g);

// Builds a frame: header, `samples` (units * elements, unit 0 first) and CRC.
// Precondition: samples.size() == header.units * header.elements_per_line and
// header.header_bytes >= kHeaderBytes (extra header bytes are written as 0).
std::vector<std::uint8_t> encode_frame(const FrameHeader& header,
                                       std::span<const std::uint16_t> samples);

enum class FrameDefect : std::uint8_t {
  kNone,
  kShort,  // fewer bytes than the geometry's frame_bytes
  kLong,   // more bytes than the geometry's frame_bytes
  kBadMagic,
  kBadVersion,
  kBadHeader,  // header_bytes too small or not the identified one
  kGeometry,   // units or elements_per_line differ from IDENTIFY
  kBadCrc,
};
const char* to_string(FrameDefect d);

// Checks in the order of PROTOCOL.md "Host rules"; the first failure wins.
FrameDefect check_frame(std::span<const std::uint8_t> bytes, const FrameGeometry& expected);

// check_frame, then the header and (when `samples` is not null) the lines,
// resized to units * elements. A defect is Error{kProtocol, retryable: true
// (the next frame may be good), device "ccd board", where: to_string(defect)}.
Result<FrameHeader> decode_frame(std::span<const std::uint8_t> bytes, const FrameGeometry& expected,
                                 std::vector<std::uint16_t>* samples);

}  // namespace ypsrig::drivers::usb
