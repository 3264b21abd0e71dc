// The board protocol codec (drivers/usb/PROTOCOL.md): round trips, the exact
// wire layout, and garbage (short, long, bad magic, bad CRC, random bytes and
// bit flips) rejected with typed defects.
#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <string_view>
#include <vector>

#include "ypsrig/drivers/usb/protocol.hpp"

namespace ypsrig::drivers::usb {
namespace {

std::span<const std::uint8_t> bytes_of(std::string_view s) {
  return {reinterpret_cast<const std::uint8_t*>(s.data()), s.size()};
}

constexpr FrameGeometry kYps{3, 3694, kHeaderBytes};

FrameHeader header_for(const FrameGeometry& g, std::uint32_t sequence) {
  FrameHeader h;
  h.sequence = sequence;
  h.timestamp_us = 0x0102030405060708ull;
  h.integration_us = 5000;
  h.flags = kFrameSaturated | kFrameDropped;
  h.units = g.units;
  h.elements_per_line = g.elements_per_line;
  h.dropped_count = 2;
  return h;
}

std::vector<std::uint16_t> ramp(std::size_t n) {
  std::vector<std::uint16_t> v(n);
  for (std::size_t i = 0; i < n; ++i) v[i] = static_cast<std::uint16_t>(i * 7919u);
  return v;
}

TEST(UsbCrc32, MatchesTheStandardCheckValue) {
  // The CRC-32/ISO-HDLC check value of "123456789", as published for zlib's crc32.
  EXPECT_EQ(crc32(bytes_of("123456789")), 0xCBF43926u);
  EXPECT_EQ(crc32({}), 0u);
}

TEST(UsbFrame, SizeOfAThreeUnitTcd1304FrameIsAsDocumented) {
  EXPECT_EQ(kYps.frame_bytes(), 22200u);
  EXPECT_EQ(transfer_bytes(kYps), 22528u);  // 44 packets of 512
}

TEST(UsbFrame, RoundTripsHeaderAndLines) {
  const auto samples = ramp(kYps.line_samples());
  const FrameHeader h = header_for(kYps, 41);
  const auto frame = encode_frame(h, samples);
  ASSERT_EQ(frame.size(), kYps.frame_bytes());
  std::vector<std::uint16_t> back;
  auto decoded = decode_frame(frame, kYps, &back);
  ASSERT_TRUE(decoded) << decoded.error().describe();
  EXPECT_EQ(*decoded, h);
  EXPECT_EQ(back, samples);
}

TEST(UsbFrame, WireLayoutIsLittleEndianAtTheDocumentedOffsets) {
  const FrameGeometry g{1, 2, kHeaderBytes};
  FrameHeader h = header_for(g, 0x11223344u);
  const std::vector<std::uint16_t> samples{0xA1B2, 0x0C0D};
  const auto f = encode_frame(h, samples);
  ASSERT_EQ(f.size(), 32u + 4u + 4u);
  EXPECT_EQ((std::vector<std::uint8_t>{f[0], f[1], f[2], f[3]}),
            (std::vector<std::uint8_t>{'Y', 'P', 'S', 'F'}));
  EXPECT_EQ(f[4], 1);     // version
  EXPECT_EQ(f[6], 32);    // header_bytes
  EXPECT_EQ(f[8], 0x44);  // sequence, low byte first
  EXPECT_EQ(f[11], 0x11);
  EXPECT_EQ(f[12], 0x08);  // timestamp_us, low byte first
  EXPECT_EQ(f[19], 0x01);
  EXPECT_EQ(f[20], 0x88);  // integration 5000 = 0x1388
  EXPECT_EQ(f[21], 0x13);
  EXPECT_EQ(f[24], kFrameSaturated | kFrameDropped);
  EXPECT_EQ(f[26], 1);     // units
  EXPECT_EQ(f[28], 2);     // elements
  EXPECT_EQ(f[30], 2);     // dropped_count
  EXPECT_EQ(f[32], 0xB2);  // first sample, low byte first
  EXPECT_EQ(f[33], 0xA1);
  const std::uint32_t crc = crc32(std::span<const std::uint8_t>(f.data(), 36));
  EXPECT_EQ(f[36], crc & 0xFF);
  EXPECT_EQ(f[39], crc >> 24);
}

TEST(UsbFrame, ShortAndLongFramesAreTypedDefects) {
  const auto frame = encode_frame(header_for(kYps, 1), ramp(kYps.line_samples()));
  for (std::size_t n : {std::size_t{0}, std::size_t{3}, std::size_t{35}, frame.size() - 1}) {
    EXPECT_EQ(check_frame(std::span(frame).first(n), kYps), FrameDefect::kShort) << n << " bytes";
  }
  auto longer = frame;
  longer.push_back(0);
  EXPECT_EQ(check_frame(longer, kYps), FrameDefect::kLong);
}

TEST(UsbFrame, BadMagicVersionHeaderGeometryAndCrcAreTypedDefects) {
  const auto good = encode_frame(header_for(kYps, 1), ramp(kYps.line_samples()));
  auto with = [&](std::size_t offset, std::uint8_t value) {
    auto f = good;
    f[offset] = value;
    return f;
  };
  EXPECT_EQ(check_frame(good, kYps), FrameDefect::kNone);
  EXPECT_EQ(check_frame(with(0, 'X'), kYps), FrameDefect::kBadMagic);
  EXPECT_EQ(check_frame(with(4, 2), kYps), FrameDefect::kBadVersion);
  EXPECT_EQ(check_frame(with(6, 16), kYps), FrameDefect::kBadHeader);
  EXPECT_EQ(check_frame(with(26, 2), kYps), FrameDefect::kGeometry);
  EXPECT_EQ(check_frame(with(1000, static_cast<std::uint8_t>(good[1000] ^ 0x01)), kYps),
            FrameDefect::kBadCrc);
  EXPECT_EQ(check_frame(with(good.size() - 1, static_cast<std::uint8_t>(good.back() ^ 0x80)), kYps),
            FrameDefect::kBadCrc);
}

TEST(UsbFrame, DecodeTurnsADefectIntoARetryableProtocolErrorNamingIt) {
  auto f = encode_frame(header_for(kYps, 1), ramp(kYps.line_samples()));
  f[500] ^= 0x10;
  std::vector<std::uint16_t> samples;
  auto r = decode_frame(f, kYps, &samples);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kProtocol);
  EXPECT_TRUE(r.error().retryable);
  EXPECT_EQ(r.error().where, "bad crc");
  EXPECT_TRUE(samples.empty()) << "no line of a rejected frame may be used";
}

// Every single-bit error anywhere in a frame is caught (CRC-32 detects all of
// them; the header checks catch some first). Seeded; a modest count.
TEST(UsbFrameFuzz, EverySingleBitFlipIsRejected) {
  const FrameGeometry g{3, 64, kHeaderBytes};
  const auto good = encode_frame(header_for(g, 9), ramp(g.line_samples()));
  std::mt19937 rng(20261212);
  std::uniform_int_distribution<std::size_t> byte(0, good.size() - 1);
  std::uniform_int_distribution<int> bit(0, 7);
  for (int trial = 0; trial < 2000; ++trial) {
    auto f = good;
    const std::size_t at = byte(rng);
    f[at] = static_cast<std::uint8_t>(f[at] ^ (1u << bit(rng)));
    ASSERT_NE(check_frame(f, g), FrameDefect::kNone) << "flip at byte " << at;
  }
}

TEST(UsbFrameFuzz, RandomGarbageOfAnyLengthIsRejectedWithoutCrashing) {
  const FrameGeometry g{3, 64, kHeaderBytes};
  std::mt19937 rng(7);
  std::uniform_int_distribution<std::size_t> length(0, 2 * g.frame_bytes());
  std::uniform_int_distribution<int> value(0, 255);
  for (int trial = 0; trial < 500; ++trial) {
    std::vector<std::uint8_t> junk(length(rng));
    for (auto& b : junk) b = static_cast<std::uint8_t>(value(rng));
    // Half the trials start with a valid magic and header so the later checks run.
    if (trial % 2 == 0 && junk.size() >= kHeaderBytes) {
      const auto h = encode_frame(header_for(g, 1), ramp(g.line_samples()));
      std::copy_n(h.begin(), kHeaderBytes, junk.begin());
    }
    std::vector<std::uint16_t> samples;
    auto r = decode_frame(junk, g, &samples);
    ASSERT_FALSE(r) << "garbage of " << junk.size() << " bytes accepted";
    EXPECT_EQ(r.error().code, ErrorCode::kProtocol);
  }
}

TEST(UsbControl, IdentityRoundTripsAndIsValidated) {
  Identity id;
  id.fw_major = 1;
  id.fw_minor = 4;
  id.fw_patch = 300;
  id.units = 3;
  id.adc_bits = 16;
  id.elements_per_line = 3694;
  id.frame_bytes = static_cast<std::uint32_t>(kYps.frame_bytes());
  id.serial = "YPSB-000123";
  const auto wire = encode_identity(id);
  auto back = decode_identity(wire);
  ASSERT_TRUE(back);
  EXPECT_EQ(*back, id);
  EXPECT_TRUE(validate_identity(id));

  Identity wrong = id;
  wrong.frame_bytes += 2;
  EXPECT_EQ(validate_identity(wrong).error().where, "frame_bytes");
  wrong = id;
  wrong.protocol_version = 2;
  EXPECT_EQ(validate_identity(wrong).error().where, "protocol_version");
  EXPECT_FALSE(decode_identity(std::span(wire).first(31)));
}

TEST(UsbControl, StatusAndTimingRoundTripAndRejectUndefinedValues) {
  Status s{BoardState::kAcquiring, BoardError::kOutOfRange, kFrameOverrun, 77, 1000, 2'000'000};
  auto wire = encode_status(s);
  auto back = decode_status(wire);
  ASSERT_TRUE(back);
  EXPECT_EQ(*back, s);
  wire[0] = 9;
  EXPECT_EQ(decode_status(wire).error().where, "state");

  const Timing t{12345, 800'000};
  auto tb = decode_timing(encode_timing(t));
  ASSERT_TRUE(tb);
  EXPECT_EQ(*tb, t);
  const auto tw = encode_timing(t);
  EXPECT_FALSE(decode_timing(std::span(tw).first(7)));
}

}  // namespace
}  // namespace ypsrig::drivers::usb
