// OpenHTF-shaped JSON of the record. Key order is fixed by construction
// (ordered_json), numbers are nlohmann's shortest round-trip form, NaN is null.
#include <nlohmann/json.hpp>

#include <cmath>
#include <stdexcept>

#include "ypsrig/reports/writers.hpp"

namespace ypsrig::reports {

namespace {

using J = nlohmann::ordered_json;

J num(double v) {
  return std::isfinite(v) ? J(v) : J(nullptr);
}
J opt(const std::optional<double>& v) {
  return v ? num(*v) : J(nullptr);
}
template <std::size_t N>
J arr(const std::array<double, N>& a) {
  J j = J::array();
  for (double v : a) j.push_back(num(v));
  return j;
}

// OpenHTF's log records carry Python logging's numeric levels.
int log_level_number(const std::string& level) {
  if (level == "DEBUG") return 10;
  if (level == "INFO") return 20;
  if (level == "WARNING") return 30;
  if (level == "ERROR") return 40;
  if (level == "CRITICAL") return 50;
  return 0;
}
std::string log_level_name(int level) {
  switch (level) {
    case 10:
      return "DEBUG";
    case 20:
      return "INFO";
    case 30:
      return "WARNING";
    case 40:
      return "ERROR";
    case 50:
      return "CRITICAL";
    default:
      return "NOTSET";
  }
}

J unit_json(const Unit& u) {
  return J{{"name", u.name}, {"code", u.code}, {"suffix", u.suffix}};
}

J limits_json(const Limits& l) {
  return J{{"min", opt(l.min)},
           {"max", opt(l.max)},
           {"equals", opt(l.equals)},
           {"tolerance", l.tolerance},
           {"marginal", l.marginal}};
}

J uncertainty_json(const std::optional<Uncertainty>& u) {
  if (!u) return nullptr;
  J budget = J::array();
  for (const auto& b : u->budget)
    budget.push_back(J{{"source", b.source}, {"standard", num(b.standard)}});
  return J{{"standard", num(u->standard)},
           {"expanded", num(u->expanded)},
           {"coverage_factor", num(u->coverage_factor)},
           {"budget", budget}};
}

J measurement_json(const Measurement& m) {
  J v = J::array();
  for (const auto& s : m.limits.validators()) v.push_back(s);
  return J{{"name", m.name},
           {"outcome", to_string(m.outcome)},
           {"measured_value", num(m.measured_value)},
           {"units", unit_json(m.units)},
           {"validators", v},
           {"docstring", m.docstring},
           {"limits", limits_json(m.limits)},
           {"statistic", m.statistic},
           {"marginal", m.marginal},
           {"retry_count", m.retry_count},
           {"uncertainty", uncertainty_json(m.uncertainty)},
           {"decision", J{{"rule", m.decision.rule},
                          {"guard_band", m.decision.guard_band},
                          {"acceptance_limits", J{{"min", opt(m.decision.acceptance_min)},
                                                  {"max", opt(m.decision.acceptance_max)}}},
                          {"pfa", num(m.decision.pfa)},
                          {"outcome", m.decision.outcome}}}};
}

J pose_json(const PoseSample& p) {
  J obs = J::array();
  for (const auto& o : p.observations)
    obs.push_back(J{{"led", o.led},
                    {"unit", o.unit},
                    {"u_px", num(o.u_px)},
                    {"residual_px", num(o.residual_px)},
                    {"status", o.status}});
  return J{{"index", p.index},
           {"repeat", p.repeat},
           {"t_ns", p.t_ns},
           {"commanded", arr(p.commanded)},
           {"actual", arr(p.actual)},
           {"truth", arr(p.truth)},
           {"solved", arr(p.solved)},
           {"status", p.status},
           // Derived (solved - truth) for consumers; ignored when reading.
           {"position_error_mm", arr(p.position_error_mm())},
           {"rotation_error_rad", num(p.rotation_error_rad())},
           {"position_uncertainty_mm", num(p.position_uncertainty_mm)},
           {"rotation_uncertainty_rad", num(p.rotation_uncertainty_rad)},
           {"observations", obs}};
}

J units_json(const std::vector<UnitModelInfo>& us) {
  J units = J::array();
  for (const auto& u : us) {
    J params = J::object();
    for (const auto& [k, v] : u.parameters) params[k] = num(v);
    units.push_back(J{{"name", u.name},
                      {"model", u.model},
                      {"parameters", params},
                      {"rms_px", num(u.rms_px)},
                      {"points_used", u.points_used}});
  }
  return units;
}

J summary_json(const solver::ErrorSummary& s) {
  return J{{"n", s.n}, {"mean", s.mean}, {"sd", s.sd}, {"max", s.max}, {"p95", s.p95}};
}

J statistics_json(const std::optional<solver::PoseErrorStatistics>& st) {
  if (!st) return nullptr;
  J bands = J::array();
  for (const auto& b : st->depth_bands)
    bands.push_back(J{{"z_from_mm", b.z_from_mm},
                      {"z_to_mm", b.z_to_mm},
                      {"translation_error_mm", summary_json(b.translation_mm)},
                      {"rotation_error_deg", summary_json(b.rotation_deg)}});
  J rep = J::array();
  for (const auto& r : st->repeatability)
    rep.push_back(J{{"plan_index", r.plan_index},
                    {"n", r.n},
                    {"position_sd_mm", r.position_sd_mm},
                    {"attitude_sd_deg", r.attitude_sd_deg}});
  return J{{"translation_error_mm", summary_json(st->translation_mm)},
           {"rotation_error_deg", summary_json(st->rotation_deg)},
           {"depth_bands", bands},
           {"relative_distance_error_mm", summary_json(st->relative_distance_mm)},
           {"relative_angle_error_deg", summary_json(st->relative_angle_deg)},
           {"repeatability", rep}};
}

J phase_json(const Phase& p) {
  J ms = J::array();
  for (const auto& m : p.measurements) ms.push_back(measurement_json(m));
  J poses = J::array();
  for (const auto& s : p.poses) poses.push_back(pose_json(s));
  return J{{"name", p.name},
           {"kind", p.kind},
           {"group", p.group},
           {"attempt", p.attempt},
           {"outcome", to_string(p.outcome)},
           {"result_message", p.message},
           {"start_time_ns", p.start_ns},
           {"end_time_ns", p.end_ns},
           {"measurements", ms},
           // Derived (ASTM E2919 style) for consumers; ignored when reading.
           {"statistics", statistics_json(phase_statistics(p))},
           {"poses", poses}};
}

// Reading, with the JSON path of every field in errors.
struct Reader {
  const nlohmann::json& j;
  std::string path;

