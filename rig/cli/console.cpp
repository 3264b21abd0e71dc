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

RunConsole::RunConsole(bool progress)
    : progress_(progress),
      err_terminal_(::isatty(STDERR_FILENO) != 0),
      err_colour_(colour_for(STDERR_FILENO)),
      wall_t0_(WallClock::now()) {}

std::string RunConsole::both(double station_s, double wall_s) const {
  if (!simulated_) return "wall " + format_duration(wall_s);
  return "station " + format_duration(station_s) + ", wall " + format_duration(wall_s);
}

double RunConsole::station_since(drivers::Nanoseconds t0) const {
  return station_ ? std::chrono::duration<double>(station_->now() - t0).count() : 0.0;
}

std::string RunConsole::elapsed() const {
  return both(station_since(station_t0_),
              std::chrono::duration<double>(WallClock::now() - wall_t0_).count());
}

void RunConsole::run_started(const rig::RunStarted& e) {
  station_ = e.station_clock;
  simulated_ = e.simulated;
  station_t0_ = station_ ? station_->now() : drivers::Nanoseconds{0};
  wall_t0_ = WallClock::now();
  if (e.resumed_from)
    std::cerr << "resuming run " << *e.resumed_from << " as run " << e.run << ": "
              << e.replayed_poses << " poses from the journal"
              << (e.replayed_poses == 0 ? ""
                  : e.exact_resume      ? "; the rig's state is restored after them (exact resume)"
                                        : "; the rig continues as it is (no state to restore)")
              << "\n";
}

void RunConsole::step_begins(const rig::StepBegins& e) {
  started_[e.step] = {station_ ? station_->now() : drivers::Nanoseconds{0}, WallClock::now()};
}

void RunConsole::step_ends(const rig::engine::StepReport& s) {
  if (!progress_) return;
  const auto it = started_.find(s.step);
  const Start t0 = it == started_.end() ? Start{station_t0_, wall_t0_} : it->second;
  const double wall_s = std::chrono::duration<double>(WallClock::now() - t0.wall).count();
  std::cerr << "[" << ++steps_ << "] " << s.section << " " << s.step << " (" << s.kind
            << ", attempt " << s.attempts << "): "
            << paint(std::string(to_string(s.outcome)) + (s.marginal() ? " marginal" : ""),
                     s.outcome, s.marginal(), err_colour_)
            << "  " << both(station_since(t0.station), wall_s)
            << (s.message.empty() ? "" : "  -- " + s.message) << "\n";
}

void RunConsole::pose_committed(const rig::PoseCommitted& e) {
  const auto k = e.pose.done, n = e.pose.total;
  if (!progress_ || (!err_terminal_ && k != n)) return;
  const auto it = started_.find(e.pose.step);
  const Start t0 = it == started_.end() ? Start{station_t0_, wall_t0_} : it->second;
  const double wall_s = std::chrono::duration<double>(WallClock::now() - t0.wall).count();
  std::string line =
      fmt::format("    {}: pose {} of {}, {} elapsed", e.pose.step, k, n, format_duration(wall_s));
  if (k < n && k > 0) line += ", ETA " + format_duration(wall_s / double(k) * double(n - k));
  if (simulated_) line += " (station time " + format_duration(station_since(t0.station)) + ")";
  // "\033[K" clears what a longer previous line left on a terminal.
  std::cerr << (err_terminal_ ? "\r" : "") << line << (err_terminal_ ? "\033[K" : "")
            << (k == n ? "\n" : "") << std::flush;
}

void RunConsole::step_timing(const rig::engine::StepTiming& t) {
  if (!progress_) return;
  std::cout << fmt::format(
      "    {}: station time {} s for {} poses, lower bound {:.2f} s (travel + settle {:.2f} "
      "s, captures {:.2f} s){}; travel {:.2f} s in the {} order, {:.2f} s as drawn\n",
      t.step, std::isnan(t.achieved_s) ? "n/a (resumed)" : fmt::format("{:.2f}", t.achieved_s),
      t.poses, t.lower_bound_s, t.travel_bound_s, t.capture_s,
      std::isnan(t.achieved_s) || t.lower_bound_s <= 0
          ? ""
          : fmt::format(", ratio {:.3f}", t.achieved_s / t.lower_bound_s),
      t.planned_travel_s, t.ordered ? "visit" : "written", t.drawn_travel_s);
}

}  // namespace ypsrig::cli
