// The HTML report's plots: inline SVG, no script.
#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <set>
#include <string>
#include <vector>

#include "html_parts.hpp"

namespace ypsrig::reports::html {

namespace {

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

std::string no_data(const std::string& title) {
  Plot p(title + " (no data)", "", "", 0, 1, 0, 1);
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

}  // namespace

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

// Bands of kDepthBandMm (rounded outwards) over the depths of the samples.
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
      grow(ps.commanded[AxisKind::kX], ps.commanded[AxisKind::kY]);
    }
  if (x0 > x1) return no_data("Field of view");
  Plot p("Field of view: LEDs and poses (world XY)", "x (mm)", "y (mm)", x0, x1, y0, y1, true);
  p.legend("led", "LED");
  p.legend("pt", "pose, solved");
  p.legend("bad", "pose, not solved");
  for (const auto& l : r.leds_world_mm) p.add(circle(p.X(l[0]), p.Y(l[1]), 3, "led"));
  for (const auto* ps : all)
    p.add(circle(p.X(ps->commanded[AxisKind::kX]), p.Y(ps->commanded[AxisKind::kY]), 1.8,
                 ps->solved_ok() ? "pt" : "bad"));
  (void)s;
  return p.render();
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

std::string plot_track_errors(const Phase& ph) {
  if (ph.track.empty()) return "";
  double t1 = 0, emax = 0, amax = 0, limit = 0;
  for (const auto& f : ph.track) {
    t1 = std::max(t1, f.t_s);
    if (std::isfinite(f.position_error_mm)) emax = std::max(emax, f.position_error_mm);
    if (std::isfinite(f.attitude_error_deg)) amax = std::max(amax, f.attitude_error_deg);
  }
  for (const auto& m : ph.measurements)
    if (m.name == "dynamic_position_error_mm" && m.limits.max) limit = *m.limits.max;
  emax = std::max(emax, limit);
  // Attitude drawn on the position axis, scaled so both fill the plot.
  const double k = amax > 0 ? emax / amax : 1.0;
  Plot p(ph.name + ": error over time", "t (s, from the path's start)",
         "|position error| (mm)", 0, t1, 0, emax);
  if (limit > 0) {
    p.add(line(p.X(0), p.Y(limit), p.X(t1), p.Y(limit), "limit"));
    p.legend("limit", "RMS limit " + num(limit) + " mm");
  }
  p.legend("pt", "position");
  p.legend("vec", "attitude (deg) x " + fmt(k, "%.3g"));
  std::string pos = "<polyline class=\"series\" points=\"";
  std::string att = "<polyline class=\"vec\" fill=\"none\" points=\"";
  for (const auto& f : ph.track) {
    if (!std::isfinite(f.position_error_mm)) continue;
    pos += px(p.X(f.t_s)) + "," + px(p.Y(f.position_error_mm)) + " ";
    if (std::isfinite(f.attitude_error_deg))
      att += px(p.X(f.t_s)) + "," + px(p.Y(k * f.attitude_error_deg)) + " ";
  }
  p.add(att + "\"/>");
  p.add(pos + "\"/>");
  return p.render();
}

std::string plot_track_path(const Phase& ph) {
  if (ph.track.empty()) return "";
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (const auto& f : ph.track) {
    x0 = std::min(x0, f.true_x), x1 = std::max(x1, f.true_x);
    y0 = std::min(y0, f.true_y), y1 = std::max(y1, f.true_y);
  }
  Plot p(ph.name + ": path (world x-y)", "x (mm)", "y (mm)", x0, x1, y0, y1, true);
  p.legend("limit", "truth");
  p.legend("pt", "tracked");
  std::string truth = "<polyline class=\"limit\" fill=\"none\" points=\"";
  for (const auto& f : ph.track) truth += px(p.X(f.true_x)) + "," + px(p.Y(f.true_y)) + " ";
  p.add(truth + "\"/>");
  // Every flash's estimate as a dot would be thousands; every k-th keeps the file small.
  const std::size_t step = std::max<std::size_t>(1, ph.track.size() / 400);
  for (std::size_t i = 0; i < ph.track.size(); i += step) {
    const auto& f = ph.track[i];
    if (std::isfinite(f.x) && std::isfinite(f.y)) p.add(circle(p.X(f.x), p.Y(f.y), 1.2, "pt"));
  }
  return p.render();
}

}  // namespace ypsrig::reports::html
