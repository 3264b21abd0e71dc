// The self-contained HTML report: inline CSS and SVG only (no script, no
// fonts or images fetched), so it opens offline and prints on A4.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <numbers>
#include <set>
#include <sstream>

#include "text_util.hpp"
#include "ypsrig/foundation/utc.hpp"
#include "ypsrig/reports/writers.hpp"

namespace ypsrig::reports {

namespace {

std::string esc(const std::string& s) {
  return detail::xml_escape(s, false);
}

std::string fmt(double v, const char* f = "%.4g") {
  if (!std::isfinite(v)) return "&ndash;";
  char buf[48];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}
// Every measured number in the report: 4 significant digits.
constexpr const char* kDigits = "%.4g";
std::string num(double v) {
  return fmt(v, kDigits);
}
std::string px(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", v);
  return buf;
}

const char* outcome_class(Outcome o) {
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

// A rectangular SVG plot with linear axes and "nice" ticks.
class Plot {
 public:
  static constexpr double kW = 340, kH = 236, kL = 52, kR = 12, kT = 36, kB = 38;

  Plot(std::string title, std::string xlabel, std::string ylabel, double x0, double x1, double y0,
       double y1, bool equal_aspect = false)
      : title_(std::move(title)), xl_(std::move(xlabel)), yl_(std::move(ylabel)) {
    widen(x0, x1);
    widen(y0, y1);
    if (equal_aspect) {
      // Same mm per pixel on both axes (maps of the field of view).
      const double sx = (x1 - x0) / (kW - kL - kR), sy = (y1 - y0) / (kH - kT - kB);
      const double s = std::max(sx, sy);
      const double cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
      x0 = cx - s * (kW - kL - kR) / 2;
      x1 = cx + s * (kW - kL - kR) / 2;
      y0 = cy - s * (kH - kT - kB) / 2;
      y1 = cy + s * (kH - kT - kB) / 2;
    }
    x0_ = x0, x1_ = x1, y0_ = y0, y1_ = y1;
  }
  double X(double x) const { return kL + (x - x0_) / (x1_ - x0_) * (kW - kL - kR); }
  double Y(double y) const { return kH - kB - (y - y0_) / (y1_ - y0_) * (kH - kT - kB); }
  void add(const std::string& svg) { body_ += svg; }
  // Categories along x (bar charts): labels instead of numeric ticks.
  void x_categories(const std::vector<std::string>& labels) { categories_ = labels; }
  // A legend entry, top right inside the frame: a swatch of `cls`
  // ("bar", "bar2": squares; "led", "pt", "bad": dots; "limit", "vec": lines).
  void legend(const std::string& cls, const std::string& label) { legend_.push_back({cls, label}); }

  std::string render() const {
    std::ostringstream o;
    o << "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"plot\" viewBox=\"0 0 " << kW << " "
      << kH << "\" width=\"" << kW << "\" height=\"" << kH << "\" role=\"img\">";
    o << "<rect x=\"0\" y=\"0\" width=\"" << kW << "\" height=\"" << kH << "\" fill=\"#fff\"/>";
    o << "<text x=\"" << kW / 2 << "\" y=\"15\" text-anchor=\"middle\" class=\"pt\">" << esc(title_)
      << "</text>";
    for (std::size_t i = 0; i < categories_.size(); ++i)
      o << "<text x=\"" << px(X(static_cast<double>(i) + 0.5)) << "\" y=\"" << kH - kB + 12
        << "\" text-anchor=\"middle\" class=\"tk\">" << esc(categories_[i]) << "</text>";
    for (double t : categories_.empty() ? ticks(x0_, x1_) : std::vector<double>{}) {
      o << "<line x1=\"" << px(X(t)) << "\" x2=\"" << px(X(t)) << "\" y1=\"" << kT << "\" y2=\""
        << kH - kB << "\" class=\"grid\"/>";
      o << "<text x=\"" << px(X(t)) << "\" y=\"" << kH - kB + 12
        << "\" text-anchor=\"middle\" class=\"tk\">" << fmt(t, "%g") << "</text>";
    }
    for (double t : ticks(y0_, y1_)) {
      o << "<line x1=\"" << kL << "\" x2=\"" << kW - kR << "\" y1=\"" << px(Y(t)) << "\" y2=\""
        << px(Y(t)) << "\" class=\"grid\"/>";
      o << "<text x=\"" << kL - 4 << "\" y=\"" << px(Y(t) + 3)
        << "\" text-anchor=\"end\" class=\"tk\">" << fmt(t, "%g") << "</text>";
    }
    o << "<rect x=\"" << kL << "\" y=\"" << kT << "\" width=\"" << kW - kL - kR << "\" height=\""
      << kH - kT - kB << "\" class=\"frame\"/>";
    o << body_;
    // The legend: one row between the title and the frame, right-aligned,
    // so that it never hides data.
    double x = kW - kR;
    constexpr double kCharPx = 4.4, kRowY = 29;  // 8 px text
    for (auto it = legend_.rbegin(); it != legend_.rend(); ++it) {
      const auto& [cls, label] = *it;
      o << "<text x=\"" << px(x) << "\" y=\"" << px(kRowY) << "\" text-anchor=\"end\" class=\"lg\">"
        << esc(label) << "</text>";
      x -= kCharPx * static_cast<double>(label.size()) + 4;
      if (cls == "bar" || cls == "bar2")
        o << "<rect x=\"" << px(x - 7) << "\" y=\"" << px(kRowY - 7)
          << "\" width=\"7\" height=\"7\" class=\"" << cls << "\"/>";
      else if (cls == "limit" || cls == "vec")
        o << "<line x1=\"" << px(x - 12) << "\" x2=\"" << px(x) << "\" y1=\"" << px(kRowY - 3)
          << "\" y2=\"" << px(kRowY - 3) << "\" class=\"" << cls << "\"/>";
      else
        o << "<circle cx=\"" << px(x - 4) << "\" cy=\"" << px(kRowY - 3) << "\" r=\"2.6\" class=\""
          << cls << "\"/>";
      x -= 18;
    }
    o << "<text x=\"" << (kL + kW - kR) / 2 << "\" y=\"" << kH - 6
      << "\" text-anchor=\"middle\" class=\"al\">" << esc(xl_) << "</text>";
    o << "<text transform=\"translate(12," << (kT + kH - kB) / 2
      << ") rotate(-90)\" text-anchor=\"middle\" class=\"al\">" << esc(yl_) << "</text>";
    o << "</svg>";
    return o.str();
  }

 private:
  static void widen(double& a, double& b) {
    if (!std::isfinite(a) || !std::isfinite(b)) a = 0, b = 1;
    if (b - a < 1e-12) {
      const double m = std::max(std::abs(a) * 0.1, 1e-3);
      a -= m, b += m;
    } else {
      const double m = (b - a) * 0.05;
      a -= m, b += m;
    }
  }
  static std::vector<double> ticks(double a, double b) {
    const double raw = (b - a) / 5;
    const double mag = std::pow(10, std::floor(std::log10(raw)));
    double step = mag;
    for (double m : {1.0, 2.0, 5.0, 10.0})
      if (m * mag >= raw) {
        step = m * mag;
        break;
      }
    std::vector<double> t;
    for (double v = std::ceil(a / step) * step; v <= b + 1e-9 * step && t.size() < 20; v += step)
      t.push_back(std::abs(v) < step * 1e-9 ? 0.0 : v);
    return t;
  }
  std::string title_, xl_, yl_, body_;
  std::vector<std::string> categories_;
  std::vector<std::pair<std::string, std::string>> legend_;
  double x0_ = 0, x1_ = 1, y0_ = 0, y1_ = 1;
};

std::string circle(double x, double y, double r, const char* cls) {
  return "<circle cx=\"" + px(x) + "\" cy=\"" + px(y) + "\" r=\"" + px(r) + "\" class=\"" + cls +
         "\"/>";
}
std::string line(double x1, double y1, double x2, double y2, const char* cls) {
  return "<line x1=\"" + px(x1) + "\" y1=\"" + px(y1) + "\" x2=\"" + px(x2) + "\" y2=\"" + px(y2) +
         "\" class=\"" + cls + "\"/>";
}
std::string rect(double x0, double y0, double x1, double y1, const char* cls) {
  return "<rect x=\"" + px(std::min(x0, x1)) + "\" y=\"" + px(std::min(y0, y1)) + "\" width=\"" +
         px(std::abs(x1 - x0)) + "\" height=\"" + px(std::abs(y1 - y0)) + "\" class=\"" + cls +
         "\"/>";
}

struct Sample {
  const PoseSample* pose;
  std::string phase;
};

// Poses of the measure steps (the accuracy evidence); of every step when the
// run has no measure step with poses.
std::vector<Sample> solved_samples(const Record& r) {
  bool any_measure = false;
  for (const auto& p : r.phases) any_measure |= p.kind == "measure" && !p.poses.empty();
  std::vector<Sample> s;
  for (const auto& p : r.phases)
    for (const auto& ps : p.poses)
      if (!any_measure || p.kind == "measure")
        if (std::isfinite(ps.position_error_norm_mm())) s.push_back({&ps, p.name});
  return s;
}

std::string no_data(const std::string& title) {
  Plot p(title + " (no data)", "", "", 0, 1, 0, 1);
  return p.render();
}

std::string plot_error_per_pose(const std::vector<Sample>& s, double limit) {
  if (s.empty()) return no_data("Error per pose");
  double ymax = limit > 0 ? limit : 0;
  for (const auto& x : s) ymax = std::max(ymax, x.pose->position_error_norm_mm());
  Plot p("Position error per pose (bars: U, k = 2)", "pose (run order)", "|error| (mm)", 0,
         static_cast<double>(s.size() - 1), 0, ymax);
  if (limit > 0) {
    p.add(line(p.X(0), p.Y(limit), p.X(static_cast<double>(s.size() - 1)), p.Y(limit), "limit"));
    p.legend("limit", "limit " + num(limit) + " mm");
  }
  p.legend("pt", "within limit");
  if (limit > 0) p.legend("bad", "over limit");
  std::string path = "<polyline class=\"series\" points=\"";
  for (std::size_t i = 0; i < s.size(); ++i)
    path +=
        px(p.X(static_cast<double>(i))) + "," + px(p.Y(s[i].pose->position_error_norm_mm())) + " ";
  p.add(path + "\"/>");
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double e = s[i].pose->position_error_norm_mm();
    // Error bar: +- U (k = 2) of the length, clipped at 0 and the plot's top.
    const double u = s[i].pose->position_uncertainty_mm;
    if (std::isfinite(u) && u > 0)
      p.add(line(p.X(static_cast<double>(i)), p.Y(std::max(e - u, 0.0)),
                 p.X(static_cast<double>(i)), p.Y(std::min(e + u, ymax)), "ubar"));
    p.add(circle(p.X(static_cast<double>(i)), p.Y(e), 2.2, limit > 0 && e > limit ? "bad" : "pt"));
  }
  return p.render();
}

std::string plot_xy_vectors(const std::vector<Sample>& s) {
  if (s.empty()) return no_data("XY error vectors");
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300, emax = 0;
  for (const auto& x : s) {
    x0 = std::min(x0, x.pose->truth[0]), x1 = std::max(x1, x.pose->truth[0]);
    y0 = std::min(y0, x.pose->truth[1]), y1 = std::max(y1, x.pose->truth[1]);
    const auto e = x.pose->position_error_mm();
    emax = std::max(emax, std::hypot(e[0], e[1]));
  }
  // Arrows scaled so the longest is a tenth of the field's span.
  const double span = std::max({x1 - x0, y1 - y0, 1.0});
  const double k = emax > 0 ? 0.1 * span / emax : 1.0;
  Plot p("XY error vectors, drawn " + fmt(k, "%.3g") + "\u00d7 their length", "x (mm)", "y (mm)",
         x0 - 0.1 * span, x1 + 0.1 * span, y0 - 0.1 * span, y1 + 0.1 * span, true);
  for (const auto& x : s) {
    const auto e = x.pose->position_error_mm();
    const double ax = p.X(x.pose->truth[0]), ay = p.Y(x.pose->truth[1]);
    p.add(line(ax, ay, p.X(x.pose->truth[0] + k * e[0]), p.Y(x.pose->truth[1] + k * e[1]), "vec"));
    p.add(circle(ax, ay, 1.6, "pt"));
  }
  p.legend("pt", "true position");
  p.legend("vec", "error \u00d7 " + fmt(k, "%.3g"));
  return p.render();
}

// Depth as the optics see it: the mean distance from the sensor (the pose's
// true position) to the LEDs it saw at that pose (world mm); NaN when the
// record has no LED positions or the pose saw none.
double depth_mm(const Record& r, const PoseSample& p) {
  std::set<int> seen;
  for (const auto& o : p.observations)
    if (std::isfinite(o.u_px) && o.led >= 0 &&
        static_cast<std::size_t>(o.led) < r.leds_world_mm.size())
      seen.insert(o.led);
  if (seen.empty() || !std::isfinite(p.truth[0])) return kNaN;
  double sum = 0;
  for (int led : seen) {
    const auto& l = r.leds_world_mm[static_cast<std::size_t>(led)];
    sum += std::sqrt((l[0] - p.truth[0]) * (l[0] - p.truth[0]) +
                     (l[1] - p.truth[1]) * (l[1] - p.truth[1]) +
                     (l[2] - p.truth[2]) * (l[2] - p.truth[2]));
  }
  return sum / static_cast<double>(seen.size());
}

struct Band {
  double lo = 0, hi = 0, mean = 0, max = 0;
  int n = 0;
};
// Bands of kDepthBandMm (rounded outwards) over the depths of the samples.
constexpr double kDepthBandMm = 50;
std::vector<Band> depth_bands(const Record& r, const std::vector<Sample>& s) {
  std::vector<std::pair<double, double>> de;  // depth, |error|
  for (const auto& x : s) {
    const double d = depth_mm(r, *x.pose);
    if (std::isfinite(d)) de.push_back({d, x.pose->position_error_norm_mm()});
  }
  std::vector<Band> b;
  if (de.empty()) return b;
  double d0 = 1e300, d1 = -1e300;
  for (const auto& [d, e] : de) d0 = std::min(d0, d), d1 = std::max(d1, d);
  const double lo = std::floor(d0 / kDepthBandMm) * kDepthBandMm;
  const int n = std::clamp(static_cast<int>(std::floor((d1 - lo) / kDepthBandMm)) + 1, 1, 40);
  for (int i = 0; i < n; ++i) {
    Band band;
    band.lo = lo + kDepthBandMm * i;
    band.hi = band.lo + kDepthBandMm;
    b.push_back(band);
  }
  for (const auto& [d, e] : de) {
    auto& band = b[static_cast<std::size_t>(
        std::clamp(static_cast<int>((d - lo) / kDepthBandMm), 0, n - 1))];
    band.mean += e, band.max = std::max(band.max, e), ++band.n;
  }
  for (auto& x : b)
    if (x.n) x.mean /= x.n;
  // Empty bands at either end say nothing.
  while (!b.empty() && b.back().n == 0) b.pop_back();
  return b;
}

std::string plot_depth_bands(const Record& r, const std::vector<Sample>& s) {
  const auto bands = depth_bands(r, s);
  if (bands.empty()) return no_data("Error by depth band");
  double ymax = 0;
  for (const auto& b : bands) ymax = std::max(ymax, b.max);
  Plot p("Error by depth band (mean, max)", "distance to the LEDs seen (mm)", "|error| (mm)", 0,
         static_cast<double>(bands.size()), 0, ymax);
  std::vector<std::string> labels;
  for (const auto& b : bands) labels.push_back(fmt((b.lo + b.hi) / 2, "%.0f"));
  p.x_categories(labels);
  for (std::size_t i = 0; i < bands.size(); ++i) {
    const double xi = static_cast<double>(i);
    p.add(rect(p.X(xi + 0.15), p.Y(0), p.X(xi + 0.5), p.Y(bands[i].mean), "bar"));
    p.add(rect(p.X(xi + 0.5), p.Y(0), p.X(xi + 0.85), p.Y(bands[i].max), "bar2"));
  }
  p.legend("bar", "mean |error|");
  p.legend("bar2", "max |error|");
  return p.render();
}

std::string plot_histogram(const std::vector<Sample>& s) {
  if (s.empty()) return no_data("Histogram");
  double emax = 0;
  for (const auto& x : s) emax = std::max(emax, x.pose->position_error_norm_mm());
  const int bins = std::clamp(static_cast<int>(std::sqrt(static_cast<double>(s.size()))), 3, 20);
  const double w = emax > 0 ? emax / bins : 1;
  std::vector<int> c(bins, 0);
  for (const auto& x : s)
    ++c[std::clamp(static_cast<int>(x.pose->position_error_norm_mm() / w), 0, bins - 1)];
  const int cmax = *std::max_element(c.begin(), c.end());
  Plot p("Histogram of the 3D position error", "|solved \u2212 true position| (mm)", "poses", 0,
         w * bins, 0, cmax);
  for (int i = 0; i < bins; ++i)
    p.add(rect(p.X(w * i), p.Y(0), p.X(w * (i + 1)), p.Y(c[i]), "bar"));
  return p.render();
}

std::string plot_fov(const Record& r, const std::vector<Sample>& s) {
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  const auto grow = [&](double x, double y) {
    if (!std::isfinite(x) || !std::isfinite(y)) return;
    x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
  };
  for (const auto& l : r.leds_world_mm) grow(l[0], l[1]);
  std::vector<const PoseSample*> all;
  for (const auto& p : r.phases)
    for (const auto& ps : p.poses) {
      all.push_back(&ps);
      grow(ps.commanded[0], ps.commanded[1]);
    }
  if (x0 > x1) return no_data("Field of view");
  Plot p("Field of view: LEDs and poses (world XY)", "x (mm)", "y (mm)", x0, x1, y0, y1, true);
  p.legend("led", "LED");
  p.legend("pt", "pose, solved");
  p.legend("bad", "pose, not solved");
  for (const auto& l : r.leds_world_mm) p.add(circle(p.X(l[0]), p.Y(l[1]), 3, "led"));
  for (const auto* ps : all)
    p.add(
        circle(p.X(ps->commanded[0]), p.Y(ps->commanded[1]), 1.8, ps->solved_ok() ? "pt" : "bad"));
  (void)s;
  return p.render();
}

struct UnitResidual {
  int unit;
  double rms = 0, max = 0;
  int n = 0;
};
std::vector<UnitResidual> unit_residuals(const Record& r) {
  std::map<int, UnitResidual> m;
  for (const auto& p : r.phases)
    for (const auto& ps : p.poses)
      for (const auto& o : ps.observations)
        if (std::isfinite(o.residual_px)) {
          auto& u = m[o.unit];
          u.unit = o.unit;
          u.rms += o.residual_px * o.residual_px, u.max = std::max(u.max, std::abs(o.residual_px));
          ++u.n;
        }
  std::vector<UnitResidual> v;
  for (auto& [k, u] : m) {
    u.rms = std::sqrt(u.rms / u.n);
    v.push_back(u);
  }
  return v;
}

std::string plot_residuals(const Record& r) {
  const auto res = unit_residuals(r);
  std::vector<std::pair<std::string, std::pair<double, double>>> bars;
  std::string title = "Image residuals per unit (RMS, max)";
  for (const auto& u : res) bars.push_back({"unit " + std::to_string(u.unit + 1), {u.rms, u.max}});
  if (bars.empty()) {
    title = "Calibration residual RMS per unit";
    for (const auto& u : r.sensor_units)
      if (std::isfinite(u.rms_px)) bars.push_back({u.name, {u.rms_px, u.rms_px}});
  }
  if (bars.empty()) return no_data("Residuals per unit");
  double ymax = 0;
  for (const auto& b : bars) ymax = std::max(ymax, b.second.second);
  Plot p(title, "unit", "residual (px)", 0, static_cast<double>(bars.size()), 0, ymax);
  std::vector<std::string> labels;
  for (const auto& b : bars) labels.push_back(b.first);
  p.x_categories(labels);
  for (std::size_t i = 0; i < bars.size(); ++i) {
    const double xi = static_cast<double>(i);
    p.add(rect(p.X(xi + 0.15), p.Y(0), p.X(xi + 0.5), p.Y(bars[i].second.first), "bar"));
    p.add(rect(p.X(xi + 0.5), p.Y(0), p.X(xi + 0.85), p.Y(bars[i].second.second), "bar2"));
  }
  p.legend("bar", "RMS");
  if (!res.empty()) p.legend("bar2", "max |residual|");
  return p.render();
}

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

const char* level_class(const std::string& level) {
  return level == "ERROR" ? "error" : level == "WARNING" ? "marg" : "";
}

std::string source_text(const SensorModelInfo& m) {
  if (m.source == "rig") return "the rig file's nominal sensor (not calibrated)";
  if (m.source == "calibration") return "calibration file";
  return "calibrate step '" + m.step + "' (attempt " + std::to_string(m.attempt) + ")";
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

std::string pose_text(const Pose& p) {
  const double w = std::clamp(p[3], -1.0, 1.0);
  const double angle = 2 * std::acos(std::abs(w)) * 180 / std::numbers::pi;
  return fmt(p[0], "%.3f") + ", " + fmt(p[1], "%.3f") + ", " + fmt(p[2], "%.3f") + " mm; " +
         fmt(angle, "%.4f") + " deg";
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

std::string summary_cells(const solver::ErrorSummary& e, const char* f) {
  return "<td class=\"n\">" + std::to_string(e.n) + "</td><td class=\"n\">" + fmt(e.mean, f) +
         "</td><td class=\"n\">" + fmt(e.sd, f) + "</td><td class=\"n\">" + fmt(e.max, f) +
         "</td><td class=\"n\">" + fmt(e.p95, f) + "</td>";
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

}  // namespace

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
    << plot_residuals(r) << "</div>\n";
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
        << "\">" << esc(l.level) << "</td><td>" << esc(l.logger) << "</td><td>" << esc(l.message)
        << "</td></tr>";
    o << "</table>\n";
  }
  o << "</body></html>\n";
  return o.str();
}

}  // namespace ypsrig::reports
