#include "ypsrig/rig/procedure/loader.hpp"

#include <cmath>
#include <filesystem>
#include <map>
#include <regex>

#include "loader_parts.hpp"
#include "ypsrig/rig/config/csv.hpp"
#include "ypsrig/rig/config/file_kind.hpp"
#include "ypsrig/solver/geometry.hpp"

namespace ypsrig::rig::procedure {

namespace {

namespace fs = std::filesystem;
using std::chrono::milliseconds;

// Collects errors so that one pass reports every broken step.
struct Context {
  std::string base_dir;
  std::vector<ConfigError>* errors;
  std::map<std::string, SourceLocation> names;
  std::size_t max_poses = kDefaultMaxPoses;

  template <typename F>
  void guard(F&& f) {
    try {
      f();
    } catch (const ConfigError& e) {
      errors->push_back(e);
    }
  }
};

// Where a key of a mapping is written (the value's mark would point past it).
SourceLocation key_location(const YamlNode& map, const std::string& key) {
  for (const auto& kv : map.raw())
    if (kv.first.Scalar() == key) {
      const auto m = kv.first.Mark();
      return {map.file(), m.line + 1, m.column + 1};
    }
  return map.location();
}

double axis_value(AxisKind a, const YamlNode& n) {
  if (!is_prismatic(a)) return solver::deg2rad(n.as_double("an angle in degrees"));
  return n.as_double("a position in mm");
}

const char* kAxisChoice = "an axis: x, y, z, yaw_deg, pitch_deg or roll_deg";

}  // namespace

namespace detail {

// "an axis: ..." and, for a near miss such as `yaw`, the key meant.
std::string axis_expected(const std::string& key) {
  std::vector<std::string> keys;
  for (AxisKind a : kAllAxes) keys.emplace_back(file_key(a));
  const std::string guess = closest_key(key, keys);
  return kAxisChoice + (guess.empty() ? "" : "; did you mean '" + guess + "'?");
}

PlannedPose parse_pose_row(const YamlNode& item, const std::vector<AxisKind>& axes) {
  PlannedPose p;
  p.where = item.location();
  if (item.is_sequence()) {
    const auto vals = item.items();
    if (vals.size() != axes.size())
      item.fail("a pose of " + std::to_string(axes.size()) + " numbers (the plan's axes)");
    for (std::size_t i = 0; i < vals.size(); ++i) p.target[axes[i]] = axis_value(axes[i], vals[i]);
  } else if (item.is_map()) {
    for (const auto& [key, v] : item.entries()) {
      const auto a = axis_from_file_key(key);
      if (!a) throw ConfigError(v.location(), v.path(), key, axis_expected(key));
      p.target[*a] = axis_value(*a, v);
    }
  } else {
    item.fail("a pose: a list of numbers or a mapping of axis values");
  }
  return p;
}

}  // namespace detail

namespace {

using detail::axis_expected;
using detail::parse_pose_row;

AxisKind parse_axis_key(const YamlNode& key_node, const std::string& key) {
  auto a = axis_from_file_key(key);
  if (!a) key_node.fail(axis_expected(key));
  return *a;
}

milliseconds seconds_to_ms(const YamlNode& n, const std::string& expected, bool allow_zero) {
  const double s = n.as_double(expected);
  if (s < 0 || (!allow_zero && s == 0) || s > 86400) n.fail(expected);
  return milliseconds(static_cast<long long>(std::llround(s * 1000.0)));
}

// ---- pose plans ------------------------------------------------------------

std::string at_most_poses(std::size_t max_poses) {
  return "at most " + std::to_string(max_poses) + " poses (the procedure's max_poses)";
}

// Values from `from` by index, never by accumulation, so round-off cannot
// stall the sequence; values that double precision cannot tell apart (a step
// too small for the magnitude of `from`) are refused rather than repeated.
std::vector<double> axis_values(const YamlNode& n, double from, double delta, std::size_t k,
                                double scale) {
  std::vector<double> out;
  out.reserve(k);
  double prev = from;
  for (std::size_t i = 0; i < k; ++i) {
    const double v = from + delta * static_cast<double>(i);
    if (i > 0 && v == prev)
      n.fail("a step that changes the value in double precision (it cannot advance past " +
             csv_number(v) + ")");
    out.push_back(scale * v);
    prev = v;
  }
  return out;
}

std::vector<double> parse_grid_axis(AxisKind a, const YamlNode& n, std::size_t max_poses) {
  std::vector<double> out;
  const double scale = !is_prismatic(a) ? solver::deg2rad(1.0) : 1.0;
  if (n.is_scalar()) {
    out.push_back(axis_value(a, n));
  } else if (n.is_sequence()) {
    if (n.raw().size() > max_poses) n.fail("a list of " + at_most_poses(max_poses));
    for (const auto& v : n.items()) out.push_back(axis_value(a, v));
    if (out.empty()) n.fail("a non-empty list of values");
  } else if (n.is_map()) {
    n.expect_keys({"from", "to", "count", "step"});
    const double from = n.get_double("from"), to = n.get_double("to");
    if (n.has("count") == n.has("step")) n.fail("exactly one of 'count' and 'step'");
    const std::string count_range = "a count from 1 to " + std::to_string(max_poses);
    if (auto c = n.find("count")) {
      const long long k = c->as_int(count_range);
      if (k < 1 || static_cast<unsigned long long>(k) > max_poses) c->fail(count_range);
      const auto kk = static_cast<std::size_t>(k);
      if (kk == 1) return {scale * from};
      if (from == to) c->fail("a count of 1 when 'from' equals 'to'");
      out = axis_values(*c, from, (to - from) / static_cast<double>(kk - 1), kk, scale);
    } else {
      const auto s = n.at("step");
      const double step = s.as_double("a positive step");
      if (!(step > 0)) s.fail("a positive step");
      if (to < from) n.at("to").fail("'to' >= 'from'");
      const double span = (to - from) / step;
      if (!(span < static_cast<double>(max_poses)))
        s.fail("a step giving " + at_most_poses(max_poses) + " on this axis");
      // A billionth of a step of slack so that 0:0.3:0.1 ends at 0.3 despite round-off.
      const auto k = static_cast<std::size_t>(std::floor(span + 1e-9)) + 1;
      out = axis_values(s, from, step, k, scale);
    }
  } else {
    n.fail("a value, a list of values or {from, to, count|step}");
  }
  return out;
}

std::vector<PlannedPose> read_csv_poses(const YamlNode& where, const std::string& path,
                                        std::size_t max_poses) {
  if (!fs::exists(path)) where.fail("an existing CSV file (looked for " + path + ")");
  const CsvTable t = CsvTable::read_file(path, {}, max_poses);
  std::vector<AxisKind> present;
  for (AxisKind a : kAllAxes)
    if (t.has_column(file_key(a))) present.push_back(a);
  if (present.empty())
    throw ConfigError({path, 1, 1}, "", "",
                      "a header with at least one axis column (x, y, z, "
                      "yaw_deg, pitch_deg, roll_deg)");
  std::vector<PlannedPose> out;
  for (std::size_t r = 0; r < t.rows(); ++r) {
    PlannedPose p;
    p.where = {path, t.line_of(r), 0};
    for (AxisKind a : present) {
      const double v = t.number(r, file_key(a));
      p.target[a] = !is_prismatic(a) ? solver::deg2rad(v) : v;
    }
    out.push_back(p);
  }
  if (out.empty()) throw ConfigError({path, 1, 0}, "", "", "at least one pose row");
  return out;
}

// A step's `order:` of its poses: true for `as-written`, false for `shortest`
// (the default: the engine orders them for the least travel time).
bool parse_as_written(const YamlNode& step) {
  const auto o = step.find("order");
  if (!o) return false;
  const std::string v = o->as_string();
  if (v != "as-written" && v != "shortest") o->fail("'shortest' (the default) or 'as-written'");
  return v == "as-written";
}

PosePlan parse_plan(const YamlNode& n, Context& ctx) {
  n.expect_keys({"list", "axes", "grid", "csv", "random"});
  PosePlan plan;
  plan.where = n.location();
  const int kinds =
      int(n.has("list")) + int(n.has("grid")) + int(n.has("csv")) + int(n.has("random"));
  if (kinds != 1) n.fail("exactly one of 'list', 'grid', 'csv', 'random'");
  if (n.has("axes") && !n.has("list")) n.at("axes").fail("'axes' only with 'list'");

  if (auto l = n.find("list")) {
    std::vector<AxisKind> axes = {AxisKind::kX, AxisKind::kY, AxisKind::kZ, AxisKind::kYaw};
    if (auto ax = n.find("axes")) {
      axes.clear();
      for (const auto& k : ax->items()) {
        const AxisKind a = parse_axis_key(k, k.as_string("an axis key"));
        for (AxisKind b : axes)
          if (a == b) k.fail("each axis once");
        axes.push_back(a);
      }
      if (axes.empty()) ax->fail("a non-empty list of axis keys");
    }
    // Counted before a pose is built: a huge list is refused, not materialised.
    if (l->is_sequence() && l->raw().size() > ctx.max_poses)
      l->fail("a list of " + at_most_poses(ctx.max_poses) + " (got " +
              std::to_string(l->raw().size()) + ")");
    ListPlan lp;
    for (const auto& item : l->items()) lp.poses.push_back(parse_pose_row(item, axes));
    if (lp.poses.empty()) l->fail("a non-empty list of poses");
    plan.kind = std::move(lp);
  } else if (auto g = n.find("grid")) {
    GridPlan gp;
    std::size_t total = 1;
    for (const auto& [key, v] : g->entries()) {
      if (!axis_from_file_key(key))
        throw ConfigError(key_location(*g, key), v.path(), key, axis_expected(key));
      const AxisKind a = *axis_from_file_key(key);
      gp.axes.push_back({a, parse_grid_axis(a, v, ctx.max_poses), v.location()});
      total *= gp.axes.back().values.size();  // each factor <= max_poses: no overflow
      if (total > ctx.max_poses) g->fail("a grid of " + at_most_poses(ctx.max_poses));
    }
    if (gp.axes.empty()) g->fail("a mapping of at least one axis to its values");
    plan.kind = std::move(gp);
  } else if (auto c = n.find("csv")) {
    std::string file;
    if (c->is_map()) {
      c->expect_keys({"file"});
      file = c->get_string("file");
    } else {
      file = c->as_string("a CSV file name or {file: NAME}");
    }
    const fs::path p =
        fs::path(file).is_absolute() ? fs::path(file) : fs::path(ctx.base_dir) / file;
    CsvPlan cp{p.lexically_normal().string(), {}};
    cp.poses = read_csv_poses(*c, cp.path, ctx.max_poses);
    plan.kind = std::move(cp);
  } else {
    const auto r = n.at("random");
    r.expect_keys({"count", "seed", "inside", "x", "y", "z", "yaw_deg", "pitch_deg", "roll_deg"});
    RandomPlan rp;
    const auto cn = r.at("count");
    const std::string count_range = "a pose count from 1 to " + std::to_string(ctx.max_poses);
    const long long count = cn.as_int(count_range);
    if (count < 1 || static_cast<unsigned long long>(count) > ctx.max_poses) cn.fail(count_range);
    rp.count = static_cast<std::size_t>(count);
    const auto sn = r.at("seed");  // required: a run must be reproducible
    const long long seed = sn.as_int("a non-negative integer seed");
    if (seed < 0) sn.fail("a non-negative integer seed");
    rp.seed = static_cast<std::uint64_t>(seed);
    if (auto in = r.find("inside"))
      rp.inside = in->as_choice<RandomPlan::Inside>(
          {{"soft_limits", RandomPlan::Inside::kSoftLimits},
           {"field_of_view", RandomPlan::Inside::kFieldOfView}},
          "'soft_limits' or 'field_of_view'");
    for (const auto& [key, v] : r.entries()) {
      const auto a = axis_from_file_key(key);
      if (!a) continue;
      const auto lohi = v.as_doubles(2, "a range [lo, hi]");
      if (!(lohi[0] <= lohi[1])) v.fail("a range [lo, hi] with lo <= hi");
      const double s = file_to_code(*a);
      rp.ranges.push_back({*a, s * lohi[0], s * lohi[1], v.location()});
    }
    plan.kind = std::move(rp);
  }
  return plan;
}

// ---- limits ------------------------------------------------------------------

Statistic parse_stat(const YamlNode& n) {
  const std::string s = n.as_string();
  for (Statistic st : {Statistic::kMax, Statistic::kMin, Statistic::kMean, Statistic::kRms,
                       Statistic::kP95, Statistic::kCount})
    if (s == to_string(st)) return st;
  n.fail("a statistic: max, min, mean, rms, p95 or count");
}

MeasurementSpec parse_limit(const std::string& key, const YamlNode& n, const YamlNode& parent,
                            unsigned step_mask, const char* step_kind) {
  MeasurementSpec m;
  m.where = key_location(parent, key);
  m.name = key;
  if (!std::regex_match(key, std::regex("[a-z][a-z0-9_]*")))
    throw ConfigError(m.where, n.path(), key,
                      "a measurement name of lower-case letters, digits and '_'");
  std::string metric = key;
  if (n.is_map())
    if (auto mt = n.find("metric")) metric = mt->as_string("a measurement of the catalogue");
  const MetricInfo* info = find_metric(metric);
  if (!info) {
    std::string known;
    std::vector<std::string> keys;
    for (const auto& i : metric_catalogue()) {
      known += std::string(known.empty() ? "" : ", ") + i.key;
      keys.emplace_back(i.key);
    }
    const std::string guess = closest_key(metric, keys);
    throw ConfigError(
        n.is_map() && n.has("metric") ? n.at("metric").location() : m.where, n.path(), metric,
        "a known measurement: " + known + (guess.empty() ? "" : "; did you mean '" + guess + "'?"));
  }
  if (!(info->steps & step_mask))
    throw ConfigError(m.where, n.path(), metric,
                      std::string("a measurement a '") + step_kind + "' step produces");
  m.metric = info->key;
  m.unit = info->unit;
  m.stat = info->default_stat;
  n.expect_keys({"min", "max", "range", "equals", "tolerance", "marginal", "stat", "unit", "metric",
                 "rule", "guard_band", "inconclusive"});
  Limits& l = m.limits;
  if (auto u = n.find("unit"); u && u->as_string() != info->unit)
    u->fail(std::string("the unit of ") + info->key + ": '" + info->unit + "'");
  if (auto s = n.find("stat")) m.stat = parse_stat(*s);
  if (auto r = n.find("range")) {
    if (n.has("min") || n.has("max")) r->fail("either 'range' or 'min'/'max', not both");
    const auto v = r->as_doubles(2, "a range [min, max]");
    l.min = v[0];
    l.max = v[1];
  }
  if (auto v = n.find("min")) l.min = v->as_double();
  if (auto v = n.find("max")) l.max = v->as_double();
  if (auto e = n.find("equals")) {
    if (l.min || l.max) e->fail("either 'equals' or a range, not both");
    l.equals = e->as_double();
    if (auto t = n.find("tolerance")) {
      l.tolerance = t->as_double("a tolerance >= 0");
      if (l.tolerance < 0) t->fail("a tolerance >= 0");
    }
  } else if (auto t = n.find("tolerance")) {
    t->fail("'tolerance' only with 'equals'");
  }
  if (l.empty()) n.fail("at least one of 'min', 'max', 'range' or 'equals'");
  if (l.min && l.max && *l.min > *l.max)
    (n.has("range") ? n.at("range") : n.at("min")).fail("min <= max");
  if (auto mg = n.find("marginal")) {
    l.marginal = mg->as_double("a marginal band >= 0");
    if (l.marginal < 0) mg->fail("a marginal band >= 0");
    if (l.min && l.max && 2 * l.marginal > *l.max - *l.min)
      mg->fail("a marginal band at most half the range's width");
    if (l.equals && l.marginal > l.tolerance) mg->fail("a marginal band at most the tolerance");
  }
  if (auto r = n.find("rule")) {
    const std::string v = r->as_string("'simple' or 'guarded'");
    if (v == "guarded")
      m.decision.rule = solver::DecisionRule::kGuarded;
    else if (v != "simple")
      r->fail("'simple' (ILAC-G8) or 'guarded' (ISO 14253-1)");
  }
  if (auto g = n.find("guard_band")) {
    if (m.decision.rule != solver::DecisionRule::kGuarded)
      g->fail("'guard_band' only with rule: guarded");
    m.decision.guard_band = g->as_double("a guard band >= 0 (multiple of U)");
    if (!(m.decision.guard_band >= 0) || m.decision.guard_band > 10)
      g->fail("a guard band in [0, 10] (multiple of U)");
  }
  if (auto i = n.find("inconclusive")) {
    if (m.decision.rule != solver::DecisionRule::kGuarded)
      i->fail("'inconclusive' only with rule: guarded");
    const std::string v = i->as_string("'fail' or 'retest'");
    if (v == "fail")
      m.decision.inconclusive = OnInconclusive::kFail;
    else if (v != "retest")
      i->fail("'fail' or 'retest' (the step once more, then fail)");
  }
  return m;
}

std::vector<MeasurementSpec> parse_limits(const YamlNode& n, unsigned mask, const char* kind) {
  std::vector<MeasurementSpec> out;
  for (const auto& [key, v] : n.entries()) out.push_back(parse_limit(key, v, n, mask, kind));
  if (out.empty()) n.fail("at least one measurement");
  return out;
}

// ---- steps -------------------------------------------------------------------

constexpr const char* kStepKinds[] = {"home",     "leds",  "measure", "calibrate",
                                      "register", "check", "track",   "survey",
                                      "prompt",   "wait",  "steps"};

// A step's `output`, kept as written: a relative name is resolved against the
// run's output directory (a shipped procedure does not write next to itself),
// and may not leave it: a procedure must not replace files elsewhere.
std::string parse_output(const YamlNode& o, const std::string& expected) {
  std::string v = o.as_string(expected);
  const fs::path out(v);
  bool climbs = false;
  for (const auto& part : out) climbs = climbs || part == "..";
  if (v.empty() || out.is_absolute() || climbs || !out.has_filename())
    o.fail("a file name inside the run's --out directory (relative, without '..')");
  return v;
}

std::vector<Step> parse_steps(const YamlNode& list, Context& ctx, const std::string& prefix);

// A step's own `name` may sit inside its body (measure: {name: ...}) or beside it.
void take_inner_name(const YamlNode& body, std::string& name, const YamlNode& step) {
  if (auto nm = body.find("name")) {
    if (step.has("name")) nm->fail("the name given once (inside the step or beside it)");
    name = nm->as_string("a step name");
  }
}

Step parse_step(const YamlNode& n, Context& ctx, const std::string& default_name) {
  n.expect_keys({"home", "leds", "measure", "calibrate", "register", "check", "track", "survey",
                 "prompt", "wait", "steps", "name", "retry", "timeout_s"});
  Step s;
  s.where = n.location();
  std::string kind;
  for (const char* k : kStepKinds) {
    if (n.has(k)) {
      if (!kind.empty()) n.at(k).fail("one step kind per step (already '" + kind + "')");
      kind = k;
    }
  }
  if (kind.empty())
    n.fail(
        "a step: one of home, leds, measure, calibrate, register, check, track, survey, prompt, "
        "wait, steps");
  s.name = n.get_string("name", "");
  const YamlNode b = n.at(kind);

  if (kind == "home") {
    HomeStep h;
    // `home: all`, `home: [x, y]`, or `home: {axes: all, reference: always}`.
    if (b.is_map()) {
      b.expect_keys({"axes", "reference"});
      if (auto r = b.find("reference"))
        h.reference = r->as_choice<HomeStep::Reference>(
            {{"if-needed", HomeStep::Reference::kIfNeeded},
             {"always", HomeStep::Reference::kAlways}},
            "'if-needed' or 'always'");
    }
    const YamlNode axes = b.is_map() ? b.at("axes") : b;
    if (axes.is_scalar() && axes.scalar_text() == "all") {
    } else if (axes.is_sequence()) {
      for (const auto& k : axes.items()) {
        std::string key = k.as_string("an axis key");
        if (key == "yaw" || key == "pitch" || key == "roll") key += "_deg";
        h.axes.push_back(parse_axis_key(k, key));
      }
    } else {
      axes.fail(b.is_map() ? "'all' or a list of axes"
                           : "'all', a list of axes, or {axes: ..., reference: ...}");
    }
    s.body = h;
  } else if (kind == "leds") {
    if (!(b.is_scalar() && (b.scalar_text() == "off" || b.scalar_text() == "false")))
      b.fail("'off' (LEDs are lit only by measure steps)");
    s.body = LedsStep{false};
  } else if (kind == "measure") {
    b.expect_keys({"name", "poses", "order", "repeat", "limits", "raw_lines"});
    take_inner_name(b, s.name, n);
    MeasureStep m;
    m.poses = parse_plan(b.at("poses"), ctx);
    m.poses.as_written = parse_as_written(b);
    if (auto r = b.find("repeat")) {
      const long long k = r->as_int("a repeat count from 1 to 1000");
      if (k < 1 || k > 1000) r->fail("a repeat count from 1 to 1000");
      m.repeat = static_cast<int>(k);
    }
    if (auto l = b.find("limits")) m.measurements = parse_limits(*l, kInMeasure, "measure");
    if (auto r = b.find("raw_lines")) m.keep_raw_lines = r->as_bool();
    for (const auto& spec : m.measurements)
      if (spec.metric.find("repeatability") != std::string::npos && m.repeat < 2)
        throw ConfigError(spec.where, spec.metric, "repeat: " + std::to_string(m.repeat),
                          "'repeat' >= 2 for a repeatability measurement");
    s.body = std::move(m);
  } else if (kind == "calibrate") {
    b.expect_keys({"name", "poses", "order", "model", "output", "limits"});
    take_inner_name(b, s.name, n);
    CalibrateStep c;
    c.poses = parse_plan(b.at("poses"), ctx);
    c.poses.as_written = parse_as_written(b);
    if (auto m = b.find("model")) {
      const std::string v = m->as_string();
      if (v == "physical")
        c.model = CalibrationModel::kPhysical;
      else if (v == "dlt7")
        c.model = CalibrationModel::kDlt7;
      else if (v == "lcoef4")
        c.model = CalibrationModel::kLcoef4;
      else
        m->fail("a model: physical, dlt7 or lcoef4");
    }
    if (auto o = b.find("output")) c.output = parse_output(*o, "a calibration file name");
    if (auto l = b.find("limits")) c.measurements = parse_limits(*l, kInCalibrate, "calibrate");
    s.body = std::move(c);
  } else if (kind == "register") {
    b.expect_keys({"name", "poses", "order", "min_rotation_deg", "limits"});
    take_inner_name(b, s.name, n);
    RegisterStep r;
    r.poses = parse_plan(b.at("poses"), ctx);
    r.poses.as_written = parse_as_written(b);
    if (auto m = b.find("min_rotation_deg")) {
      r.min_rotation_deg = m->as_double("an angle in degrees in [0, 180]");
      if (r.min_rotation_deg < 0 || r.min_rotation_deg > 180)
        m->fail("an angle in degrees in [0, 180]");
    }
    if (auto l = b.find("limits")) r.measurements = parse_limits(*l, kInRegister, "register");
    s.body = std::move(r);
  } else if (kind == "check") {
    b.expect_keys({"name", "limits"});
    take_inner_name(b, s.name, n);
    CheckStep c;
    c.measurements = parse_limits(b.at("limits"), kInCheck, "check");
    s.body = std::move(c);
  } else if (kind == "track") {
    b.expect_keys({"name", "path", "flash_rate_hz", "settle_s", "filter", "limits"});
    take_inner_name(b, s.name, n);
    TrackStep t = detail::parse_track_body(b);
    t.measurements = parse_limits(b.at("limits"), kInTrack, "track");
    s.body = std::move(t);
  } else if (kind == "survey") {
    b.expect_keys({"name", "poses", "order", "output", "solve_mount", "limits"});
    take_inner_name(b, s.name, n);
    SurveyStep v;
    v.poses = parse_plan(b.at("poses"), ctx);
    v.poses.as_written = parse_as_written(b);
    if (auto o = b.find("output")) v.output = parse_output(*o, "an LED CSV file name");
    if (auto m = b.find("solve_mount")) v.solve_mount = m->as_bool();
    if (auto l = b.find("limits")) v.measurements = parse_limits(*l, kInSurvey, "survey");
    s.body = std::move(v);
  } else if (kind == "prompt") {
    b.expect_keys({"text", "pattern", "into"});
    PromptStep p;
    p.text = b.get_string("text");
    if (auto pat = b.find("pattern")) {
      p.pattern = pat->as_string("a regular expression");
      try {
        std::regex re(p.pattern, std::regex::ECMAScript);
      } catch (const std::regex_error& e) {
        pat->fail(std::string("a valid ECMAScript regular expression (") + e.what() + ")");
      }
    }
    p.into = b.get_string("into", "");
    if (!p.into.empty() && !std::regex_match(p.into, std::regex("[a-z][a-z0-9_]*")))
      b.at("into").fail("a field name of lower-case letters, digits and '_'");
    s.body = std::move(p);
  } else if (kind == "wait") {
    WaitStep w;
    if (b.is_map()) {
      b.expect_keys({"seconds"});
      w.duration = seconds_to_ms(b.at("seconds"), "a duration in seconds from 0 to 86400", true);
    } else {
      w.duration = seconds_to_ms(b, "a duration in seconds from 0 to 86400", true);
    }
    s.body = w;
  } else {  // steps: a group, usually with a retry
    GroupStep g;
    if (b.items().empty()) b.fail("a non-empty list of steps");
    g.steps = parse_steps(b, ctx, default_name + ".steps");
    s.body = std::move(g);
  }

  if (auto r = n.find("retry")) {
    r->expect_keys({"limit", "delay_s", "on_exhausted"});
    RetryPolicy rp;
    rp.where = r->location();
    const auto ln = r->at("limit");
    const long long lim = ln.as_int("a retry limit from 0 to 100");
    if (lim < 0 || lim > 100) ln.fail("a retry limit from 0 to 100");
    rp.limit = static_cast<int>(lim);
    if (auto d = r->find("delay_s"))
      rp.delay = seconds_to_ms(*d, "a delay in seconds from 0 to 86400", true);
    if (auto o = r->find("on_exhausted")) {
      const std::string v = o->as_string();
      if (v == "fail")
        rp.on_exhausted = OnExhausted::kFail;
      else if (v == "error")
        rp.on_exhausted = OnExhausted::kError;
      else if (v == "abort")
        rp.on_exhausted = OnExhausted::kAbort;
      else if (v == "continue")
        rp.on_exhausted = OnExhausted::kContinue;
      else
        o->fail("'fail', 'error', 'abort' or 'continue'");
    }
    s.retry = rp;
  }
  if (auto t = n.find("timeout_s"))
    s.timeout = seconds_to_ms(*t, "a timeout in seconds in (0, 86400]", false);

  if (s.name.empty()) s.name = default_name;
  if (auto [it, fresh] = ctx.names.emplace(s.name, s.where); !fresh)
    throw ConfigError(s.where, "name", s.name,
                      "a step name used once (first used at " + it->second.str() + ")");
  return s;
}

std::vector<Step> parse_steps(const YamlNode& list, Context& ctx, const std::string& prefix) {
  std::vector<Step> out;
  const auto items = list.items();
  for (std::size_t i = 0; i < items.size(); ++i) {
    ctx.guard(
        [&] { out.push_back(parse_step(items[i], ctx, prefix + "[" + std::to_string(i) + "]")); });
  }
  return out;
}

}  // namespace

ParseResult parse_procedure(const YamlNode& n) {
  ParseResult res;
  Context ctx{fs::path(n.file()).parent_path().string(), &res.errors, {}};
  Procedure& p = res.procedure;
  p.file = n.file();
  try {
    expect_file_kind(n, FileKind::kProcedure);
  } catch (const ConfigError& e) {
    res.errors.push_back(e);
    return res;
  }
  ctx.guard([&] {
    n.expect_keys({"procedure", "version", "description", "requires", "qualification", "max_poses",
                   "setup", "main", "teardown"});
  });
  if (!n.is_map()) return res;
  ctx.guard([&] {
    if (auto m = n.find("max_poses")) {
      const std::string range = "a pose bound from 1 to " + std::to_string(kMaxPosesCeiling);
      const long long k = m->as_int(range);
      if (k < 1 || static_cast<unsigned long long>(k) > kMaxPosesCeiling) m->fail(range);
      p.max_poses = ctx.max_poses = static_cast<std::size_t>(k);
    }
  });
  ctx.guard([&] { p.name = n.at("procedure").as_string("the procedure's name"); });
  ctx.guard([&] { p.version = n.at("version").as_string("a version (number or text)"); });
  ctx.guard([&] { p.description = n.get_string("description", ""); });
  ctx.guard([&] {
    if (auto r = n.find("requires")) p.requires_ = detail::parse_requirements(*r);
  });
  ctx.guard([&] {
    if (auto q = n.find("qualification")) p.qualification = detail::parse_qualification_policy(*q);
  });
  for (auto [key, section] : {std::pair{"setup", &p.setup}, std::pair{"main", &p.main},
                              std::pair{"teardown", &p.teardown}}) {
    ctx.guard([&, key = key, section = section] {
      auto s = n.find(key);
      if (!s) {
        if (std::string(key) == "main") n.at("main");  // throws: main is required
        return;
      }
      if (s->raw().IsNull()) return;  // "setup:" with nothing under it
      *section = parse_steps(*s, ctx, key);
    });
  }
  if (res.errors.empty() && p.main.empty())
    ctx.guard([&] { n.at("main").fail("at least one step in 'main'"); });
  return res;
}

ParseResult parse_procedure_file(const std::string& path) {
  try {
    return parse_procedure(YamlNode::load_file(path));
  } catch (const ConfigError& e) {
    ParseResult r;
    r.errors.push_back(e);
    return r;
  }
}

Procedure load_procedure(const std::string& path) {
  auto r = parse_procedure_file(path);
  if (!r.errors.empty()) throw r.errors.front();
  return std::move(r.procedure);
}

Procedure load_procedure_string(const std::string& text, const std::string& name) {
  auto r = parse_procedure(YamlNode::load_string(text, name));
  if (!r.errors.empty()) throw r.errors.front();
  return std::move(r.procedure);
}

}  // namespace ypsrig::rig::procedure
