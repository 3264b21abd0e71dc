// Helpers shared by the report tests: temp files, running commands, stripping
// volatile fields for golden comparisons.
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>

namespace ypsrig::reports::testing {

struct CommandResult {
  int code = -1;
  std::string output;
};

inline CommandResult run_command(const std::string& cmd) {
  CommandResult r;
  FILE* p = ::popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return r;
  std::array<char, 512> buf{};
  while (std::fgets(buf.data(), buf.size(), p)) r.output += buf.data();
  const int st = ::pclose(p);
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline void write_file(const std::filesystem::path& p, const std::string& text) {
  std::ofstream(p, std::ios::binary) << text;
}

// Times, durations and host names replaced by "<volatile>": what a golden
// must not depend on.
inline std::string strip_volatile(std::string s) {
  static const std::regex kJsonTimes(
      R"re(("(start_time_millis|end_time_millis|station_start_ns|station_end_ns|t_ns|timestamp_millis)": )-?[0-9]+)re");
  static const std::regex kJsonUtc(R"re(("(started_utc|finished_utc)": )"[^"]*")re");
  static const std::regex kXmlAttrs(R"re(( (time|timestamp|hostname)=)"[^"]*")re");
  static const std::regex kIso(R"([0-9]{4}-[0-9]{2}-[0-9]{2}T[0-9:.]+Z)");
  static const std::regex kXmlDurations(
      R"re((<property name="(wall|station)_time_s" value=)"[^"]*")re");
  static const std::regex kStationTime(R"(station time [0-9.]+ s)");
  s = std::regex_replace(s, kJsonTimes, "$1\"<volatile>\"");
  s = std::regex_replace(s, kJsonUtc, "$1\"<volatile>\"");
  s = std::regex_replace(s, kXmlAttrs, "$1\"<volatile>\"");
  s = std::regex_replace(s, kIso, "<volatile>");
  s = std::regex_replace(s, kXmlDurations, "$1\"<volatile>\"");
  s = std::regex_replace(s, kStationTime, "station time <volatile> s");
  return s;
}

}  // namespace ypsrig::reports::testing
