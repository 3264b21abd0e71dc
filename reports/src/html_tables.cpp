// The HTML report's tables beside the page's main ones: calibration and
// models in use, uncertainty budgets, pose error statistics.
#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>
#include <string>

#include "html_parts.hpp"

namespace ypsrig::reports::html {

namespace {

std::string source_text(const SensorModelInfo& m) {
  if (m.source == "rig") return "the rig file's nominal sensor (not calibrated)";
  if (m.source == "calibration") return "calibration file";
  return "calibrate step '" + m.step + "' (attempt " + std::to_string(m.attempt) + ")";
}

std::string pose_text(const Pose& p) {
  const double w = std::clamp(p[3], -1.0, 1.0);
  const double angle = 2 * std::acos(std::abs(w)) * 180 / std::numbers::pi;
  return fmt(p[0], "%.3f") + ", " + fmt(p[1], "%.3f") + ", " + fmt(p[2], "%.3f") + " mm; " +
         fmt(angle, "%.4f") + " deg";
}

std::string summary_cells(const solver::ErrorSummary& e, const char* f) {
  return "<td class=\"n\">" + std::to_string(e.n) + "</td><td class=\"n\">" + fmt(e.mean, f) +
         "</td><td class=\"n\">" + fmt(e.sd, f) + "</td><td class=\"n\">" + fmt(e.max, f) +
         "</td><td class=\"n\">" + fmt(e.p95, f) + "</td>";
}

}  // namespace

// The limits with the marginal band: "[0, 3]; marginal above 2.8".
std::string limits_text(const Limits& l) {
  std::string s = l.describe();
  if (l.marginal > 0 && l.equals && !l.min && !l.max)
    s += "; marginal beyond \u00b1" + num(l.tolerance - l.marginal);
  if (l.marginal > 0 && (l.min || l.max)) {
    s += "; marginal";
    if (l.min) s += " below " + num(*l.min + l.marginal);
    if (l.min && l.max) s += " or";
    if (l.max) s += " above " + num(*l.max - l.marginal);
  }
  return s;
}

const char* level_class(LogLevel level) {
  return level == LogLevel::kError ? "error" : level == LogLevel::kWarning ? "marg" : "";
}

// The calibration in use at the start of the run, beside the verdict.
void calibration_block(std::ostringstream& o, const Record& r) {
  if (r.sensor_models.empty()) return;
  const auto& m = r.sensor_models.front();
  o << "<h2>Calibration in use</h2><table><tr><th>Source</th><td>" << esc(source_text(m))
    << "</td></tr><tr><th>File</th><td>" << esc(m.path.empty() ? "-" : m.path)
    << "</td></tr><tr><th>SHA-256</th><td><code>" << esc(m.sha256.empty() ? "-" : m.sha256)
    << "</code></td></tr><tr><th>Date</th><td>" << esc(m.created_utc.empty() ? "-" : m.created_utc)
    << "</td></tr><tr><th>Model</th><td>" << esc(m.model) << "</td></tr>";
  if (m.source != "rig")
    o << "<tr><th>Points</th><td>" << m.points << "</td></tr><tr><th>Design check</th><td>"
      << esc(m.design_verdict + (m.design_message.empty() ? "" : ": " + m.design_message))
      << "</td></tr>";
  double worst = kNaN;
  for (const auto& u : m.units)
    if (std::isfinite(u.rms_px))
      worst = std::isfinite(worst) ? std::max(worst, u.rms_px) : u.rms_px;
  o << "<tr><th>Worst unit RMS (px)</th><td>" << num(worst) << "</td></tr></table>\n";
}

// Every sensor model and X/Y the run measured with, in the order they took effect.
void models_section(std::ostringstream& o, const Record& r) {
  if (r.sensor_models.size() > 1) {
    o << "<h2>Sensor models in use</h2><table><tr><th>#</th><th>Source</th><th>Model</th>"
         "<th>Points</th><th>Design</th><th>X/Y jointly</th><th>Unit RMS (px)</th><th>File</th>"
         "</tr>";
    for (std::size_t i = 0; i < r.sensor_models.size(); ++i) {
      const auto& m = r.sensor_models[i];
      std::string rms;
      for (const auto& u : m.units) rms += (rms.empty() ? "" : ", ") + num(u.rms_px);
      o << "<tr><td class=\"n\">" << i + 1 << "</td><td>" << esc(source_text(m)) << "</td><td>"
        << esc(m.model) << "</td><td class=\"n\">" << m.points << "</td><td>"
        << esc(m.design_verdict) << "</td><td>" << (m.joint_mount_base ? "yes" : "no")
        << "</td><td>" << rms << "</td><td>" << esc(m.path) << "</td></tr>";
    }
    o << "</table>\n";
  }
  if (!r.placements.empty()) {
    o << "<h2>Mount X and base Y in use</h2><table><tr><th>#</th><th>Source</th><th>Step</th>"
         "<th>X = T_flange_body (t; angle)</th><th>Y = T_world_base (t; angle)</th>"
         "<th>Fit RMS (mm)</th></tr>";
    for (std::size_t i = 0; i < r.placements.size(); ++i) {
      const auto& p = r.placements[i];
      o << "<tr><td class=\"n\">" << i + 1 << "</td><td>" << esc(p.source) << "</td><td>"
        << esc(p.step) << "</td><td>" << pose_text(p.mount) << "</td><td>" << pose_text(p.base)
        << "</td><td class=\"n\">" << num(p.rms_mm) << "</td></tr>";
    }
    o << "</table>\n";
  }
}

// "guarded (w = 1 U)" / "simple".
std::string decision_text(const Decision& d) {
  if (d.rule != "guarded") return d.rule;
  return d.rule + " (w = " + format_double(d.guard_band) + " U)";
}

// Every measurement with an uncertainty: its budget, the lines combined in
// quadrature to the standard uncertainty u, and U = k u.
void write_budget_table(std::ostream& o, const Record& r) {
  bool any = false;
  for (const auto& p : r.phases)
    for (const auto& m : p.measurements) any = any || m.uncertainty.has_value();
  if (!any) return;
  o << "<h2>Uncertainty budgets</h2><p>Standard uncertainties per source, combined in "
       "quadrature; U = k u with k = 2 (95 %). Method: README, \"Uncertainty and decision "
       "rules\".</p><table><tr><th>Step</th><th>#</th><th>Measurement</th><th>Source</th>"
       "<th>u</th><th>Share of u&sup2;</th></tr>";
  for (const auto& p : r.phases)
    for (const auto& m : p.measurements) {
      if (!m.uncertainty) continue;
      const auto& u = *m.uncertainty;
      for (const auto& b : u.budget)
        o << "<tr><td>" << esc(p.name) << "</td><td class=\"n\">" << p.attempt << "</td><td>"
          << esc(m.name) << "</td><td>" << esc(b.source) << "</td><td class=\"n\">"
          << fmt(b.standard, "%.3g") << " " << esc(m.units.suffix) << "</td><td class=\"n\">"
          << fmt(u.standard > 0 ? 100 * b.standard * b.standard / (u.standard * u.standard) : 0,
                 "%.1f")
          << " %</td></tr>";
      o << "<tr><th colspan=\"3\">" << esc(m.name) << "</th><th>combined u / U</th><td "
        << "class=\"n\">" << fmt(u.standard, "%.3g") << " / " << fmt(u.expanded, "%.3g") << " "
        << esc(m.units.suffix) << "</td><td>k = " << fmt(u.coverage_factor, "%g") << "</td></tr>";
    }
  o << "</table>\n";
}

// ASTM E2919-style statistics of every phase with solved poses.
void write_statistics_table(std::ostream& o, const Record& r) {
  std::string rows;
  for (const auto& p : r.phases) {
    const auto st = phase_statistics(p);
    if (!st) continue;
    const std::string step = esc(p.name) + (p.attempt > 1 ? " #" + std::to_string(p.attempt) : "");
    const auto row = [&](const std::string& what, const solver::ErrorSummary& e, const char* f) {
      rows += "<tr><td>" + step + "</td><td>" + what + "</td>" + summary_cells(e, f) + "</tr>";
    };
    row("translation error (mm)", st->translation_mm, "%.4g");
    row("rotation error (deg)", st->rotation_deg, "%.3g");
    for (const auto& b : st->depth_bands) {
      const std::string band =
          " z " + format_double(b.z_from_mm) + "&ndash;" + format_double(b.z_to_mm) + " mm";
      row("translation error (mm)," + band, b.translation_mm, "%.4g");
      row("rotation error (deg)," + band, b.rotation_deg, "%.3g");
    }
    row("relative distance error (mm)", st->relative_distance_mm, "%.4g");
    row("relative angle error (deg)", st->relative_angle_deg, "%.3g");
    for (const auto& rp : st->repeatability)
      rows += "<tr><td>" + step + "</td><td>repeatability of plan pose " +
              std::to_string(rp.plan_index) +
              " (sd: position mm / attitude deg)</td><td "
              "class=\"n\">" +
              std::to_string(rp.n) + "</td><td class=\"n\" colspan=\"4\">" +
              fmt(rp.position_sd_mm, "%.3g") + " / " + fmt(rp.attitude_sd_deg, "%.3g") +
              "</td></tr>";
  }
  if (rows.empty()) return;
  o << "<h2>Pose error statistics (ASTM E2919 style)</h2><p>Against the stage's reference; "
       "relative errors between consecutive poses do not depend on the base Y; p95: nearest "
       "rank.</p><table><tr><th>Step</th><th>Quantity</th><th>n</th><th>Mean</th><th>SD</th>"
       "<th>Max</th><th>P95</th></tr>"
    << rows << "</table>\n";
}

}  // namespace ypsrig::reports::html
