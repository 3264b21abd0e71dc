#include "ypsrig/results/spc.hpp"

#include <nlohmann/json.hpp>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace ypsrig::results {

namespace {

// Cp and Cpk without a spread or a limit.
constexpr double kUndefined = std::numeric_limits<double>::quiet_NaN();

nlohmann::json num(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json();
}

// Capability index against the limits present (Cp needs both).
void capability(double mean, double sigma, double lsl, double usl, double& cp, double& cpk) {
  cp = cpk = kUndefined;
  if (!(sigma > 0)) return;
  if (!std::isnan(lsl) && !std::isnan(usl)) cp = (usl - lsl) / (6 * sigma);
  const double upper = std::isnan(usl) ? kUndefined : (usl - mean) / (3 * sigma);
  const double lower = std::isnan(lsl) ? kUndefined : (mean - lsl) / (3 * sigma);
  cpk = std::isnan(upper) ? lower : std::isnan(lower) ? upper : std::min(upper, lower);
}

std::string esc(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '<':
        o += "&lt;";
        break;
      case '>':
        o += "&gt;";
        break;
      case '&':
        o += "&amp;";
        break;
      case '"':
        o += "&quot;";
        break;
      default:
        o += c;
    }
  }
  return o;
}

std::string g(double v) {
  return std::isfinite(v) ? fmt::format("{:.4g}", v) : "&ndash;";
}

}  // namespace

const char* rule_text(int rule) {
  switch (rule) {
    case 1:
      return "one sample beyond 3 sigma";
    case 2:
      return "2 of 3 successive samples beyond 2 sigma, same side";
    case 3:
      return "4 of 5 successive samples beyond 1 sigma, same side";
    case 4:
      return "8 successive samples on one side of the mean";
  }
  return "?";
}

SpcSummary spc_summary(const std::vector<SpcSample>& samples, std::size_t baseline) {
  SpcSummary s;
  s.samples = samples.size();
  std::vector<double> x;
  std::vector<std::size_t> at;  // sample index of each measured value
  std::size_t passed = 0;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    passed += samples[i].pass ? 1 : 0;
    if (std::isfinite(samples[i].value)) {
      x.push_back(samples[i].value);
      at.push_back(i);
    }
  }
  s.measured = x.size();
  s.yield = samples.empty() ? kUndefined
                            : static_cast<double>(passed) / static_cast<double>(samples.size());
  s.lsl = samples.empty() || !samples.back().lsl ? kUndefined : *samples.back().lsl;
  s.usl = samples.empty() || !samples.back().usl ? kUndefined : *samples.back().usl;
  const double n = static_cast<double>(x.size());
  s.baseline = baseline == 0 || baseline > x.size() ? x.size() : baseline;
  if (x.size() < 2) {
    s.mean = s.center = x.empty() ? kUndefined : x[0];
    s.sigma_overall = s.sigma_within = s.ucl = s.lcl = s.cp = s.cpk = s.pp = s.ppk = kUndefined;
    return s;
  }
  // Mean and within-sigma of the first m values.
  auto mean_of = [&](std::size_t m) {
    double sum = 0;
    for (std::size_t i = 0; i < m; ++i) sum += x[i];
    return sum / static_cast<double>(m);
  };
  auto within_of = [&](std::size_t m) {
    double mr = 0;
    for (std::size_t i = 1; i < m; ++i) mr += std::abs(x[i] - x[i - 1]);
    return m < 2 ? kUndefined : mr / static_cast<double>(m - 1) / kD2ForRangesOfTwo;
  };
  s.mean = mean_of(x.size());
  double ss = 0;
  for (double v : x) ss += (v - s.mean) * (v - s.mean);
  s.sigma_overall = std::sqrt(ss / (n - 1));
  s.sigma_within = within_of(x.size());
  capability(s.mean, s.sigma_within, s.lsl, s.usl, s.cp, s.cpk);
  capability(s.mean, s.sigma_overall, s.lsl, s.usl, s.pp, s.ppk);
  s.center = mean_of(s.baseline);
  const double sigma_chart = within_of(s.baseline);
  s.ucl = s.center + 3 * sigma_chart;
  s.lcl = s.center - 3 * sigma_chart;
  if (!(sigma_chart > 0)) return s;

  // z in within-sigma. A rule over the `window` values ending at i holds when
  // `needed` of them, sample i among them, lie beyond `k` sigma on one side
  // (k = 0: strictly on that side).
  std::vector<double> z(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) z[i] = (x[i] - s.center) / sigma_chart;
  auto rule = [&](std::size_t i, std::size_t window, std::size_t needed, double k) {
    if (i + 1 < window) return false;
    for (double side : {1.0, -1.0}) {
      if (!(side * z[i] > k)) continue;
      std::size_t count = 0;
      for (std::size_t j = i + 1 - window; j <= i; ++j) count += side * z[j] > k ? 1 : 0;
      if (count >= needed) return true;
    }
    return false;
  };
  for (std::size_t i = 0; i < x.size(); ++i) {
    const bool hit[4] = {std::abs(z[i]) > 3, rule(i, 3, 2, 2), rule(i, 5, 4, 1), rule(i, 8, 8, 0)};
    for (int r = 0; r < 4; ++r)
      if (hit[r]) s.violations.push_back({r + 1, at[i]});
  }
  return s;
}

