#include "ypsrig/drivers/usb/protocol.hpp"

#include <algorithm>
#include <cstring>

#include "ypsrig/foundation/little_endian.hpp"

namespace ypsrig::drivers::usb {
namespace {

constexpr std::array<std::uint32_t, 256> make_crc_table() {
  std::array<std::uint32_t, 256> table{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    table[i] = c;
  }
  return table;
}
constexpr auto kCrcTable = make_crc_table();

// Little-endian field access at a byte offset; callers check the length first.
constexpr auto put16 = little_endian::store<std::uint16_t>;
constexpr auto put32 = little_endian::store<std::uint32_t>;
constexpr auto put64 = little_endian::store<std::uint64_t>;
constexpr auto get16 = little_endian::load<std::uint16_t>;
constexpr auto get32 = little_endian::load<std::uint32_t>;
constexpr auto get64 = little_endian::load<std::uint64_t>;

Error protocol_error(std::string message, std::string where) {
  return Error{ErrorCode::kProtocol, std::move(message), false, "ccd board", std::move(where)};
}

Result<void> need(std::span<const std::uint8_t> bytes, std::size_t n, const char* what) {
  if (bytes.size() < n) {
    return fail(protocol_error(std::string(what) + " payload has " + std::to_string(bytes.size()) +
                                   " bytes, expected " + std::to_string(n),
                               what));
  }
  return {};
}

}  // namespace

const char* to_string(BoardError e) {
  switch (e) {
    case BoardError::kNone:
      return "none";
    case BoardError::kUnknownRequest:
      return "unknown request";
    case BoardError::kBadLength:
      return "bad payload length";
    case BoardError::kOutOfRange:
      return "value out of range";
    case BoardError::kWrongState:
      return "not allowed in this state";
  }
  return "unknown board error";
}

const char* to_string(FrameDefect d) {
  switch (d) {
    case FrameDefect::kNone:
      return "none";
    case FrameDefect::kShort:
      return "short frame";
    case FrameDefect::kLong:
      return "long frame";
    case FrameDefect::kBadMagic:
      return "bad magic";
    case FrameDefect::kBadVersion:
      return "bad version";
    case FrameDefect::kBadHeader:
      return "bad header size";
    case FrameDefect::kGeometry:
      return "geometry mismatch";
    case FrameDefect::kBadCrc:
      return "bad crc";
  }
  return "unknown defect";
}

std::uint32_t crc32(std::span<const std::uint8_t> bytes) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::uint8_t b : bytes) c = kCrcTable[(c ^ b) & 0xFFu] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

std::array<std::uint8_t, kIdentityBytes> encode_identity(const Identity& id) {
  std::array<std::uint8_t, kIdentityBytes> b{};
  put16(&b[0], id.protocol_version);
  b[2] = id.fw_major;
  b[3] = id.fw_minor;
  put16(&b[4], id.fw_patch);
  b[6] = id.units;
  b[7] = id.adc_bits;
  put16(&b[8], id.elements_per_line);
  put16(&b[10], id.header_bytes);
  put32(&b[12], id.frame_bytes);
  std::memcpy(&b[16], id.serial.data(), std::min(id.serial.size(), kSerialBytes));
  return b;
}

Result<Identity> decode_identity(std::span<const std::uint8_t> bytes) {
  if (auto ok = need(bytes, kIdentityBytes, "IDENTIFY"); !ok) return fail(ok.error());
  const std::uint8_t* p = bytes.data();
  Identity id;
  id.protocol_version = get16(p);
  id.fw_major = p[2];
  id.fw_minor = p[3];
  id.fw_patch = get16(p + 4);
  id.units = p[6];
  id.adc_bits = p[7];
  id.elements_per_line = get16(p + 8);
  id.header_bytes = get16(p + 10);
  id.frame_bytes = get32(p + 12);
  const auto* s = reinterpret_cast<const char*>(p + 16);
  id.serial.assign(s, strnlen(s, kSerialBytes));
  return id;
}

Result<void> validate_identity(const Identity& id) {
  auto bad = [](std::string m, const char* where) {
    return fail(protocol_error(std::move(m), where));
  };
  if (id.protocol_version != kProtocolVersion) {
    return bad("board speaks protocol version " + std::to_string(id.protocol_version) +
                   ", this host knows version " + std::to_string(kProtocolVersion),
               "protocol_version");
  }
  if (id.units == 0 || id.units > 8) {
    return bad("board reports " + std::to_string(id.units) + " units, expected 1..8", "units");
  }
  if (id.elements_per_line == 0)
    return bad("board reports 0 elements per line", "elements_per_line");
  if (id.adc_bits < 8 || id.adc_bits > 16) {
    return bad("board reports " + std::to_string(id.adc_bits) + " ADC bits, expected 8..16",
               "adc_bits");
  }
  if (id.header_bytes < kHeaderBytes) {
    return bad("board reports a " + std::to_string(id.header_bytes) +
                   "-byte frame header, expected at least 32",
               "header_bytes");
  }
  const FrameGeometry g{id.units, id.elements_per_line, id.header_bytes};
  if (id.frame_bytes != g.frame_bytes()) {
    return bad("board reports frame_bytes " + std::to_string(id.frame_bytes) +
                   ", its geometry gives " + std::to_string(g.frame_bytes()),
               "frame_bytes");
  }
  return {};
}

