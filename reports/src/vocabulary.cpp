#include "ypsrig/reports/vocabulary.hpp"

#include <cstdio>

namespace ypsrig::reports {

namespace {
constexpr Outcome kOutcomes[] = {Outcome::kPass,    Outcome::kFail,    Outcome::kError,
                                 Outcome::kAborted, Outcome::kTimeout, Outcome::kRunning,
                                 Outcome::kSkip,    Outcome::kUnset};
constexpr LogLevel kLevels[] = {LogLevel::kNotSet,  LogLevel::kDebug, LogLevel::kInfo,
                                LogLevel::kWarning, LogLevel::kError, LogLevel::kCritical};
}  // namespace

const char* to_string(Outcome o) {
  switch (o) {
    case Outcome::kPass:
      return "PASS";
    case Outcome::kFail:
      return "FAIL";
    case Outcome::kError:
      return "ERROR";
    case Outcome::kAborted:
      return "ABORTED";
    case Outcome::kTimeout:
      return "TIMEOUT";
    case Outcome::kRunning:
      return "RUNNING";
    case Outcome::kSkip:
      return "SKIP";
    case Outcome::kUnset:
      return "UNSET";
  }
  return "UNSET";
}

std::optional<Outcome> parse_outcome(std::string_view text) {
  for (Outcome o : kOutcomes)
    if (text == to_string(o)) return o;
  return std::nullopt;
}

const char* to_string(LogLevel l) {
  switch (l) {
    case LogLevel::kNotSet:
      return "NOTSET";
    case LogLevel::kDebug:
      return "DEBUG";
    case LogLevel::kInfo:
      return "INFO";
    case LogLevel::kWarning:
      return "WARNING";
    case LogLevel::kError:
      return "ERROR";
    case LogLevel::kCritical:
      return "CRITICAL";
  }
  return "NOTSET";
}

std::optional<LogLevel> parse_log_level(std::string_view text) {
  for (LogLevel l : kLevels)
    if (text == to_string(l)) return l;
  return std::nullopt;
}

std::string Decision::describe_acceptance() const {
  // Shown, not computed with: 4 significant digits, like the measured values.
  const auto g = [](double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%.4g", v);
    return std::string(b);
  };
  if (acceptance_min && acceptance_max)
    return "[" + g(*acceptance_min) + ", " + g(*acceptance_max) + "]";
  if (acceptance_max) return "<= " + g(*acceptance_max);
  if (acceptance_min) return ">= " + g(*acceptance_min);
  return "-";
}

}  // namespace ypsrig::reports