std::string spc_json(const SpcQuery& q, const std::vector<SpcSample>& samples,
                     const SpcSummary& s) {
  nlohmann::json j;
  j["measurement"] = q.measurement;
  j["station"] = q.station.empty() ? nlohmann::json() : nlohmann::json(q.station);
  j["samples"] = s.samples;
  j["measured"] = s.measured;
  j["mean"] = num(s.mean);
  j["sigma_overall"] = num(s.sigma_overall);
  j["sigma_within"] = num(s.sigma_within);
  j["baseline"] = s.baseline;
  j["center"] = num(s.center);
  j["ucl"] = num(s.ucl);
  j["lcl"] = num(s.lcl);
  j["lsl"] = num(s.lsl);
  j["usl"] = num(s.usl);
  j["cp"] = num(s.cp);
  j["cpk"] = num(s.cpk);
  j["pp"] = num(s.pp);
  j["ppk"] = num(s.ppk);
  j["yield"] = num(s.yield);
  j["first_utc"] = samples.empty() ? nlohmann::json() : nlohmann::json(samples.front().started_utc);
  j["last_utc"] = samples.empty() ? nlohmann::json() : nlohmann::json(samples.back().started_utc);
  j["violations"] = nlohmann::json::array();
  for (const auto& v : s.violations) {
    const auto& smp = samples[v.sample];
    j["violations"].push_back({{"rule", v.rule},
                               {"description", rule_text(v.rule)},
                               {"sample", v.sample},
                               {"value", num(smp.value)},
                               {"run_uuid", smp.run_uuid},
                               {"station", smp.station},
                               {"started_utc", smp.started_utc}});
  }
  return j.dump(2) + "\n";
}

