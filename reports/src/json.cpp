// OpenHTF-shaped JSON of the record. Key order is fixed by construction
// (ordered_json), numbers are nlohmann's shortest round-trip form, NaN is null.
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <map>
#include <stdexcept>

#include "ypsrig/reports/writers.hpp"

namespace ypsrig::reports {

namespace {

using J = nlohmann::ordered_json;

// The version of ypsrig's own part of the record ($.ypsrig.format).
constexpr const char* kFormat = "ypsrig-record-2";

J json_number(double v) {
  return std::isfinite(v) ? J(v) : J(nullptr);
}
J json_optional(const std::optional<double>& v) {
  return v ? json_number(*v) : J(nullptr);
}
template <std::size_t N>
J arr(const std::array<double, N>& a) {
  J j = J::array();
  for (double v : a) j.push_back(json_number(v));
  return j;
}

// OpenHTF's log records carry Python logging's numbers (LogLevel's values);
// any other number reads as NOTSET.
LogLevel log_level_of_number(std::int64_t n) {
  for (LogLevel l : {LogLevel::kDebug, LogLevel::kInfo, LogLevel::kWarning, LogLevel::kError,
                     LogLevel::kCritical})
    if (n == static_cast<std::int64_t>(l)) return l;
  return LogLevel::kNotSet;
}

J unit_json(const Unit& u) {
  return J{{"name", u.name}, {"code", u.code}, {"suffix", u.suffix}};
}

J limits_json(const Limits& l) {
  return J{{"min", json_optional(l.min)},
           {"max", json_optional(l.max)},
           {"equals", json_optional(l.equals)},
           {"tolerance", l.tolerance},
           {"marginal", l.marginal}};
}

J uncertainty_json(const std::optional<Uncertainty>& u) {
  if (!u) return nullptr;
  J budget = J::array();
  for (const auto& b : u->budget)
    budget.push_back(J{{"source", b.source}, {"standard", json_number(b.standard)}});
  return J{{"standard", json_number(u->standard)},
           {"expanded", json_number(u->expanded)},
           {"coverage_factor", json_number(u->coverage_factor)},
           {"budget", budget}};
}

J decision_json(const Decision& d) {
  return J{{"rule", d.rule},
           {"guard_band", d.guard_band},
           {"acceptance_limits",
            J{{"min", json_optional(d.acceptance_min)}, {"max", json_optional(d.acceptance_max)}}},
           {"pfa", json_number(d.pfa)},
           {"outcome", d.outcome}};
}

// OpenHTF keys measurements and attachments by name; a repeated name gets
// "#2", "#3" so that nothing is overwritten.
void put_unique(J& object, const std::string& name, J value) {
  std::string key = name;
  for (int n = 2; object.contains(key); ++n) key = name + "#" + std::to_string(n);
  object[key] = std::move(value);
}

// OpenHTF's measurement outcomes: PASS, FAIL, UNSET, SKIPPED.
const char* openhtf_measurement_outcome(Outcome o) {
  switch (o) {
    case Outcome::kPass:
      return "PASS";
    case Outcome::kFail:
      return "FAIL";
    case Outcome::kSkip:
      return "SKIPPED";
    default:
      return "UNSET";
  }
}

// OpenHTF's phase outcomes: PASS, FAIL, SKIP, ERROR (null while running).
J openhtf_phase_outcome(Outcome o) {
  switch (o) {
    case Outcome::kPass:
    case Outcome::kFail:
    case Outcome::kSkip:
      return to_string(o);
    case Outcome::kError:
    case Outcome::kAborted:
    case Outcome::kTimeout:
      return "ERROR";
    default:
      return nullptr;
  }
}

// OpenHTF's test outcomes: PASS, FAIL, ERROR, TIMEOUT, ABORTED (null while running).
J openhtf_test_outcome(Outcome o) {
  if (o == Outcome::kRunning || o == Outcome::kUnset || o == Outcome::kSkip) return nullptr;
  return to_string(o);
}

// The phase executor's result: CONTINUE or SKIP, an exception for an error,
// null for a timeout (OpenHTF's PhaseExecutionOutcome).
J phase_result(const Phase& p) {
  switch (p.outcome) {
    case Outcome::kPass:
    case Outcome::kFail:
      return J{{"phase_result", "CONTINUE"}};
    case Outcome::kSkip:
      return J{{"phase_result", "SKIP"}};
    case Outcome::kError:
    case Outcome::kAborted:
      return J{{"phase_result", J{{"exc_type", p.outcome == Outcome::kError ? "ypsrig.StepError"
                                                                            : "ypsrig.Aborted"},
                                  {"exc_val", p.message},
                                  {"exc_tb", ""}}}};
    default:
      return J{{"phase_result", nullptr}};
  }
}

J measurement_json(const Measurement& m) {
  J j{{"name", m.name}, {"outcome", openhtf_measurement_outcome(m.outcome)}};
  if (const auto v = m.limits.validators(); !v.empty()) j["validators"] = v;
  if (!m.units.suffix.empty() || !m.units.code.empty()) j["units"] = unit_json(m.units);
  if (!m.docstring.empty()) j["docstring"] = m.docstring;
  // null when not measured (OpenHTF leaves the key out; null keeps readers
  // that index it simple).
  j["measured_value"] = json_number(m.measured_value);
  j["ypsrig"] = J{{"outcome", to_string(m.outcome)},
                  {"limits", limits_json(m.limits)},
                  {"statistic", m.statistic},
                  {"marginal", m.marginal},
                  {"retry_count", m.retry_count}};
  // Conformity (DESIGN.md "Record additions"): beside OpenHTF's keys.
  j["uncertainty"] = uncertainty_json(m.uncertainty);
  j["decision"] = decision_json(m.decision);
  return j;
}

J pose_json(const PoseSample& p) {
  J obs = J::array();
  for (const auto& o : p.observations)
    obs.push_back(J{{"led", o.led},
                    {"unit", o.unit},
                    {"u_px", json_number(o.u_px)},
                    {"residual_px", json_number(o.residual_px)},
                    {"status", o.status}});
  return J{{"index", p.index},
           {"repeat", p.repeat},
           {"t_ns", p.t_ns},
           {"commanded", arr(p.commanded.values)},
           {"actual", arr(p.actual.values)},
           {"truth", arr(p.truth)},
           {"solved", arr(p.solved)},
           {"status", p.status},
           // Derived (solved - truth) for consumers; ignored when reading.
           {"position_error_mm", arr(p.position_error_mm())},
           {"rotation_error_rad", json_number(p.rotation_error_rad())},
           {"position_uncertainty_mm", json_number(p.position_uncertainty_mm)},
           {"rotation_uncertainty_rad", json_number(p.rotation_uncertainty_rad)},
           {"observations", obs}};
}

J units_json(const std::vector<UnitModelInfo>& us) {
  J units = J::array();
  for (const auto& u : us) {
    J params = J::object();
    for (const auto& [k, v] : u.parameters) params[k] = json_number(v);
    units.push_back(J{{"name", u.name},
                      {"model", u.model},
                      {"parameters", params},
                      {"rms_px", json_number(u.rms_px)},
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

// An attachment by reference: OpenHTF's {mimetype, sha1} without the inline
// data, the file's path, SHA-256 and size under "ypsrig".
J attachment_json(const Attachment& a) {
  return J{{"mimetype", a.mimetype},
           {"sha1", a.sha1.empty() ? J(nullptr) : J(a.sha1)},
           {"ypsrig", J{{"path", a.path}, {"sha256", a.sha256}, {"size", a.size}}}};
}

J code_info(const std::string& name, const J& docstring) {
  return J{{"name", name}, {"docstring", docstring}, {"sourcecode", ""}};
}

J phase_json(const Phase& p, int descriptor_id, const std::vector<Attachment>& attachments) {
  J ms = J::object();
  for (const auto& m : p.measurements) put_unique(ms, m.name, measurement_json(m));
  J atts = J::object();
  for (const auto& a : attachments) put_unique(atts, a.name, attachment_json(a));
  J poses = J::array();
  for (const auto& s : p.poses) poses.push_back(pose_json(s));
  bool marginal = false;
  for (const auto& m : p.measurements) marginal |= m.marginal;
  return J{{"descriptor_id", descriptor_id},
           {"name", p.name},
           {"codeinfo", code_info(p.name, nullptr)},
           {"measurements", ms},
           {"options", nullptr},
           {"diagnosers", J::array()},
           {"subtest_name", nullptr},
           {"start_time_millis", p.start_time_millis},
           {"end_time_millis", p.end_time_millis},
           {"attachments", atts},
           {"diagnosis_results", J::array()},
           {"failure_diagnosis_results", J::array()},
           {"result", phase_result(p)},
           {"outcome", openhtf_phase_outcome(p.outcome)},
           {"marginal", marginal},
           {"ypsrig", J{{"kind", p.kind},
                        {"group", p.group},
                        {"attempt", p.attempt},
                        {"outcome", to_string(p.outcome)},
                        {"message", p.message},
                        {"station_start_ns", p.start_ns},
                        {"station_end_ns", p.end_ns},
                        {"wall_time_estimated", p.wall_time_estimated},
                        {"poses", poses}}},
           // Derived (ASTM E2919 style) for consumers; ignored when reading.
           {"statistics", statistics_json(phase_statistics(p))}};
}

// Reading, with the JSON path of every field in errors.
struct Reader {
  const J& j;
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
  bool has(const std::string& key) const { return j.is_object() && j.contains(key); }
  // The members of an object, in the order written.
  std::vector<std::pair<std::string, const J&>> object_items() const {
    if (!j.is_object()) bad("an object");
    std::vector<std::pair<std::string, const J&>> v;
    for (const auto& [k, x] : j.items()) v.emplace_back(k, x);
    return v;
  }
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
    const auto o = j.is_string() ? parse_outcome(j.get<std::string>()) : std::nullopt;
    if (!o) bad("PASS, FAIL, ERROR, ABORTED, TIMEOUT, RUNNING, SKIP or UNSET");
    return *o;
  }
  // OpenHTF's number, or the level's name.
  LogLevel log_level() const {
    if (!j.is_string()) return log_level_of_number(integer());
    const auto l = parse_log_level(j.get<std::string>());
    if (!l) bad("a log level number or NOTSET, DEBUG, INFO, WARNING, ERROR or CRITICAL");
    return *l;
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
  m.measured_value = r.has("measured_value") ? r.at("measured_value").number() : kNaN;
  if (r.has("units")) {
    const auto u = r.at("units");
    m.units = {u.at("name").str(), u.at("code").str(), u.at("suffix").str()};
  }
  m.docstring = r.has("docstring") ? r.at("docstring").str() : "";
  const auto x = r.at("ypsrig");
  m.outcome = x.at("outcome").outcome();
  const auto l = x.at("limits");
  m.limits.min = l.at("min").optional();
  m.limits.max = l.at("max").optional();
  m.limits.equals = l.at("equals").optional();
  m.limits.tolerance = l.at("tolerance").number();
  m.limits.marginal = l.at("marginal").number();
  m.statistic = x.at("statistic").str();
  m.marginal = x.at("marginal").boolean();
  m.retry_count = static_cast<int>(x.at("retry_count").integer());
  // Conformity fields: absent in records written before them.
  if (const auto unc = r.find("uncertainty"); unc && !unc->j.is_null()) {
    Uncertainty u;
    u.standard = unc->at("standard").number();
    u.expanded = unc->at("expanded").number();
    u.coverage_factor = unc->at("coverage_factor").number();
    const auto b = unc->at("budget");
    for (std::size_t i = 0; i < b.size(); ++i)
      u.budget.push_back({b.at(i).at("source").str(), b.at(i).at("standard").number()});
    m.uncertainty = std::move(u);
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
  p.commanded.values = r.at("commanded").numbers<kAxisKindCount>();
  p.actual.values = r.at("actual").numbers<kAxisKindCount>();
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
                              o.at("status").str(), o.at("residual_px").number()});
  }
  return p;
}

Attachment read_attachment(const std::string& name, const Reader& a) {
  const auto x = a.at("ypsrig");
  const auto sha1 = a.at("sha1");
  return {name,
          x.at("path").str(),
          a.at("mimetype").str(),
          x.at("sha256").str(),
          x.at("size").integer(),
          sha1.j.is_null() ? "" : sha1.str(),
          "",
          0};
}

Phase read_phase(const Reader& r, std::vector<Attachment>& attachments) {
  Phase p;
  p.name = r.at("name").str();
  p.start_time_millis = r.at("start_time_millis").integer();
  p.end_time_millis = r.at("end_time_millis").integer();
  const auto x = r.at("ypsrig");
  p.kind = x.at("kind").str();
  p.group = x.at("group").str();
  p.attempt = static_cast<int>(x.at("attempt").integer());
  p.outcome = x.at("outcome").outcome();
  p.message = x.at("message").str();
  p.start_ns = x.at("station_start_ns").integer();
  p.end_ns = x.at("station_end_ns").integer();
  p.wall_time_estimated = x.at("wall_time_estimated").boolean();
  const auto ms = r.at("measurements");
  for (const auto& [key, m] : ms.object_items())
    p.measurements.push_back(read_measurement({m, ms.path + "." + key}));
  const auto ps = x.at("poses");
  for (std::size_t i = 0; i < ps.size(); ++i) p.poses.push_back(read_pose(ps.at(i)));
  const auto as = r.at("attachments");
  for (const auto& [key, a] : as.object_items()) {
    auto att = read_attachment(key, {a, as.path + "." + key});
    att.step = p.name;
    att.attempt = p.attempt;
    attachments.push_back(std::move(att));
  }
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

std::string conformity_json(const Measurement& m) {
  return J{{"uncertainty", uncertainty_json(m.uncertainty)},
           {"decision", decision_json(m.decision)}}
      .dump();
}

std::string to_json(const Record& r) {
  J details = J::array();
  for (const auto& d : r.outcome_details)
    details.push_back(J{{"code", d.code}, {"description", d.description}});
  J meta = J::object();
  for (const auto& [k, v] : r.metadata) meta[k] = v;
  // Each attachment in its phase; the run's inputs (and any whose phase the
  // record lacks) under ypsrig.attachments.
  std::vector<std::vector<Attachment>> phase_atts(r.phases.size());
  J run_atts = J::object();
  for (const auto& a : r.attachments) {
    std::size_t i = 0;
    while (i < r.phases.size() &&
           (a.step.empty() || r.phases[i].name != a.step || r.phases[i].attempt != a.attempt))
      ++i;
    if (i < r.phases.size())
      phase_atts[i].push_back(a);
    else
      put_unique(run_atts, a.name, attachment_json(a));
  }
  // OpenHTF's descriptor_id identifies the phase definition: the same for
  // every attempt of a step.
  std::map<std::string, int> descriptor;
  J phases = J::array();
  for (std::size_t i = 0; i < r.phases.size(); ++i) {
    const auto& p = r.phases[i];
    const int id =
        descriptor.emplace(p.name, static_cast<int>(descriptor.size()) + 1).first->second;
    phases.push_back(phase_json(p, id, phase_atts[i]));
  }
  J logs = J::array();
  for (const auto& l : r.log_records)
    logs.push_back(J{{"level", static_cast<int>(l.level)},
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
                       {"rms_mm", json_number(p.rms_mm)}});
  const auto meta_or = [&](const char* key, const std::string& fallback) {
    const auto it = r.metadata.find(key);
    return it == r.metadata.end() || it->second.empty() ? fallback : it->second;
  };
  const std::string procedure = meta_or("procedure", "");
  const std::string version = meta_or("procedure_version", "");
  const J j{
      {"dut_id", r.dut_id},
      {"station_id", r.station_id},
      {"start_time_millis", r.start_time_millis},
      {"end_time_millis", r.end_time_millis},
      {"outcome", openhtf_test_outcome(r.outcome)},
      {"outcome_details", details},
      {"code_info",
       code_info(std::filesystem::path(meta_or("procedure_path", procedure)).filename().string(),
                 procedure.empty() ? J(nullptr)
                                   : J("ypsrig procedure " + procedure +
                                       (version.empty() ? "" : " version " + version)))},
      {"marginal", r.marginal()},
      {"metadata", meta},
      {"phases", phases},
      {"subtests", J::array()},
      {"branches", J::array()},
      {"diagnosers", J::array()},
      {"diagnoses", J::array()},
      {"log_records", logs},
      {"ypsrig", J{{"format", kFormat},
                   {"outcome", to_string(r.outcome)},
                   {"attachments", run_atts},
                   {"leds_world_mm", leds},
                   {"sensor_units", units_json(r.sensor_units)},
                   {"sensor_models", models},
                   {"placements", places}}}};
  return j.dump(2) + "\n";
}

Record from_json(const std::string& text) {
  J j;
  try {
    j = J::parse(text);
  } catch (const J::parse_error& e) {
    throw std::invalid_argument(std::string("record: not JSON: ") + e.what());
  }
  const Reader r{j, "$"};
  if (!r.has("ypsrig"))
    throw std::invalid_argument(
        "record $: no \"ypsrig\" object: not a ypsrig record (records written before "
        "ypsrig-record-2 are re-rendered from the journal: ypsrig report RUN --format json)");
  const auto x = r.at("ypsrig");
  if (x.at("format").str() != kFormat) x.at("format").bad(std::string("\"") + kFormat + "\"");
  Record rec;
  rec.dut_id = r.at("dut_id").str();
  rec.station_id = r.at("station_id").str();
  rec.start_time_millis = r.at("start_time_millis").integer();
  rec.end_time_millis = r.at("end_time_millis").integer();
  rec.outcome = x.at("outcome").outcome();
  const auto det = r.at("outcome_details");
  for (std::size_t i = 0; i < det.size(); ++i)
    rec.outcome_details.push_back({det.at(i).at("code").str(), det.at(i).at("description").str()});
  const auto meta = r.at("metadata");
  for (const auto& [k, v] : meta.object_items())
    rec.metadata[k] = Reader{v, meta.path + "." + k}.str();
  const auto as = x.at("attachments");
  for (const auto& [key, a] : as.object_items())
    rec.attachments.push_back(read_attachment(key, {a, as.path + "." + key}));
  const auto ph = r.at("phases");
  for (std::size_t i = 0; i < ph.size(); ++i)
    rec.phases.push_back(read_phase(ph.at(i), rec.attachments));
  const auto lg = r.at("log_records");
  for (std::size_t i = 0; i < lg.size(); ++i) {
    const auto l = lg.at(i);
    rec.log_records.push_back({l.at("level").log_level(), l.at("logger_name").str(),
                               l.at("message").str(), l.at("timestamp_millis").integer()});
  }
  const auto leds = x.at("leds_world_mm");
  for (std::size_t i = 0; i < leds.size(); ++i)
    rec.leds_world_mm.push_back(leds.at(i).numbers<3>());
  rec.sensor_units = read_units(x.at("sensor_units"));
  {
    const auto ms = x.at("sensor_models");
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
  {
    const auto ps = x.at("placements");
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
