#include "console.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <iostream>

#include <fmt/format.h>

namespace ypsrig::cli {

std::string format_duration(double seconds) {
  if (!(seconds > 0)) return "0 ms";
  if (seconds < 0.01) return fmt::format("{:.1f} ms", seconds * 1e3);
  if (seconds < 1) return fmt::format("{:.0f} ms", seconds * 1e3);
  if (seconds < 60) return fmt::format("{:.1f} s", seconds);
  const auto whole = static_cast<long long>(std::llround(seconds));
  if (whole < 3600) return fmt::format("{} min {:02d} s", whole / 60, whole % 60);
  return fmt::format("{} h {:02d} min", whole / 3600, (whole % 3600) / 60);
}

bool colour_for(int fd) {
  const char* no_colour = std::getenv("NO_COLOR");
  return ::isatty(fd) != 0 && (no_colour == nullptr || *no_colour == '\0');
}

std::string paint(const std::string& text, rig::journal::Outcome o, bool marginal, bool colour) {
  if (!colour) return text;
  using rig::journal::Outcome;
  const char* sgr = o == Outcome::kPass   ? (marginal ? "33" : "32")
                    : o == Outcome::kFail ? "31"
                                          : "1;31";
  return fmt::format("\033[{}m{}\033[0m", sgr, text);
}

RunConsole::RunConsole(const drivers::Clock& station_clock, bool simulated)
    : station_(station_clock),
      simulated_(simulated),
      err_terminal_(::isatty(STDERR_FILENO) != 0),
      err_colour_(colour_for(STDERR_FILENO)),
      station_t0_(station_clock.now()),
      wall_t0_(WallClock::now()) {}

std::string RunConsole::both(double station_s, double wall_s) const {
  if (!simulated_) return "wall " + format_duration(wall_s);
  return "station " + format_duration(station_s) + ", wall " + format_duration(wall_s);
}

std::string RunConsole::elapsed() const {
  return both(std::chrono::duration<double>(station_.now() - station_t0_).count(),
              std::chrono::duration<double>(WallClock::now() - wall_t0_).count());
}

void RunConsole::step_begins(const std::string& step) {
  started_[step] = {station_.now(), WallClock::now()};
}

void RunConsole::step(const rig::engine::StepReport& s) {
  const auto it = started_.find(s.step);
  const Start t0 = it == started_.end() ? Start{station_t0_, wall_t0_} : it->second;
  const double station_s = std::chrono::duration<double>(station_.now() - t0.station).count();
  const double wall_s = std::chrono::duration<double>(WallClock::now() - t0.wall).count();
  std::cerr << "[" << ++steps_ << "] " << s.section << " " << s.step << " (" << s.kind
            << ", attempt " << s.attempts << "): "
            << paint(std::string(to_string(s.outcome)) + (s.marginal() ? " marginal" : ""),
                     s.outcome, s.marginal(), err_colour_)
            << "  " << both(station_s, wall_s) << (s.message.empty() ? "" : "  -- " + s.message)
            << "\n";
}

void RunConsole::pose(const std::string& step, std::int64_t k, std::int64_t n) {
  if (!err_terminal_ && k != n) return;
  const auto it = started_.find(step);
  const Start t0 = it == started_.end() ? Start{station_t0_, wall_t0_} : it->second;
  const double wall_s = std::chrono::duration<double>(WallClock::now() - t0.wall).count();
  const double station_s = std::chrono::duration<double>(station_.now() - t0.station).count();
  std::string line =
      fmt::format("    {}: pose {} of {}, {} elapsed", step, k, n, format_duration(wall_s));
  if (k < n && k > 0) line += ", ETA " + format_duration(wall_s / double(k) * double(n - k));
  if (simulated_) line += " (station time " + format_duration(station_s) + ")";
  // "\033[K" clears what a longer previous line left on a terminal.
  std::cerr << (err_terminal_ ? "\r" : "") << line << (err_terminal_ ? "\033[K" : "")
            << (k == n ? "\n" : "") << std::flush;
}

}  // namespace ypsrig::cli