  [[noreturn]] void bad(const std::string& expected) const {
    throw std::invalid_argument("record " + path + ": found " + j.dump() + ", expected " +
                                expected);
  }
  Reader at(const std::string& key) const {
    if (!j.is_object()) bad("an object");
    const auto it = j.find(key);
    if (it == j.end())
      throw std::invalid_argument("record " + path + ": missing key '" + key + "'");
    return {*it, path + "." + key};
  }
  std::optional<Reader> find(const std::string& key) const {
    if (!j.is_object()) bad("an object");
    const auto it = j.find(key);
    if (it == j.end()) return std::nullopt;
    return Reader{*it, path + "." + key};
  }
  Reader at(std::size_t i) const { return {j[i], path + "[" + std::to_string(i) + "]"}; }
  std::size_t size() const {
    if (!j.is_array()) bad("an array");
    return j.size();
  }
  std::string str() const {
    if (!j.is_string()) bad("a string");
    return j.get<std::string>();
  }
  double number() const {
    if (j.is_null()) return kNaN;
    if (!j.is_number()) bad("a number or null");
    return j.get<double>();
  }
  std::optional<double> optional() const {
    if (j.is_null()) return std::nullopt;
    return number();
  }
  std::int64_t integer() const {
    if (!j.is_number_integer()) bad("an integer");
    return j.get<std::int64_t>();
  }
  bool boolean() const {
    if (!j.is_boolean()) bad("true or false");
    return j.get<bool>();
  }
  Outcome outcome() const {
    try {
      return outcome_from_string(str());
    } catch (const std::invalid_argument&) {
      bad("PASS, FAIL, ERROR, ABORTED, RUNNING, SKIP or UNSET");
    }
  }
  template <std::size_t N>
  std::array<double, N> numbers() const {
    if (size() != N) bad("an array of " + std::to_string(N) + " numbers");
    std::array<double, N> a{};
    for (std::size_t i = 0; i < N; ++i) a[i] = at(i).number();
    return a;
  }
};

Measurement read_measurement(const Reader& r) {
  Measurement m;
  m.name = r.at("name").str();
  m.outcome = r.at("outcome").outcome();
  m.measured_value = r.at("measured_value").number();
  const auto u = r.at("units");
  m.units = {u.at("name").str(), u.at("code").str(), u.at("suffix").str()};
  m.docstring = r.at("docstring").str();
  const auto l = r.at("limits");
  m.limits.min = l.at("min").optional();
  m.limits.max = l.at("max").optional();
  m.limits.equals = l.at("equals").optional();
  m.limits.tolerance = l.at("tolerance").number();
  m.limits.marginal = l.at("marginal").number();
  m.statistic = r.at("statistic").str();
  m.marginal = r.at("marginal").boolean();
  m.retry_count = static_cast<int>(r.at("retry_count").integer());
  // Conformity fields: absent in records written before them.
  if (const auto unc = r.find("uncertainty"); unc && !unc->j.is_null()) {
    Uncertainty x;
    x.standard = unc->at("standard").number();
    x.expanded = unc->at("expanded").number();
    x.coverage_factor = unc->at("coverage_factor").number();
    const auto b = unc->at("budget");
    for (std::size_t i = 0; i < b.size(); ++i)
      x.budget.push_back({b.at(i).at("source").str(), b.at(i).at("standard").number()});
    m.uncertainty = std::move(x);
  }
  if (const auto d = r.find("decision")) {
    m.decision.rule = d->at("rule").str();
    m.decision.guard_band = d->at("guard_band").number();
    const auto a = d->at("acceptance_limits");
    m.decision.acceptance_min = a.at("min").optional();
    m.decision.acceptance_max = a.at("max").optional();
    m.decision.pfa = d->at("pfa").number();
    m.decision.outcome = d->at("outcome").str();
  }
  return m;
}

PoseSample read_pose(const Reader& r) {
  PoseSample p;
  p.index = r.at("index").integer();
  p.repeat = static_cast<int>(r.at("repeat").integer());
  p.t_ns = r.at("t_ns").integer();
  p.commanded = r.at("commanded").numbers<6>();
  p.actual = r.at("actual").numbers<6>();
  p.truth = r.at("truth").numbers<7>();
  p.solved = r.at("solved").numbers<7>();
  p.status = r.at("status").str();
  if (const auto u = r.find("position_uncertainty_mm")) p.position_uncertainty_mm = u->number();
  if (const auto u = r.find("rotation_uncertainty_rad")) p.rotation_uncertainty_rad = u->number();
  const auto obs = r.at("observations");
  for (std::size_t i = 0; i < obs.size(); ++i) {
    const auto o = obs.at(i);
    p.observations.push_back({static_cast<int>(o.at("led").integer()),
                              static_cast<int>(o.at("unit").integer()), o.at("u_px").number(),
                              o.at("residual_px").number(), o.at("status").str()});
  }
  return p;
}

Phase read_phase(const Reader& r) {
  Phase p;
  p.name = r.at("name").str();
  p.kind = r.at("kind").str();
  p.group = r.at("group").str();
  p.attempt = static_cast<int>(r.at("attempt").integer());
  p.outcome = r.at("outcome").outcome();
  p.message = r.at("result_message").str();
  p.start_ns = r.at("start_time_ns").integer();
  p.end_ns = r.at("end_time_ns").integer();
  const auto ms = r.at("measurements");
  for (std::size_t i = 0; i < ms.size(); ++i) p.measurements.push_back(read_measurement(ms.at(i)));
  const auto ps = r.at("poses");
  for (std::size_t i = 0; i < ps.size(); ++i) p.poses.push_back(read_pose(ps.at(i)));
  return p;
}

std::vector<UnitModelInfo> read_units(const Reader& us) {
  std::vector<UnitModelInfo> out;
  for (std::size_t i = 0; i < us.size(); ++i) {
    const auto u = us.at(i);
    UnitModelInfo info;
    info.name = u.at("name").str();
    info.model = u.at("model").str();
    const auto ps = u.at("parameters");
    if (!ps.j.is_object()) ps.bad("an object");
    for (const auto& [k, v] : ps.j.items())
      info.parameters[k] = Reader{v, ps.path + "." + k}.number();
    info.rms_px = u.at("rms_px").number();
    info.points_used =
        u.j.contains("points_used") ? static_cast<int>(u.at("points_used").integer()) : 0;
    out.push_back(info);
  }
  return out;
}

}  // namespace

std::string to_json(const Record& r) {
  J details = J::array();
  for (const auto& d : r.outcome_details)
    details.push_back(J{{"code", d.code}, {"description", d.description}});
  J meta = J::object();
  for (const auto& [k, v] : r.metadata) meta[k] = v;
  J phases = J::array();
  for (const auto& p : r.phases) phases.push_back(phase_json(p));
  J atts = J::array();
  for (const auto& a : r.attachments)
    atts.push_back(J{{"name", a.name},
                     {"path", a.path},
                     {"mimetype", a.mimetype},
                     {"sha256", a.sha256},
                     {"size", a.size}});
  J logs = J::array();
  for (const auto& l : r.log_records)
    logs.push_back(J{{"level", log_level_number(l.level)},
                     {"logger_name", l.logger},
                     {"source", "ypsrig"},
                     {"lineno", 0},
                     {"timestamp_millis", l.timestamp_millis},
                     {"message", l.message}});
  J leds = J::array();
  for (const auto& l : r.leds_world_mm) leds.push_back(arr(l));
  J models = J::array();
  for (const auto& m : r.sensor_models)
    models.push_back(J{{"source", m.source},
                       {"step", m.step},
                       {"attempt", m.attempt},
                       {"path", m.path},
                       {"sha256", m.sha256},
                       {"created_utc", m.created_utc},
                       {"model", m.model},
                       {"points", m.points},
                       {"design_verdict", m.design_verdict},
                       {"design_message", m.design_message},
                       {"joint_mount_base", m.joint_mount_base},
                       {"units", units_json(m.units)}});
  J places = J::array();
  for (const auto& p : r.placements)
    places.push_back(J{{"source", p.source},
                       {"step", p.step},
                       {"attempt", p.attempt},
                       {"mount", arr(p.mount)},
                       {"base", arr(p.base)},
                       {"rms_mm", num(p.rms_mm)}});
  const J j{{"format", "ypsrig-record-1"},
            {"dut_id", r.dut_id},
            {"station_id", r.station_id},
            {"start_time_millis", r.start_time_millis},
            {"end_time_millis", r.end_time_millis},
            {"outcome", to_string(r.outcome)},
            {"outcome_details", details},
            {"marginal", r.marginal()},
            {"metadata", meta},
            {"phases", phases},
            {"attachments", atts},
            {"log_records", logs},
            {"leds_world_mm", leds},
            {"sensor_units", units_json(r.sensor_units)},
            {"sensor_models", models},
            {"placements", places}};
  return j.dump(2) + "\n";
}

Record from_json(const std::string& text) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw std::invalid_argument(std::string("record: not JSON: ") + e.what());
  }
  const Reader r{j, "$"};
  if (r.at("format").str() != "ypsrig-record-1") r.at("format").bad("\"ypsrig-record-1\"");
  Record rec;
  rec.dut_id = r.at("dut_id").str();
  rec.station_id = r.at("station_id").str();
  rec.start_time_millis = r.at("start_time_millis").integer();
  rec.end_time_millis = r.at("end_time_millis").integer();
  rec.outcome = r.at("outcome").outcome();
  const auto det = r.at("outcome_details");
  for (std::size_t i = 0; i < det.size(); ++i)
    rec.outcome_details.push_back({det.at(i).at("code").str(), det.at(i).at("description").str()});
  const auto meta = r.at("metadata");
  if (!meta.j.is_object()) meta.bad("an object");
  for (const auto& [k, v] : meta.j.items()) rec.metadata[k] = Reader{v, meta.path + "." + k}.str();
  const auto ph = r.at("phases");
  for (std::size_t i = 0; i < ph.size(); ++i) rec.phases.push_back(read_phase(ph.at(i)));
  const auto at = r.at("attachments");
  for (std::size_t i = 0; i < at.size(); ++i) {
    const auto a = at.at(i);
    rec.attachments.push_back({a.at("name").str(), a.at("path").str(), a.at("mimetype").str(),
                               a.at("sha256").str(), a.at("size").integer()});
  }
  const auto lg = r.at("log_records");
  for (std::size_t i = 0; i < lg.size(); ++i) {
    const auto l = lg.at(i);
    const auto level = l.at("level");
    rec.log_records.push_back(
        {level.j.is_string() ? level.str() : log_level_name(static_cast<int>(level.integer())),
         l.at("logger_name").str(), l.at("message").str(), l.at("timestamp_millis").integer()});
  }
  const auto leds = r.at("leds_world_mm");
  for (std::size_t i = 0; i < leds.size(); ++i)
    rec.leds_world_mm.push_back(leds.at(i).numbers<3>());
  rec.sensor_units = read_units(r.at("sensor_units"));
  // Since ypsrig 0.2 (absent from older records).
  if (r.j.contains("sensor_models")) {
    const auto ms = r.at("sensor_models");
    for (std::size_t i = 0; i < ms.size(); ++i) {
      const auto m = ms.at(i);
      SensorModelInfo info;
      info.source = m.at("source").str();
      info.step = m.at("step").str();
      info.attempt = static_cast<int>(m.at("attempt").integer());
      info.path = m.at("path").str();
      info.sha256 = m.at("sha256").str();
      info.created_utc = m.at("created_utc").str();
      info.model = m.at("model").str();
      info.points = static_cast<int>(m.at("points").integer());
      info.design_verdict = m.at("design_verdict").str();
      info.design_message = m.at("design_message").str();
      info.joint_mount_base = m.at("joint_mount_base").boolean();
      info.units = read_units(m.at("units"));
      rec.sensor_models.push_back(std::move(info));
    }
  }
  if (r.j.contains("placements")) {
    const auto ps = r.at("placements");
    for (std::size_t i = 0; i < ps.size(); ++i) {
      const auto p = ps.at(i);
      rec.placements.push_back(
          {p.at("source").str(), p.at("step").str(), static_cast<int>(p.at("attempt").integer()),
           p.at("mount").numbers<7>(), p.at("base").numbers<7>(), p.at("rms_mm").number()});
    }
  }
  return rec;
}

}  // namespace ypsrig::reports
