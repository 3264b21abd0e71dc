#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>

#include "ypsrig/drivers/modbus/codec.hpp"

namespace mb = ypsrig::drivers::modbus;

namespace {

constexpr mb::WireFormat kAbcd{mb::WordOrder::kHighFirst, mb::ByteOrder::kBig};
constexpr mb::WireFormat kCdab{mb::WordOrder::kLowFirst, mb::ByteOrder::kBig};
constexpr mb::WireFormat kBadc{mb::WordOrder::kHighFirst, mb::ByteOrder::kSwapped};
constexpr mb::WireFormat kDcba{mb::WordOrder::kLowFirst, mb::ByteOrder::kSwapped};

TEST(Codec, FloatOneIsIeeeBigEndianInAbcd) {
  // 1.0f = 0x3F800000: the high word 0x3F80 goes to the lower address.
  const auto w = mb::encode_f32(1.0f, kAbcd);
  EXPECT_EQ(w[0], 0x3F80);
  EXPECT_EQ(w[1], 0x0000);
}

TEST(Codec, FloatInEveryOrderHasTheExpectedWords) {
  // 123.456f = 0x42F6E979.
  EXPECT_EQ(mb::encode_f32(123.456f, kAbcd), (std::array<std::uint16_t, 2>{0x42F6, 0xE979}));
  EXPECT_EQ(mb::encode_f32(123.456f, kCdab), (std::array<std::uint16_t, 2>{0xE979, 0x42F6}));
  EXPECT_EQ(mb::encode_f32(123.456f, kBadc), (std::array<std::uint16_t, 2>{0xF642, 0x79E9}));
  EXPECT_EQ(mb::encode_f32(123.456f, kDcba), (std::array<std::uint16_t, 2>{0x79E9, 0xF642}));
}

TEST(Codec, ByteSwappedWordsAreNotTheSameFloat) {
  // The libmodbus 3.1.6 setter pitfall: the right words with bytes swapped
  // decode to a different number in the declared order — the codec must not
  // confuse the two.
  const auto swapped = mb::encode_f32(1.5f, kBadc);
  EXPECT_NE(mb::decode_f32(swapped, kAbcd), 1.5f);
  EXPECT_EQ(mb::decode_f32(swapped, kBadc), 1.5f);
}

TEST(Codec, Int32RoundTripsInEveryOrderIncludingNegatives) {
  for (const auto fmt : {kAbcd, kCdab, kBadc, kDcba}) {
    for (double v : {0.0, 1.0, -1.0, 2147483647.0, -2147483648.0, 123456789.0}) {
      std::array<std::uint16_t, 2> w{};
      int n = 0;
      ASSERT_TRUE(mb::encode_raw(mb::FieldType::kI32, v, fmt, w, n));
      EXPECT_EQ(n, 2);
      EXPECT_EQ(mb::decode_raw(mb::FieldType::kI32, w, fmt), v);
    }
  }
}

TEST(Codec, Int32HighWordFirstPutsTheSignWordFirst) {
  std::array<std::uint16_t, 2> w{};
  int n = 0;
  ASSERT_TRUE(mb::encode_raw(mb::FieldType::kI32, -2.0, kAbcd, w, n));
  EXPECT_EQ(w[0], 0xFFFF);
  EXPECT_EQ(w[1], 0xFFFE);
}

TEST(Codec, OutOfRangeValuesAreRefused) {
  std::array<std::uint16_t, 2> w{};
  int n = 0;
  EXPECT_FALSE(mb::encode_raw(mb::FieldType::kU16, 65536.0, kAbcd, w, n));
  EXPECT_FALSE(mb::encode_raw(mb::FieldType::kU16, -1.0, kAbcd, w, n));
  EXPECT_FALSE(mb::encode_raw(mb::FieldType::kI16, 32768.0, kAbcd, w, n));
  EXPECT_FALSE(mb::encode_raw(mb::FieldType::kI32, 2147483648.0, kAbcd, w, n));
  EXPECT_FALSE(mb::encode_raw(mb::FieldType::kF32, 1e39, kAbcd, w, n));
  EXPECT_FALSE(mb::encode_raw(mb::FieldType::kI32, std::nan(""), kAbcd, w, n));
}

TEST(Codec, Int16NegativeAndRounding) {
  std::array<std::uint16_t, 2> w{};
  int n = 0;
  ASSERT_TRUE(mb::encode_raw(mb::FieldType::kI16, -1.4, kAbcd, w, n));
  EXPECT_EQ(n, 1);
  EXPECT_EQ(w[0], 0xFFFF);
  EXPECT_EQ(mb::decode_raw(mb::FieldType::kI16, w, kAbcd), -1.0);
}

}  // namespace