std::array<std::uint8_t, kStatusBytes> encode_status(const Status& s) {
  std::array<std::uint8_t, kStatusBytes> b{};
  b[0] = static_cast<std::uint8_t>(s.state);
  b[1] = static_cast<std::uint8_t>(s.last_error);
  put16(&b[2], s.sticky_flags);
  put32(&b[4], s.next_sequence);
  put32(&b[8], s.integration_us);
  put32(&b[12], s.master_clock_hz);
  return b;
}

Result<Status> decode_status(std::span<const std::uint8_t> bytes) {
  if (auto ok = need(bytes, kStatusBytes, "GET_STATUS"); !ok) return fail(ok.error());
  const std::uint8_t* p = bytes.data();
  if (p[0] > 2)
    return fail(protocol_error("board state " + std::to_string(p[0]) + " is undefined", "state"));
  if (p[1] > 4) {
    return fail(
        protocol_error("board last_error " + std::to_string(p[1]) + " is undefined", "last_error"));
  }
  Status s;
  s.state = static_cast<BoardState>(p[0]);
  s.last_error = static_cast<BoardError>(p[1]);
  s.sticky_flags = get16(p + 2);
  s.next_sequence = get32(p + 4);
  s.integration_us = get32(p + 8);
  s.master_clock_hz = get32(p + 12);
  return s;
}

std::array<std::uint8_t, kTimingBytes> encode_timing(const Timing& t) {
  std::array<std::uint8_t, kTimingBytes> b{};
  put32(&b[0], t.integration_us);
  put32(&b[4], t.master_clock_hz);
  return b;
}

Result<Timing> decode_timing(std::span<const std::uint8_t> bytes) {
  if (auto ok = need(bytes, kTimingBytes, "SET_TIMING"); !ok) return fail(ok.error());
  return Timing{get32(bytes.data()), get32(bytes.data() + 4)};
}

std::size_t transfer_bytes(const FrameGeometry& g) {
  return (g.frame_bytes() + kMaxPacket - 1) / kMaxPacket * kMaxPacket;
}

std::vector<std::uint8_t> encode_frame(const FrameHeader& h,
                                       std::span<const std::uint16_t> samples) {
  const std::size_t n_header = std::max<std::size_t>(h.header_bytes, kHeaderBytes);
  std::vector<std::uint8_t> b(n_header + samples.size() * 2 + kCrcBytes, 0);
  std::uint8_t* p = b.data();
  put32(p, kFrameMagic);
  put16(p + 4, h.version);
  put16(p + 6, h.header_bytes);
  put32(p + 8, h.sequence);
  put64(p + 12, h.timestamp_us);
  put32(p + 20, h.integration_us);
  put16(p + 24, h.flags);
  p[26] = h.units;
  put16(p + 28, h.elements_per_line);
  put16(p + 30, h.dropped_count);
  std::uint8_t* q = p + n_header;
  for (std::uint16_t s : samples) {
    put16(q, s);
    q += 2;
  }
  put32(q, crc32(std::span<const std::uint8_t>(b.data(), b.size() - kCrcBytes)));
  return b;
}

FrameDefect check_frame(std::span<const std::uint8_t> bytes, const FrameGeometry& g) {
  const std::size_t want = g.frame_bytes();
  // The header must be readable before anything else is looked at.
  if (bytes.size() < want || bytes.size() < kHeaderBytes + kCrcBytes) return FrameDefect::kShort;
  if (bytes.size() > want) return FrameDefect::kLong;
  const std::uint8_t* p = bytes.data();
  if (get32(p) != kFrameMagic) return FrameDefect::kBadMagic;
  if (get16(p + 4) != kProtocolVersion) return FrameDefect::kBadVersion;
  const std::uint16_t header_bytes = get16(p + 6);
  if (header_bytes < kHeaderBytes || header_bytes != g.header_bytes) return FrameDefect::kBadHeader;
  if (p[26] != g.units || get16(p + 28) != g.elements_per_line) return FrameDefect::kGeometry;
  const std::uint32_t stored = get32(p + bytes.size() - kCrcBytes);
  if (crc32(bytes.first(bytes.size() - kCrcBytes)) != stored) return FrameDefect::kBadCrc;
  return FrameDefect::kNone;
}

Result<FrameHeader> decode_frame(std::span<const std::uint8_t> bytes, const FrameGeometry& g,
                                 std::vector<std::uint16_t>* samples) {
  const FrameDefect defect = check_frame(bytes, g);
  if (defect != FrameDefect::kNone) {
    Error e = protocol_error(std::string("frame rejected: ") + to_string(defect) + " (" +
                                 std::to_string(bytes.size()) + " bytes, expected " +
                                 std::to_string(g.frame_bytes()) + ")",
                             to_string(defect));
    e.retryable = true;
    return fail(std::move(e));
  }
  const std::uint8_t* p = bytes.data();
  FrameHeader h;
  h.version = get16(p + 4);
  h.header_bytes = get16(p + 6);
  h.sequence = get32(p + 8);
  h.timestamp_us = get64(p + 12);
  h.integration_us = get32(p + 20);
  h.flags = get16(p + 24);
  h.units = p[26];
  h.elements_per_line = get16(p + 28);
  h.dropped_count = get16(p + 30);
  if (samples != nullptr) {
    samples->resize(g.line_samples());
    const std::uint8_t* q = p + h.header_bytes;
    for (std::size_t i = 0; i < samples->size(); ++i) (*samples)[i] = get16(q + 2 * i);
  }
  return h;
}

}  // namespace ypsrig::drivers::usb
