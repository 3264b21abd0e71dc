// Text an operator supplies: a serial number, a station or operator name, a
// prompt's answer (on the command line or typed at the station).
//
// It goes into the journal and every output derived from the record (JSON,
// JUnit, HTML, CSV, a terminal), so it must be valid UTF-8 (no overlong
// forms, no surrogates, nothing above U+10FFFF), free of control characters
// (C0, DEL, C1: a tab, a newline or an escape sequence in a serial is a
// mistake or an attack) and at most kMaxOperatorTextBytes long. Checked
// before anything is recorded or moves. Thread-safe (pure functions).
#pragma once

#include <cstddef>
#include <functional>
#include <iosfwd>
#include <optional>
#include <string>
#include <string_view>

namespace ypsrig::rig {

// Far above any serial or name; an answer this long is not typed by hand.
inline constexpr std::size_t kMaxOperatorTextBytes = 1024;

// Why `text` is not acceptable operator text, e.g. "byte 0xff at offset 4 is
// not UTF-8"; nullopt when it is.
std::optional<std::string> operator_text_problem(std::string_view text);

// Why `answer` does not answer a prompt whose pattern is `pattern`
// (ECMAScript regex, "" = any answer): not acceptable operator text, or no
// match; nullopt when it answers it.
std::optional<std::string> answer_problem(std::string_view answer, const std::string& pattern);

// Asks `prompt` on `out` (nullable) and reads a line from `in`; an answer
// with a problem (answer_problem) is shown, passed to `refused` (nullable
// function: e.g. to log it) and asked again, up to `asks` times in all.
// Returns the last answer read (which may still have a problem: check it),
// or nullopt at the end of the input.
std::optional<std::string> ask_operator(
    std::istream& in, std::ostream* out, const std::string& prompt, const std::string& pattern,
    int asks,
    const std::function<void(const std::string& answer, const std::string& why)>& refused);

// `text` safe to print anywhere: printable ASCII and valid non-control UTF-8
// as is, every other byte as \xNN (so an error message never carries the
// escape sequences or broken bytes it complains about). Long text is cut.
std::string printable(std::string_view text);

}  // namespace ypsrig::rig