std::string spc_html(const SpcQuery& q, const std::vector<SpcSample>& samples,
                     const SpcSummary& s) {
  // The chart: samples in time order along x, value along y, with the centre
  // line, control limits (solid) and specification limits (dashed).
  constexpr double kW = 760, kH = 300, kL = 60, kR = 70, kT = 20, kB = 30;
  double y0 = std::numeric_limits<double>::infinity(), y1 = -y0;
  for (const auto& smp : samples)
    if (std::isfinite(smp.value)) y0 = std::min(y0, smp.value), y1 = std::max(y1, smp.value);
  for (double v : {s.ucl, s.lcl, s.lsl, s.usl})
    if (std::isfinite(v)) y0 = std::min(y0, v), y1 = std::max(y1, v);
  if (!std::isfinite(y0)) y0 = 0, y1 = 1;
  if (y1 - y0 <= 0) y0 -= 0.5, y1 += 0.5;
  const double pad = (y1 - y0) * 0.05;
  y0 -= pad, y1 += pad;
  const double nx = std::max<double>(1, static_cast<double>(samples.size()) - 1);
  auto X = [&](std::size_t i) { return kL + static_cast<double>(i) / nx * (kW - kL - kR); };
  auto Y = [&](double v) { return kH - kB - (v - y0) / (y1 - y0) * (kH - kT - kB); };
  std::vector<bool> flagged(samples.size(), false);
  for (const auto& v : s.violations) flagged[v.sample] = true;

  std::ostringstream svg;
  svg << fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"chart\" viewBox=\"0 0 {0} {1}\" "
      "width=\"{0}\" height=\"{1}\" role=\"img\"><rect width=\"{0}\" height=\"{1}\" "
      "fill=\"#fff\"/>",
      kW, kH);
  auto hline = [&](double v, const char* label, const char* style) {
    if (!std::isfinite(v)) return;
    svg << fmt::format(
        "<line x1=\"{0:.1f}\" x2=\"{1:.1f}\" y1=\"{2:.1f}\" y2=\"{2:.1f}\" {3}/><text "
        "x=\"{4:.1f}\" "
        "y=\"{5:.1f}\" font-size=\"11\">{6} {7}</text>",
        kL, kW - kR, Y(v), style, kW - kR + 4, Y(v) + 4, label, g(v));
  };
  hline(s.center, "CL", "stroke=\"#333\"");
  hline(s.ucl, "UCL", "stroke=\"#c60\"");
  hline(s.lcl, "LCL", "stroke=\"#c60\"");
  hline(s.usl, "USL", "stroke=\"#c00\" stroke-dasharray=\"6 4\"");
  hline(s.lsl, "LSL", "stroke=\"#c00\" stroke-dasharray=\"6 4\"");
  svg << fmt::format(
      "<line x1=\"{0}\" x2=\"{0}\" y1=\"{1}\" y2=\"{2}\" stroke=\"#999\"/><text x=\"4\" "
      "y=\"{3:.1f}\" font-size=\"11\">{4}</text><text x=\"4\" y=\"{5:.1f}\" "
      "font-size=\"11\">{6}</text>",
      kL, kT, kH - kB, Y(y1) + 10, g(y1), Y(y0), g(y0));
  std::string path;
  for (std::size_t i = 0; i < samples.size(); ++i)
    if (std::isfinite(samples[i].value))
      path += fmt::format("{}{:.1f},{:.1f}", path.empty() ? "M" : " L", X(i), Y(samples[i].value));
  if (!path.empty())
    svg << "<path d=\"" << path << "\" fill=\"none\" stroke=\"#36c\" stroke-width=\"1\"/>";
  for (std::size_t i = 0; i < samples.size(); ++i)
    if (std::isfinite(samples[i].value))
      svg << fmt::format(
          "<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"{}\" fill=\"{}\"><title>{} {} "
          "{}</title></circle>",
          X(i), Y(samples[i].value), flagged[i] ? 3.5 : 2, flagged[i] ? "#c00" : "#36c",
          esc(samples[i].started_utc), esc(samples[i].station), g(samples[i].value));
  svg << fmt::format(
      "<text x=\"{:.1f}\" y=\"{:.1f}\" font-size=\"11\" text-anchor=\"middle\">samples in time "
      "order ({} to {})</text></svg>",
      (kL + kW - kR) / 2, kH - 8, samples.empty() ? "" : esc(samples.front().started_utc),
      samples.empty() ? "" : esc(samples.back().started_utc));

  std::ostringstream o;
  o << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>SPC "
    << esc(q.measurement) << "</title><style>"
    << "body{font-family:sans-serif;max-width:800px;margin:1em auto;color:#222}"
       "table{border-collapse:collapse}td,th{padding:2px 8px;border-bottom:1px solid #ddd;"
       "text-align:left}.bad{color:#c00}@media print{svg{break-inside:avoid}}"
    << "</style></head><body>\n<h1>SPC: " << esc(q.measurement) << "</h1>\n<p>"
    << (q.station.empty() ? "all stations" : "station " + esc(q.station)) << ", " << s.samples
    << " samples (" << s.measured << " measured)</p>\n"
    << svg.str() << "\n<table>"
    << fmt::format(
           "<tr><th>mean</th><td>{}</td><th>&sigma; within</th><td>{}</td><th>&sigma; "
           "overall</th><td>{}</td></tr><tr><th>Cp</th><td>{}</td><th>Cpk</th><td>{}</td>"
           "<th>Pp / Ppk</th><td>{} / {}</td></tr><tr><th>LSL</th><td>{}</td><th>USL</th><td>{}"
           "</td><th>yield</th><td>{}</td></tr>",
           g(s.mean), g(s.sigma_within), g(s.sigma_overall), g(s.cp), g(s.cpk), g(s.pp), g(s.ppk),
           g(s.lsl), g(s.usl),
           std::isfinite(s.yield) ? fmt::format("{:.2f} %", 100 * s.yield) : "&ndash;")
    << "</table>\n<h2>Run rules</h2>\n";
  if (s.violations.empty())
    o << "<p>No run rule violated.</p>\n";
  else {
    o << "<table><tr><th>time "
         "(UTC)</th><th>station</th><th>value</th><th>rule</th><th>run</th></tr>";
    for (const auto& v : s.violations) {
      const auto& smp = samples[v.sample];
      o << fmt::format(
          "<tr class=\"bad\"><td>{}</td><td>{}</td><td>{}</td><td>{}: {}</td><td>{}</td></tr>",
          esc(smp.started_utc), esc(smp.station), g(smp.value), v.rule, rule_text(v.rule),
          esc(smp.run_uuid));
    }
    o << "</table>\n";
  }
  o << "</body></html>\n";
  return o.str();
}

}  // namespace ypsrig::results
