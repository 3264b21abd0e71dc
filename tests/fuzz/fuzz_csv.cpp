// CSV reader: any input either reads or raises ConfigError; every numeric
// accessor on every cell is exercised, and the row bound (a few rows, so
// the refusal path is reached too).
#include <cstdint>
#include <string>

#include "ypsrig/rig/config/csv.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    constexpr std::size_t kFuzzMaxRows = 64;
    const auto t = ypsrig::rig::CsvTable::read_string(text, "fuzz.csv", {"X", "u1"}, kFuzzMaxRows);
    if (t.rows() > kFuzzMaxRows) __builtin_trap();
    for (std::size_t r = 0; r < t.rows(); ++r) {
      try {
        (void)t.number(r, "X");
      } catch (const ypsrig::rig::ConfigError&) {
      }
      try {
        (void)t.number(r, "u1", true);
      } catch (const ypsrig::rig::ConfigError&) {
      }
    }
  } catch (const ypsrig::rig::ConfigError&) {
  }
  return 0;
}
