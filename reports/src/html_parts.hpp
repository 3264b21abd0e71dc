// Inside the HTML report (reports/src/html*.cpp only): number formatting,
// the plots (html_plots.cpp) and the tables (html_tables.cpp) that the page
// (html.cpp) puts together. Not installed.
#pragma once

#include <cmath>
#include <cstdio>
#include <ostream>
#include <string>
#include <vector>

#include "text_util.hpp"
#include "ypsrig/reports/record.hpp"

namespace ypsrig::reports::html {

inline std::string esc(const std::string& s) {
  return detail::xml_escape(s, false);
}

inline std::string fmt(double v, const char* f = "%.4g") {
  if (!std::isfinite(v)) return "&ndash;";
  char buf[48];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}
// Every measured number in the report: 4 significant digits.
inline constexpr const char* kDigits = "%.4g";
inline std::string num(double v) {
  return fmt(v, kDigits);
}
inline std::string px(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", v);
  return buf;
}

inline const char* outcome_class(Outcome o) {
  switch (o) {
    case Outcome::kPass:
      return "pass";
    case Outcome::kFail:
      return "fail";
    case Outcome::kError:
    case Outcome::kAborted:
    case Outcome::kTimeout:
      return "error";
    default:
      return "other";
  }
}

// ---- plots (html_plots.cpp): inline SVG ------------------------------------

struct Sample {
  const PoseSample* pose;
  std::string phase;
};

// Poses of the measure steps (the accuracy evidence); of every step when the
// run has no measure step with poses.
std::vector<Sample> solved_samples(const Record& r);
std::string plot_error_per_pose(const std::vector<Sample>& s, double limit);
std::string plot_xy_vectors(const std::vector<Sample>& s);
std::string plot_depth_bands(const Record& r, const std::vector<Sample>& s);
std::string plot_histogram(const std::vector<Sample>& s);
std::string plot_fov(const Record& r, const std::vector<Sample>& s);
std::string plot_residuals(const Record& r);
// A track step's flashes: position and attitude error over time (with the
// errors' limits when the step has them), and the true and tracked paths in
// x-y. "" for a phase without flashes.
std::string plot_track_errors(const Phase& p);
std::string plot_track_path(const Phase& p);

struct Band {
  double lo = 0, hi = 0, mean = 0, max = 0;
  int n = 0;
};
std::vector<Band> depth_bands(const Record& r, const std::vector<Sample>& s);

// ---- tables (html_tables.cpp) ----------------------------------------------

// The limits with the marginal band: "[0, 3]; marginal above 2.8".
std::string limits_text(const Limits& l);
const char* level_class(LogLevel level);
// The calibration in use at the start of the run, beside the verdict.
void calibration_block(std::ostringstream& o, const Record& r);
// Every sensor model and X/Y the run measured with, in the order they took effect.
void models_section(std::ostringstream& o, const Record& r);
// "guarded (w = 1 U)" / "simple".
std::string decision_text(const Decision& d);
// Every measurement with an uncertainty: its budget, the lines combined in
// quadrature to the standard uncertainty u, and U = k u.
void write_budget_table(std::ostream& o, const Record& r);
// ASTM E2919-style statistics of every phase with solved poses.
void write_statistics_table(std::ostream& o, const Record& r);

}  // namespace ypsrig::reports::html
