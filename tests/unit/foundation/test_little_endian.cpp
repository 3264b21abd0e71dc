// little_endian.hpp: byte order and widths, independent of the host.
#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <vector>

#include "ypsrig/foundation/little_endian.hpp"

namespace ypsrig {
namespace {

namespace le = little_endian;

TEST(LittleEndian, StoresLeastSignificantByteFirst) {
  std::uint8_t b[8] = {};
  le::store<std::uint16_t>(b, 0x1234);
  EXPECT_EQ(b[0], 0x34);
  EXPECT_EQ(b[1], 0x12);
  le::store<std::uint32_t>(b, 0xA1B2C3D4u);
  EXPECT_EQ((std::vector<std::uint8_t>(b, b + 4)),
            (std::vector<std::uint8_t>{0xD4, 0xC3, 0xB2, 0xA1}));
  le::store<std::uint64_t>(b, 0x0102030405060708ull);
  EXPECT_EQ((std::vector<std::uint8_t>(b, b + 8)),
            (std::vector<std::uint8_t>{8, 7, 6, 5, 4, 3, 2, 1}));
}

TEST(LittleEndian, LoadsWhatItStoresAtEveryWidth) {
  std::uint8_t b[8] = {};
  for (std::uint64_t v : {0ull, 1ull, 0x80ull, 0xFFFFull, 0xDEADBEEFull, ~0ull}) {
    le::store(b, v);
    EXPECT_EQ(le::load<std::uint64_t>(b), v);
    le::store(b, static_cast<std::uint32_t>(v));
    EXPECT_EQ(le::load<std::uint32_t>(b), static_cast<std::uint32_t>(v));
    le::store(b, static_cast<std::uint16_t>(v));
    EXPECT_EQ(le::load<std::uint16_t>(b), static_cast<std::uint16_t>(v));
  }
  const std::uint8_t high[2] = {0x00, 0xFF};  // top bit set: no sign extension
  EXPECT_EQ(le::load<std::uint16_t>(high), 0xFF00);
}

TEST(LittleEndian, AppendGrowsByTheWidth) {
  std::vector<std::uint8_t> out{0xAA};
  le::append<std::uint32_t>(out, 0x11223344u);
  le::append<std::uint8_t>(out, 0x55);
  EXPECT_EQ(out, (std::vector<std::uint8_t>{0xAA, 0x44, 0x33, 0x22, 0x11, 0x55}));
}


}  // namespace
}  // namespace ypsrig
