// Escaping shared by the XML, HTML and CSV writers (private to ypsrig::reports).
#pragma once

#include <cstdint>
#include <string>

namespace ypsrig::reports::detail {

// XML/HTML text or attribute: & < > " ' escaped, newline and tab kept as
// character references in attributes, characters XML 1.0 forbids dropped.
std::string xml_escape(const std::string& s, bool attribute);
// Seconds with millisecond resolution, "12.345" (Surefire time).
std::string seconds(std::int64_t ns);

}  // namespace ypsrig::reports::detail
