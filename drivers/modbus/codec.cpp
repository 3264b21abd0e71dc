#include "ypsrig/drivers/modbus/codec.hpp"

#include <bit>
#include <cmath>
#include <limits>

namespace ypsrig::drivers::modbus {

namespace {

std::uint16_t swap_bytes(std::uint16_t w) {
  return static_cast<std::uint16_t>(((w & 0x00FFu) << 8) | ((w & 0xFF00u) >> 8));
}

template <typename T>
bool fits(double v) {
  return v >= static_cast<double>(std::numeric_limits<T>::min()) &&
         v <= static_cast<double>(std::numeric_limits<T>::max());
}

}  // namespace

int register_count(FieldType type) {
  return type == FieldType::kU16 || type == FieldType::kI16 ? 1 : 2;
}

const char* to_string(FieldType type) {
  switch (type) {
    case FieldType::kU16:
      return "u16";
    case FieldType::kI16:
      return "i16";
    case FieldType::kU32:
      return "u32";
    case FieldType::kI32:
      return "i32";
    case FieldType::kF32:
      return "f32";
  }
  return "?";
}

std::uint16_t encode_u16(std::uint16_t value, WireFormat format) {
  return format.byte == ByteOrder::kSwapped ? swap_bytes(value) : value;
}

std::uint16_t decode_u16(std::uint16_t word, WireFormat format) {
  return format.byte == ByteOrder::kSwapped ? swap_bytes(word) : word;
}

std::array<std::uint16_t, 2> encode_u32(std::uint32_t value, WireFormat format) {
  const auto hi = encode_u16(static_cast<std::uint16_t>(value >> 16), format);
  const auto lo = encode_u16(static_cast<std::uint16_t>(value & 0xFFFFu), format);
  if (format.word == WordOrder::kHighFirst) return {hi, lo};
  return {lo, hi};
}

std::uint32_t decode_u32(std::span<const std::uint16_t, 2> words, WireFormat format) {
  const std::uint16_t first = decode_u16(words[0], format);
  const std::uint16_t second = decode_u16(words[1], format);
  const std::uint32_t hi = format.word == WordOrder::kHighFirst ? first : second;
  const std::uint32_t lo = format.word == WordOrder::kHighFirst ? second : first;
  return (hi << 16) | lo;
}

std::array<std::uint16_t, 2> encode_f32(float value, WireFormat format) {
  return encode_u32(std::bit_cast<std::uint32_t>(value), format);
}

float decode_f32(std::span<const std::uint16_t, 2> words, WireFormat format) {
  return std::bit_cast<float>(decode_u32(words, format));
}

bool encode_raw(FieldType type, double raw, WireFormat format, std::array<std::uint16_t, 2>& words,
                int& count) {
  if (!std::isfinite(raw)) return false;
  count = register_count(type);
  if (type == FieldType::kF32) {
    if (std::fabs(raw) > static_cast<double>(std::numeric_limits<float>::max())) return false;
    words = encode_f32(static_cast<float>(raw), format);
    return true;
  }
  const double r = std::nearbyint(raw);
  switch (type) {
    case FieldType::kU16:
      if (!fits<std::uint16_t>(r)) return false;
      words = {encode_u16(static_cast<std::uint16_t>(r), format), 0};
      return true;
    case FieldType::kI16:
      if (!fits<std::int16_t>(r)) return false;
      words = {encode_u16(static_cast<std::uint16_t>(static_cast<std::int16_t>(r)), format), 0};
      return true;
    case FieldType::kU32:
      if (!fits<std::uint32_t>(r)) return false;
      words = encode_u32(static_cast<std::uint32_t>(r), format);
      return true;
    case FieldType::kI32:
      if (!fits<std::int32_t>(r)) return false;
      words = encode_u32(static_cast<std::uint32_t>(static_cast<std::int32_t>(r)), format);
      return true;
    case FieldType::kF32:
      break;
  }
  return false;
}

double decode_raw(FieldType type, std::span<const std::uint16_t> words, WireFormat format) {
  switch (type) {
    case FieldType::kU16:
      return decode_u16(words[0], format);
    case FieldType::kI16:
      return static_cast<std::int16_t>(decode_u16(words[0], format));
    case FieldType::kU32:
      return decode_u32(words.first<2>(), format);
    case FieldType::kI32:
      return static_cast<std::int32_t>(decode_u32(words.first<2>(), format));
    case FieldType::kF32:
      return decode_f32(words.first<2>(), format);
  }
  return 0;
}

}  // namespace ypsrig::drivers::modbus
