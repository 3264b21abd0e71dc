#include "ypsrig/rig/config/calibration_file.hpp"

#include <openssl/evp.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <ctime>
#include <fstream>
#include <limits>
#include <memory>
#include <sstream>

#include "ypsrig/rig/config/file_kind.hpp"
#include "ypsrig/rig/config/sensor_file.hpp"
#include "yaml_text.hpp"

namespace ypsrig::rig {

using solver::UnitModelKind;

using yaml_text::num;
using yaml_text::quoted;

namespace {

constexpr const char* kFormat = "ypsrig-calibration-1";

// A number that may be unbounded (sigma, calibration std): .inf allowed.
double extended_double(const YamlNode& n, const std::string& expected) {
  if (n.is_scalar() &&
      (n.scalar_text() == ".inf" || n.scalar_text() == ".Inf" || n.scalar_text() == ".INF"))
    return std::numeric_limits<double>::infinity();
  return n.as_double(expected);
}

UnitModelKind parse_kind(const YamlNode& n) {
  const std::string s = n.as_string();
  if (s == "lcoef4") return UnitModelKind::kLcoef4;
  if (s == "dlt7") return UnitModelKind::kDlt7;
  if (s == "physical") return UnitModelKind::kPhysical;
  n.fail("one of lcoef4, dlt7, physical");
}

solver::DesignVerdict parse_verdict(const YamlNode& n) {
  const std::string s = n.as_string();
  if (s == "ok") return solver::DesignVerdict::kOk;
  if (s == "warning") return solver::DesignVerdict::kWarning;
  if (s == "insufficient") return solver::DesignVerdict::kInsufficient;
  n.fail("one of ok, warning, insufficient");
}

// Parameter keys of each kind, in the order UnitCalibration::parameters uses.
std::vector<std::string> parameter_keys(UnitModelKind k) {
  switch (k) {
    case UnitModelKind::kPhysical:
      return {"theta_deg", "c_mm", "f_mm", "h_mm", "y0_mm", "alpha_deg", "beta_deg", "k3_per_mm2"};
    case UnitModelKind::kDlt7:
      return {"L1", "L2", "L3", "L4", "L5", "L6", "L7"};
    case UnitModelKind::kLcoef4:
      return {"L1", "L2", "L3", "L4", "f_mm"};
  }
  return {};
}

std::string unit_of(const std::string& key) {
  if (key.ends_with("_deg")) return "deg";
  if (key.ends_with("_per_mm2")) return "1/mm^2";
  if (key.ends_with("_mm") || key == "L4") return "mm";
  if (key == "L5" || key == "L6" || key == "L7") return "1/mm";
  return "1";
}

void check_keys(const YamlNode& n, const std::vector<std::string>& keys, bool all_required) {
  n.expect_map();
  for (const auto& [key, value] : n.entries())
    if (std::find(keys.begin(), keys.end(), key) == keys.end()) {
      std::string list;
      for (const auto& k : keys) list += (list.empty() ? "" : ", ") + k;
      throw ConfigError(value.location(), value.path(), key, "one of the keys " + list);
    }
  if (all_required)
    for (const auto& k : keys) (void)n.at(k);
}

solver::UnitCalibration parse_unit(const YamlNode& n, UnitModelKind kind) {
  n.expect_keys(
      {"model", "rms_px", "points_used", "parameters", "sigma", "not_identifiable", "covariance"});
  const YamlNode m = n.at("model");
  if (parse_kind(m) != kind)
    m.fail(std::string("the file's model '") + solver::to_string(kind) + "'");
  const auto keys = parameter_keys(kind);
  const YamlNode p = n.at("parameters");
  solver::UnitCalibration u{solver::UnitModel::from_dlt7({}), 0, {}, 0, {}, {}, {}};
  switch (kind) {
    case UnitModelKind::kPhysical:
      u.model = solver::UnitModel::from_physical(parse_physical_unit(p));
      break;
    case UnitModelKind::kDlt7: {
      check_keys(p, keys, true);
      solver::Dlt7 d;
      for (std::size_t j = 0; j < 7; ++j) d.L[j] = p.get_double(keys[j], "a finite coefficient");
      u.model = solver::UnitModel::from_dlt7(d);
      break;
    }
    case UnitModelKind::kLcoef4: {
      check_keys(p, keys, true);
      solver::Lcoef4 l;
      for (std::size_t j = 0; j < 4; ++j) l.L[j] = p.get_double(keys[j], "a finite coefficient");
      l.f_mm = p.get_double("f_mm", "a positive distance in mm");
      if (!(l.f_mm > 0)) p.at("f_mm").fail("a positive distance in mm");
      u.model = solver::UnitModel::from_lcoef4(l);
      break;
    }
  }
  u.rms_px = n.get_double("rms_px", "a residual RMS in pixels >= 0");
  if (u.rms_px < 0) n.at("rms_px").fail("a residual RMS in pixels >= 0");
  u.points_used = static_cast<int>(n.get_int("points_used", 0));
  std::optional<YamlNode> sig = n.find("sigma");
  if (sig) check_keys(*sig, keys, false);
  for (const auto& k : keys) {
    if (!p.has(k)) continue;  // physical defaults (h_mm, y0_mm, ...)
    double sigma = std::nan("");
    if (sig && sig->has(k)) {
      sigma = extended_double(sig->at(k), "a standard deviation >= 0 or .inf");
      if (!(sigma >= 0)) sig->at(k).fail("a standard deviation >= 0 or .inf");
    }
    u.parameters.push_back({k, p.get_double(k), sigma, unit_of(k)});
  }
  if (auto ni = n.find("not_identifiable"))
    for (const auto& item : ni->items())
      u.not_identifiable.push_back(item.as_string("a parameter name"));
  if (auto cov = n.find("covariance")) {
    const auto rows = cov->items();
    const std::size_t k = rows.size();
    if (k == 0 || k > u.parameters.size())
      cov->fail("a square matrix of at most " + std::to_string(u.parameters.size()) +
                " rows (one per fitted parameter)");
    u.covariance.resize(static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(k));
    for (std::size_t r = 0; r < k; ++r) {
      const auto v = rows[r].as_doubles(k, std::to_string(k) + " numbers (a square matrix)");
      for (std::size_t c = 0; c < k; ++c)
        u.covariance(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) = v[c];
    }
    for (std::size_t r = 0; r < k; ++r)
      if (!(u.covariance(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(r)) >= 0))
        rows[r].fail("a covariance with non-negative diagonal");
  }
  return u;
}

}  // namespace

CalibrationFile make_calibration_file(const solver::SensorCalibration& cal, std::string source_file,
                                      std::string source_sha256, std::string created) {
  return {cal.sensor,
          cal.kind,
          cal.units,
          cal.design,
          cal.sigma_px,
          std::move(source_file),
          std::move(source_sha256),
          cal.points,
          std::move(created)};
}

std::string calibration_file_text(const CalibrationFile& f) {
  std::ostringstream o;
  const auto& ccd = f.sensor.ccd;
  o << "# ypsrig calibration file (schema: fixtures/README.md, \"Calibration files\")\n";
  o << "format: " << kFormat << "\n";
  o << "sensor: " << quoted(f.sensor.name) << "\n";
  o << "model: " << solver::to_string(f.model) << "\n";
  o << "created: " << quoted(f.created) << "\n";
  o << "source:\n  file: " << quoted(f.source_file) << "\n  sha256: " << quoted(f.source_sha256)
    << "\n  points: " << f.source_points << "\n";
  o << "sigma_px: " << num(f.sigma_px) << "\n";
  o << "design:\n  verdict: " << solver::to_string(f.design.verdict)
    << "\n  message: " << quoted(f.design.message)
    << "\n  worst_ratio: " << num(f.design.worst_ratio)
    << "\n  height_span_mm: " << num(f.design.height_span_mm)
    << "\n  probes:" << (f.design.probes.empty() ? " []\n" : "\n");
  for (const auto& p : f.design.probes)
    o << "    - {height_mm: " << num(p.height_mm)
      << ", calibration_std_mm: " << num(p.calibration_std_mm)
      << ", noise_std_mm: " << num(p.noise_std_mm) << ", points: " << p.points << "}\n";
  o << "ccd: {type: tcd1304, pixels: " << ccd.effective_pixels
    << ", pitch_mm: " << num(ccd.pitch_mm) << ", raw_elements: " << ccd.raw_elements
    << ", leading_elements: " << ccd.leading_elements << ", shielded: [" << ccd.shielded_first
    << ", " << ccd.shielded_last << "]}\n";
  o << "margin_px: " << num(ccd.margin_px) << "\n";
  o << "units:\n";
  for (const auto& u : f.units) {
    o << "  - model: " << solver::to_string(u.model.kind()) << "\n    rms_px: " << num(u.rms_px)
      << "\n    points_used: " << u.points_used << "\n    parameters: {";
    for (std::size_t j = 0; j < u.parameters.size(); ++j)
      o << (j ? ", " : "") << u.parameters[j].name << ": " << num(u.parameters[j].value);
    o << "}\n    sigma: {";
    bool first = true;
    for (const auto& p : u.parameters) {
      if (std::isnan(p.sigma)) continue;
      o << (first ? "" : ", ") << p.name << ": " << num(p.sigma);
      first = false;
    }
    o << "}\n    not_identifiable: [";
    for (std::size_t j = 0; j < u.not_identifiable.size(); ++j)
      o << (j ? ", " : "") << u.not_identifiable[j];
    o << "]\n";
    // The fit's parameter covariance (internal units, row by row), for the
    // uncertainty budget; absent in older files.
    if (u.covariance.size() > 0) {
      o << "    covariance:\n";
      for (Eigen::Index r = 0; r < u.covariance.rows(); ++r) {
        o << "      - [";
        for (Eigen::Index c = 0; c < u.covariance.cols(); ++c)
          o << (c ? ", " : "") << num(u.covariance(r, c));
        o << "]\n";
      }
    }
  }
  return o.str();
}

void write_calibration_file(std::ostream& out, const CalibrationFile& f) {
  out << calibration_file_text(f);
}

CalibrationFile parse_calibration_file(const YamlNode& r) {
  expect_file_kind(r, FileKind::kCalibration);
  r.expect_keys({"format", "sensor", "model", "created", "source", "sigma_px", "design", "ccd",
                 "margin_px", "units"});
  if (r.get_string("format") != kFormat) r.at("format").fail(std::string("'") + kFormat + "'");
  CalibrationFile f;
  f.sensor.name = r.get_string("sensor");
  f.model = parse_kind(r.at("model"));
  f.created = r.get_string("created", "");
  if (auto s = r.find("source")) {
    s->expect_keys({"file", "sha256", "points"});
    f.source_file = s->get_string("file", "");
    f.source_sha256 = s->get_string("sha256", "");
    f.source_points = static_cast<int>(s->get_int("points", 0));
  }
  f.sigma_px = r.get_double("sigma_px", 0.05, "an image noise in pixels > 0");
  if (!(f.sigma_px > 0)) r.at("sigma_px").fail("an image noise in pixels > 0");
  if (auto d = r.find("design")) {
    d->expect_keys({"verdict", "message", "worst_ratio", "height_span_mm", "probes"});
    f.design.verdict = parse_verdict(d->at("verdict"));
    f.design.message = d->get_string("message", "");
    if (auto w = d->find("worst_ratio"))
      f.design.worst_ratio = extended_double(*w, "a ratio >= 0 or .inf");
    f.design.height_span_mm = d->get_double("height_span_mm", 0.0, "a height span in mm");
    if (auto ps = d->find("probes"))
      for (const auto& p : ps->items()) {
        p.expect_keys({"height_mm", "calibration_std_mm", "noise_std_mm", "points"});
        f.design.probes.push_back(
            {p.get_double("height_mm"),
             extended_double(p.at("calibration_std_mm"), "a std in mm or .inf"),
             p.get_double("noise_std_mm"), static_cast<int>(p.get_int("points", 0))});
      }
  }
  f.sensor.ccd = r.has("ccd") ? parse_ccd(r.at("ccd")) : solver::CcdGeometry::tcd1304();
  f.sensor.ccd.margin_px = r.get_double("margin_px", 0.0, "a pixel margin >= 0");
  if (f.sensor.ccd.margin_px < 0 || f.sensor.ccd.margin_px * 2 >= f.sensor.ccd.effective_pixels)
    r.at("margin_px").fail("a margin >= 0 and below half the pixel count");
  const YamlNode units = r.at("units");
  for (const auto& item : units.items()) {
    f.units.push_back(parse_unit(item, f.model));
    f.sensor.units.push_back(f.units.back().model);
  }
  if (f.units.size() < 3) units.fail("a list of at least 3 units");
  return f;
}

CalibrationFile load_calibration_file(const std::string& path) {
  return parse_calibration_file(YamlNode::load_file(path));
}

}  // namespace ypsrig::rig
