// YAML text the config writers emit (calibration and qualification files):
// numbers in their shortest round-trip form, strings double-quoted, so that a
// file reads back to the same values and the same input gives the same bytes.
#pragma once

#include <charconv>
#include <cmath>
#include <string>

namespace ypsrig::rig::yaml_text {

// Shortest round-trip text; ".inf" / "-.inf" (YAML) for infinities.
inline std::string num(double v) {
  if (std::isinf(v)) return v > 0 ? ".inf" : "-.inf";
  if (std::isnan(v)) return ".nan";
  char buf[64];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, ptr);
}

// A YAML double-quoted scalar.
inline std::string quoted(const std::string& s) {
  std::string out = "\"";
  for (char ch : s) {
    switch (ch) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        out += ch;
    }
  }
  return out + "\"";
}

}  // namespace ypsrig::rig::yaml_text
