// Little-endian integers in byte buffers. ypsrig's binary formats (the USB
// board's frames and control payloads, the simulator's snapshots and state
// tokens) are little-endian by definition, whatever the host; these are the
// only places that turn integers into bytes and back.
//
// store/load work on raw pointers: the caller has checked that
// sizeof(T) bytes exist at `p` (a broken precondition is a programming error).
// Header-only, constexpr, no allocation except append().
#pragma once

#include <concepts>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace ypsrig::little_endian {

// p[0..sizeof(T)) = v, least significant byte first.
template <std::unsigned_integral T>
constexpr void store(std::uint8_t* p, T v) {
  for (std::size_t i = 0; i < sizeof(T); ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}

// The T in p[0..sizeof(T)), least significant byte first.
template <std::unsigned_integral T>
constexpr T load(const std::uint8_t* p) {
  T v = 0;
  for (std::size_t i = 0; i < sizeof(T); ++i) v = static_cast<T>(v | (T{p[i]} << (8 * i)));
  return v;
}

// Appends v's sizeof(T) bytes to `out`.
template <std::unsigned_integral T>
void append(std::vector<std::uint8_t>& out, T v) {
  const std::size_t at = out.size();
  out.resize(at + sizeof(T));
  store(out.data() + at, v);
}

}  // namespace ypsrig::little_endian
