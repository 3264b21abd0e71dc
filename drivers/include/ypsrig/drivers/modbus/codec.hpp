// Register codecs: 16- and 32-bit integers and IEEE-754 floats to and from
// Modbus register words, with configurable word and byte order.
//
// Why our own: the float setters of Debian's libmodbus 3.1.6 build are
// byte-swapped (HARDWARE.md, pitfall 5); its getters are right and serve as
// the reference in the tests. Pure functions, no I/O, thread-safe.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>

namespace ypsrig::drivers::modbus {

enum class FieldType { kU16, kI16, kU32, kI32, kF32 };

// Order of the two 16-bit words of a 32-bit value on the wire.
enum class WordOrder { kHighFirst, kLowFirst };
// Order of the two bytes inside each 16-bit register. Modbus is big-endian
// (kBig); a few devices swap the bytes of every word (kSwapped).
enum class ByteOrder { kBig, kSwapped };

struct WireFormat {
  WordOrder word = WordOrder::kHighFirst;
  ByteOrder byte = ByteOrder::kBig;
  friend bool operator==(const WireFormat&, const WireFormat&) = default;
};

// Number of registers a field type occupies (1 or 2).
int register_count(FieldType type);
const char* to_string(FieldType type);

// Words for a 32-bit pattern: words[0] goes to the lower address.
std::array<std::uint16_t, 2> encode_u32(std::uint32_t value, WireFormat format);
std::uint32_t decode_u32(std::span<const std::uint16_t, 2> words, WireFormat format);
std::array<std::uint16_t, 2> encode_f32(float value, WireFormat format);
float decode_f32(std::span<const std::uint16_t, 2> words, WireFormat format);
std::uint16_t encode_u16(std::uint16_t value, WireFormat format);  // applies byte order only
std::uint16_t decode_u16(std::uint16_t word, WireFormat format);

// A raw (unscaled) value of `type` into words: integers are rounded to nearest
// and must fit the type, or false is returned (nothing written). Returns the
// number of words used through `count`.
bool encode_raw(FieldType type, double raw, WireFormat format, std::array<std::uint16_t, 2>& words,
                int& count);
// Words (register_count(type) of them) to a raw value.
double decode_raw(FieldType type, std::span<const std::uint16_t> words, WireFormat format);

}  // namespace ypsrig::drivers::modbus
