// USB frame decoder. Two paths per input: the raw bytes as a frame, and a
// valid frame (built from the input's first bytes) with the rest of the input
// XORed over it, so mutations reach past the CRC into the header checks.
// Either way decode_frame returns a header or a typed error, never reads out
// of bounds, and a frame that decodes must re-encode to the same bytes.
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "ypsrig/drivers/usb/protocol.hpp"

namespace usb = ypsrig::drivers::usb;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const usb::FrameGeometry geometry{3, 64, usb::kHeaderBytes};
  std::vector<std::uint16_t> samples;
  (void)usb::decode_frame({data, size}, geometry, &samples);

  usb::FrameHeader h;
  h.units = geometry.units;
  h.elements_per_line = geometry.elements_per_line;
  if (size >= 8) {
    std::memcpy(&h.sequence, data, 4);
    std::memcpy(&h.integration_us, data + 4, 4);
  }
  std::vector<std::uint16_t> lines(geometry.line_samples());
  for (std::size_t i = 0; i < lines.size(); ++i) lines[i] = static_cast<std::uint16_t>(i * 977u);
  std::vector<std::uint8_t> frame = usb::encode_frame(h, lines);
  for (std::size_t i = 8; i < size && i - 8 < frame.size(); ++i) frame[i - 8] ^= data[i];
  const auto decoded = usb::decode_frame(frame, geometry, &samples);
  if (decoded && usb::encode_frame(*decoded, samples) != frame) std::abort();
  return 0;
}
