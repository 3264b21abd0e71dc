#include "ypsrig/rig/operator_text.hpp"

#include <fmt/format.h>
#include <istream>
#include <ostream>
#include <regex>

namespace ypsrig::rig {

namespace {

// Printed text is cut here: enough to recognise a value in a message.
constexpr std::size_t kPrintableMaxBytes = 120;

struct Decoded {
  char32_t code = 0;
  std::size_t length = 0;  // 0 = not a valid UTF-8 sequence at this offset
};

// One UTF-8 sequence at `at` (RFC 3629: shortest form, no surrogates, at
// most U+10FFFF).
Decoded decode(std::string_view s, std::size_t at) {
  const auto byte = [&](std::size_t i) { return static_cast<unsigned char>(s[i]); };
  const unsigned char b0 = byte(at);
  if (b0 < 0x80) return {b0, 1};
  std::size_t n = 0;
  char32_t c = 0, min = 0;
  if ((b0 & 0xE0) == 0xC0) {
    n = 2, c = b0 & 0x1Fu, min = 0x80;
  } else if ((b0 & 0xF0) == 0xE0) {
    n = 3, c = b0 & 0x0Fu, min = 0x800;
  } else if ((b0 & 0xF8) == 0xF0) {
    n = 4, c = b0 & 0x07u, min = 0x10000;
  } else {
    return {};
  }
  if (at + n > s.size()) return {};
  for (std::size_t i = 1; i < n; ++i) {
    if ((byte(at + i) & 0xC0) != 0x80) return {};
    c = (c << 6) | (byte(at + i) & 0x3Fu);
  }
  if (c < min || c > 0x10FFFF || (c >= 0xD800 && c <= 0xDFFF)) return {};
  return {c, n};
}

bool is_control(char32_t c) {
  return c < 0x20 || (c >= 0x7F && c <= 0x9F);
}

}  // namespace

std::optional<std::string> operator_text_problem(std::string_view text) {
  if (text.size() > kMaxOperatorTextBytes)
    return fmt::format("{} bytes long (at most {})", text.size(), kMaxOperatorTextBytes);
  for (std::size_t at = 0; at < text.size();) {
    const Decoded d = decode(text, at);
    if (d.length == 0)
      return fmt::format("byte 0x{:02x} at offset {} is not UTF-8",
                         static_cast<unsigned char>(text[at]), at);
    if (is_control(d.code))
      return fmt::format("control character U+{:04X} at offset {}", static_cast<unsigned>(d.code),
                         at);
    at += d.length;
  }
  return std::nullopt;
}

std::optional<std::string> answer_problem(std::string_view answer, const std::string& pattern) {
  if (auto why = operator_text_problem(answer)) return "not acceptable text: " + *why;
  if (!pattern.empty() && !std::regex_search(std::string(answer), std::regex(pattern)))
    return "does not match " + pattern;
  return std::nullopt;
}

std::optional<std::string> ask_operator(
    std::istream& in, std::ostream* out, const std::string& prompt, const std::string& pattern,
    int asks,
    const std::function<void(const std::string& answer, const std::string& why)>& refused) {
  std::string answer;
  for (int ask = 1;; ++ask) {
    if (out) *out << prompt << ": " << std::flush;
    if (!std::getline(in, answer)) return std::nullopt;
    const auto why = answer_problem(answer, pattern);
    if (!why || ask >= asks) return answer;
    if (out) *out << "  '" << printable(answer) << "' " << *why << "; again\n";
    if (refused) refused(answer, *why);
  }
}

std::string printable(std::string_view text) {
  std::string out;
  for (std::size_t at = 0; at < text.size();) {
    if (out.size() >= kPrintableMaxBytes) {
      out += "...";
      break;
    }
    const Decoded d = decode(text, at);
    if (d.length == 0 || is_control(d.code)) {
      out += fmt::format("\\x{:02x}", static_cast<unsigned char>(text[at]));
      ++at;
      continue;
    }
    out.append(text.substr(at, d.length));
    at += d.length;
  }
  return out;
}

}  // namespace ypsrig::rig
