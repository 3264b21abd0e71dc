// Wall-clock timestamps as ISO-8601 UTC strings with milliseconds,
// "2026-12-12T08:00:00.123Z": the one format of records, journals, reports
// and calibration files. Wall time is for people and traceability only; the
// measurement path runs on the injected drivers::Clock.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

namespace ypsrig {

// Milliseconds since the Unix epoch (UTC) → "YYYY-MM-DDTHH:MM:SS.mmmZ".
std::string iso_utc(std::int64_t millis);

// The inverse: "YYYY-MM-DDTHH:MM:SS[.fff…]Z" (fraction optional, digits past
// the third ignored; 'Z' or end of string) → ms since the epoch, nullopt
// otherwise. Out-of-range fields are normalised (timegm), not rejected: a
// caller that needs a strict date compares iso_utc(result) with its input.
std::optional<std::int64_t> parse_iso_utc(const std::string& s);

// The current wall-clock time: ms since the epoch; iso_utc of it.
std::int64_t utc_now_millis();
std::string utc_now();

}  // namespace ypsrig
