// The self-contained HTML report: inline CSS and SVG only (no script, no
// fonts or images fetched), so it opens offline and prints on A4.
#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>

#include "html_parts.hpp"
#include "text_util.hpp"
#include "ypsrig/foundation/utc.hpp"
#include "ypsrig/reports/writers.hpp"

namespace ypsrig::reports {

namespace {

// Print: the browser prints its header and footer (date, title, URL, page
// numbers) in the page margin, so the page has none (@page margin 0) and
// the body's padding, repeated on every page (box-decoration-break: clone),
// is the margin instead.
const char* kCss = R"(
body{font-family:"DejaVu Sans",Arial,sans-serif;font-size:10pt;color:#111;margin:16px;max-width:190mm}
h1{font-size:15pt;margin:0 0 4px}h2{font-size:12pt;margin:14px 0 4px;border-bottom:1px solid #999}
table{border-collapse:collapse;margin:4px 0;font-size:8.5pt}td,th{border:1px solid #bbb;padding:2px 5px;text-align:left}
th{background:#eee}td.n{text-align:right;font-variant-numeric:tabular-nums}
.verdict{display:inline-block;font-size:18pt;font-weight:bold;padding:4px 14px;border-radius:4px;color:#fff}
.verdict.pass{background:#1a7f37}.verdict.fail{background:#c62828}.verdict.error{background:#8e24aa}.verdict.other{background:#777}
td.pass{color:#1a7f37;font-weight:bold}td.fail{color:#c62828;font-weight:bold}td.error{color:#8e24aa;font-weight:bold}
.marg{color:#b26a00;font-weight:bold}
.plots{display:flex;flex-wrap:wrap;gap:6px}.plot{border:1px solid #ccc}
.plot .pt{font-size:11px;font-weight:bold}.plot .tk{font-size:8px;fill:#333}.plot .al{font-size:9px}
.plot .grid{stroke:#e3e3e3;stroke-width:0.6}.plot .frame{fill:none;stroke:#444;stroke-width:0.8}
.plot .series{fill:none;stroke:#1f5fa8;stroke-width:1}.plot circle.pt{fill:#1f5fa8}
.plot .ubar{stroke:#1f5fa8;stroke-width:0.8;opacity:0.6}.plot circle.bad{fill:#c62828}.plot circle.led{fill:#f2b705;stroke:#6b5000;stroke-width:0.6}
.plot .limit{stroke:#c62828;stroke-dasharray:4 3;stroke-width:1}.plot .vec{stroke:#c62828;stroke-width:1}
.plot .bar{fill:#1f5fa8}.plot .bar2{fill:#9db9de}
.plot .lg{font-size:8px}
.note{font-size:8.5pt;color:#444;margin:2px 0}
@page{size:A4;margin:0}
@media print{body{margin:0;padding:12mm;box-decoration-break:clone;-webkit-box-decoration-break:clone;max-width:none}h2{break-after:avoid}table,svg{break-inside:avoid}.plots{gap:3mm}.plot{width:88mm;height:auto}}
)";

}  // namespace

using namespace html;  // this file's own parts

std::string to_html(const Record& r) {
  std::ostringstream o;
  const auto meta = [&](const std::string& k) {
    const auto it = r.metadata.find(k);
    return it == r.metadata.end() ? std::string() : it->second;
  };
  o << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
    << "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; style-src "
       "'unsafe-inline'; img-src data:\">"
    << "<title>" << esc(meta("procedure") + " " + r.dut_id + " " + to_string(r.outcome))
    << "</title><style>" << kCss << "</style></head><body>\n";
  // Identity and verdict first.
  o << "<h1>" << esc(meta("procedure")) << " &mdash; " << esc(r.dut_id) << "</h1>\n";
  o << "<div class=\"verdict " << outcome_class(r.outcome) << "\">" << to_string(r.outcome)
    << (r.marginal() ? " (marginal)" : "") << "</div>\n";
  std::int64_t station_ns = 0;
  for (const auto& p : r.phases)
    if (p.kind != "group") station_ns += p.duration_ns();
  o << "<table><tr><th>DUT</th><td>" << esc(r.dut_id) << "</td><th>Station</th><td>"
    << esc(r.station_id) << "</td></tr><tr><th>Start (wall time)</th><td>"
    << iso_utc(r.start_time_millis) << "</td><th>End (wall time)</th><td>"
    << iso_utc(r.end_time_millis) << "</td></tr><tr><th>Duration, wall time</th><td>"
    << detail::seconds((r.end_time_millis - r.start_time_millis) * 1000000)
    << " s</td><th>Steps, station time</th><td>" << detail::seconds(station_ns)
    << " s</td></tr></table>\n<p class=\"note\">Wall time: the computer's clock. Station time: "
       "the rig's clock, which times the steps (on the simulated rig a simulated clock that runs "
       "faster than the wall clock).</p>\n";
  // Why: the record's outcome details, then every step that did not pass.
  std::vector<std::pair<std::string, std::string>> why;
  for (const auto& d : r.outcome_details) why.push_back({d.code, d.description});
  for (const auto& p : r.phases) {
    if (p.outcome != Outcome::kFail && p.outcome != Outcome::kError &&
        p.outcome != Outcome::kAborted && p.outcome != Outcome::kTimeout)
      continue;
    std::string text = "step " + p.name + ", attempt " + std::to_string(p.attempt);
    std::string failed;
    for (const auto& m : p.measurements)
      if (m.outcome == Outcome::kFail)
        failed += (failed.empty() ? "" : "; ") + m.name + " = " + num(m.measured_value) +
                  (m.units.suffix.empty() ? "" : " " + m.units.suffix) + ", limit " +
                  m.limits.describe();
    if (!failed.empty()) text += ": " + failed;
    if (!p.message.empty())
      text += (failed.empty() ? ": " : " (") + p.message + (failed.empty() ? "" : ")");
    why.push_back({to_string(p.outcome), text});
  }
  if (!why.empty()) {
    o << "<table><tr><th>Code</th><th>Detail</th></tr>";
    for (const auto& [code, text] : why)
      o << "<tr><td>" << esc(code) << "</td><td>" << esc(text) << "</td></tr>";
    o << "</table>\n";
  }
  calibration_block(o, r);
  o << "<h2>Identity and traceability</h2><table>";
  for (const auto& [k, v] : r.metadata)
    // The calibration's keys are in the block above.
    if (r.sensor_models.empty() || !k.starts_with("calibration_"))
      o << "<tr><th>" << esc(k) << "</th><td>" << esc(v) << "</td></tr>";
  o << "</table>\n";

  // Measurements.
  o << "<h2>Measurements</h2><table><tr><th>Step</th><th>#</th><th>Measurement</th><th>Value</th>"
       "<th>U (k=2)</th><th>Unit</th><th>Limits</th><th>Rule</th><th>Acceptance limits</th>"
       "<th>P(false accept)</th><th>Statistic</th><th>Outcome</th></tr>";
  // The limit drawn on the error-per-pose plot: the position error's, else
  // the first max-statistic limit in mm.
  double point_limit = 0;
  for (const auto& p : r.phases)
    for (const auto& m : p.measurements)
      if (m.units.suffix == "mm" && m.limits.max && m.statistic == "max" &&
          (point_limit == 0 || m.name == "position_error_mm"))
        point_limit = *m.limits.max;
  for (const auto& p : r.phases)
    for (const auto& m : p.measurements) {
      o << "<tr><td>" << esc(p.name) << "</td><td class=\"n\">" << p.attempt << "</td><td>"
        << esc(m.name) << "</td><td class=\"n\">" << num(m.measured_value)
        << "</td><td class=\"n\">" << (m.uncertainty ? num(m.uncertainty->expanded) : "-")
        << "</td><td>" << esc(m.units.suffix) << "</td><td>" << esc(limits_text(m.limits))
        << "</td><td>" << esc(decision_text(m.decision)) << "</td><td>"
        << esc(m.decision.describe_acceptance()) << "</td><td class=\"n\">"
        << fmt(m.decision.pfa, "%.2g") << "</td><td>" << esc(m.statistic) << "</td><td class=\""
        << outcome_class(m.outcome) << "\">" << to_string(m.outcome)
        << (m.marginal ? " <span class=\"marg\">marginal</span>" : "")
        << (m.decision.outcome == "inconclusive" ? " <span class=\"marg\">inconclusive</span>" : "")
        << "</td></tr>";
    }
  o << "</table>\n";
  o << "<h2>Steps</h2><table><tr><th>Step</th><th>Kind</th><th>Group</th><th>Attempt</th>"
       "<th>Station time (s)</th><th>Poses</th><th>Outcome</th><th>Message</th></tr>";
  for (const auto& p : r.phases)
    o << "<tr><td>" << esc(p.name) << "</td><td>" << esc(p.kind) << "</td><td>" << esc(p.group)
      << "</td><td class=\"n\">" << p.attempt << "</td><td class=\"n\">"
      << (p.never_ran() ? std::string("&ndash;") : detail::seconds(p.duration_ns()))
      << "</td><td class=\"n\">" << p.poses.size() << "</td><td class=\""
      << outcome_class(p.outcome) << "\">" << to_string(p.outcome) << "</td><td>" << esc(p.message)
      << "</td></tr>";
  o << "</table>\n";

  // Plots.
  const auto s = solved_samples(r);
  o << "<h2>Plots</h2><div class=\"plots\">" << plot_error_per_pose(s, point_limit)
    << plot_xy_vectors(s) << plot_depth_bands(r, s) << plot_histogram(s) << plot_fov(r, s)
    << plot_residuals(r);
  for (const auto& p : r.phases) o << plot_track_errors(p) << plot_track_path(p);
  o << "</div>\n";
  // The conformity details after the plots: the first screen keeps verdict,
  // measurements and plots.
  write_budget_table(o, r);
  write_statistics_table(o, r);

  // Paper-style tables: per-axis error, fitted coefficients.
  o << "<h2>Error per axis (solved &minus; truth)</h2><table><tr><th>Axis</th><th>Mean</th>"
       "<th>RMS</th><th>Max |e|</th><th>Unit</th><th>Poses</th></tr>";
  const char* names[] = {"x", "y", "z", "|p|", "rotation"};
  for (int a = 0; a < 5; ++a) {
    double sum = 0, sq = 0, mx = 0;
    for (const auto& x : s) {
      const auto e = x.pose->position_error_mm();
      double v = a < 3    ? e[a]
                 : a == 3 ? x.pose->position_error_norm_mm()
                          : x.pose->rotation_error_rad() * 180 / std::numbers::pi;
      if (!std::isfinite(v)) v = 0;
      sum += v, sq += v * v, mx = std::max(mx, std::abs(v));
    }
    const double n = static_cast<double>(s.size());
    o << "<tr><th>" << names[a] << "</th><td class=\"n\">" << num(n > 0 ? sum / n : kNaN)
      << "</td><td class=\"n\">" << num(n > 0 ? std::sqrt(sq / n) : kNaN) << "</td><td class=\"n\">"
      << num(n > 0 ? mx : kNaN) << "</td><td>" << (a == 4 ? "deg" : "mm") << "</td><td class=\"n\">"
      << s.size() << "</td></tr>";
  }
  o << "</table>\n";
  if (const auto bands = depth_bands(r, s); !bands.empty()) {
    o << "<h2>Error by depth band</h2><p>Depth: the mean distance from the sensor to the LEDs it "
         "saw at the pose.</p><table><tr><th>from (mm)</th><th>to (mm)</th>"
         "<th>Poses</th><th>Mean |e| (mm)</th><th>Max |e| (mm)</th></tr>";
    for (const auto& b : bands)
      o << "<tr><td class=\"n\">" << fmt(b.lo, "%.0f") << "</td><td class=\"n\">"
        << fmt(b.hi, "%.0f") << "</td><td class=\"n\">" << b.n << "</td><td class=\"n\">"
        << num(b.n ? b.mean : kNaN) << "</td><td class=\"n\">" << num(b.n ? b.max : kNaN)
        << "</td></tr>";
    o << "</table>\n";
  }
  if (!r.sensor_units.empty()) {
    o << "<h2>Sensor model coefficients</h2><table><tr><th>Unit</th><th>Model</th>";
    std::vector<std::string> keys;
    for (const auto& u : r.sensor_units)
      for (const auto& [k, v] : u.parameters)
        if (std::find(keys.begin(), keys.end(), k) == keys.end()) keys.push_back(k);
    for (const auto& k : keys) o << "<th>" << esc(k) << "</th>";
    o << "<th>RMS (px)</th></tr>";
    for (const auto& u : r.sensor_units) {
      o << "<tr><td>" << esc(u.name) << "</td><td>" << esc(u.model) << "</td>";
      for (const auto& k : keys) {
        const auto it = u.parameters.find(k);
        o << "<td class=\"n\">" << (it == u.parameters.end() ? "" : fmt(it->second, "%.6g"))
          << "</td>";
      }
      o << "<td class=\"n\">" << num(u.rms_px) << "</td></tr>";
    }
    o << "</table>\n";
  }
  models_section(o, r);
  if (!r.attachments.empty()) {
    o << "<h2>Attachments</h2><table><tr><th>Name</th><th>Step</th><th>Path</th>"
         "<th>SHA-256</th></tr>";
    for (const auto& a : r.attachments)
      o << "<tr><td>" << esc(a.name) << "</td><td>"
        << (a.step.empty() ? std::string("(run input)")
                           : esc(a.step) + " #" + std::to_string(a.attempt))
        << "</td><td>" << esc(a.path) << "</td><td><code>" << esc(a.sha256) << "</code></td></tr>";
    o << "</table>\n";
  }
  if (!r.log_records.empty()) {
    o << "<h2>Log</h2><table><tr><th>Time</th><th>Level</th><th>Source</th><th>Message</th></tr>";
    for (const auto& l : r.log_records)
      o << "<tr><td>" << iso_utc(l.timestamp_millis) << "</td><td class=\"" << level_class(l.level)
        << "\">" << to_string(l.level) << "</td><td>" << esc(l.logger) << "</td><td>"
        << esc(l.message) << "</td></tr>";
    o << "</table>\n";
  }
  o << "</body></html>\n";
  return o.str();
}

}  // namespace ypsrig::reports
