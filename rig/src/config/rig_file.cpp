#include "ypsrig/rig/config/rig_file.hpp"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <set>
#include <span>

#include "ypsrig/rig/config/csv.hpp"
#include "ypsrig/rig/config/file_kind.hpp"
#include "ypsrig/rig/config/sensor_file.hpp"

namespace ypsrig::rig {

using drivers::AxisKind;
using drivers::AxisRange;
using solver::deg2rad;
using solver::Vec3;

namespace {

std::string resolve(const std::string& base_dir, const std::string& p) {
  const std::filesystem::path path(p);
  if (path.is_absolute() || base_dir.empty()) return p;
  return (std::filesystem::path(base_dir) / path).lexically_normal().string();
}

// Per-axis mappings are keyed by file_key() (foundation/axis.hpp); a value
// times file_to_code() is in mm or rad.
const char* kExpectedAxisKey =
    "an axis key: x, y, z (mm) or yaw_deg, pitch_deg, roll_deg (degrees)";

bool has_axis(const std::vector<AxisKind>& axes, AxisKind a) {
  for (AxisKind b : axes)
    if (a == b) return true;
  return false;
}

// Every entry of a per-axis mapping, checked against the stage's axes.
template <typename F>
void for_each_axis(const YamlNode& map, const std::vector<AxisKind>& axes, F&& f) {
  for (const auto& [key, value] : map.entries()) {
    const auto a = axis_from_file_key(key);
    if (!a) {
      std::vector<std::string> keys;
      for (AxisKind k : drivers::kAllAxes) keys.emplace_back(file_key(k));
      const std::string guess = closest_key(key, keys);
      value.fail(std::string(kExpectedAxisKey) + " (got key '" + key + "'" +
                 (guess.empty() ? "" : "; did you mean '" + guess + "'?") + ")");
    }
    if (!has_axis(axes, *a))
      value.fail(std::string("an axis listed in stage.axes (this stage has no ") +
                 drivers::to_string(*a) + " axis)");
    f(*a, value);
  }
}

AxisRange parse_range(const YamlNode& n, double to_code) {
  const auto v = n.as_doubles(2, "[min, max] with min < max");
  if (!(v[0] < v[1])) n.fail("[min, max] with min < max");
  return {v[0] * to_code, v[1] * to_code};
}

double positive(const YamlNode& map, const std::string& key, double fallback, double to_code,
                const std::string& what) {
  const double v = map.get_double(key, fallback / to_code, what) * to_code;
  if (!(v > 0)) map.at(key).fail(what + " > 0");
  return v;
}
double non_negative(const YamlNode& map, const std::string& key, double fallback, double to_code,
                    const std::string& what) {
  const double v = map.get_double(key, fallback / to_code, what) * to_code;
  if (!(v >= 0)) map.at(key).fail(what + " >= 0");
  return v;
}
drivers::Nanoseconds from_ms(double ms) {
  return drivers::Nanoseconds(static_cast<drivers::Nanoseconds::rep>(std::llround(ms * 1e6)));
}
double to_ms(drivers::Nanoseconds t) {
  return static_cast<double>(t.count()) * 1e-6;
}

// Defaults of a simulated axis: the AxisDynamics defaults suit a prismatic
// axis in mm; a revolute axis gets values of the same character in rad.
drivers::sim::AxisDynamics default_dynamics(AxisKind a) {
  drivers::sim::AxisDynamics d;
  if (drivers::is_prismatic(a)) return d;
  d.max_velocity = deg2rad(60);
  d.max_acceleration = deg2rad(300);
  d.quick_stop_deceleration = deg2rad(2000);
  d.homing_velocity = deg2rad(20);
  d.encoder_resolution = deg2rad(0.0005);
  d.in_position_window = deg2rad(0.003);
  d.ringing_amplitude = deg2rad(0.01);
  d.ringing_reference = deg2rad(45);
  d.repeatability_sigma = deg2rad(0.001);
  return d;
}

drivers::sim::AxisDynamics parse_dynamics(const YamlNode& n, AxisKind a, double k) {
  n.expect_keys({"max_velocity", "max_acceleration", "quick_stop_deceleration", "homing_velocity",
                 "encoder_resolution", "in_position_window", "settle_ms", "ringing_amplitude",
                 "ringing_reference", "ringing_frequency_hz", "ringing_decay_ms",
                 "repeatability_sigma", "stall_detect_ms"});
  drivers::sim::AxisDynamics d = default_dynamics(a);
  d.max_velocity = positive(n, "max_velocity", d.max_velocity, k, "a velocity per s");
  d.max_acceleration =
      positive(n, "max_acceleration", d.max_acceleration, k, "an acceleration per s^2");
  d.quick_stop_deceleration = positive(n, "quick_stop_deceleration", d.quick_stop_deceleration, k,
                                       "a deceleration per s^2");
  d.homing_velocity = positive(n, "homing_velocity", d.homing_velocity, k, "a velocity per s");
  d.encoder_resolution =
      non_negative(n, "encoder_resolution", d.encoder_resolution, k, "an encoder step");
  d.in_position_window =
      positive(n, "in_position_window", d.in_position_window, k, "an in-position window");
  d.settle_time = from_ms(non_negative(n, "settle_ms", to_ms(d.settle_time), 1, "a time in ms"));
  d.ringing_amplitude =
      non_negative(n, "ringing_amplitude", d.ringing_amplitude, k, "a ringing amplitude");
  d.ringing_reference =
      positive(n, "ringing_reference", d.ringing_reference, k, "a reference travel");
  d.ringing_frequency_hz =
      positive(n, "ringing_frequency_hz", d.ringing_frequency_hz, 1, "a frequency in Hz");
  d.ringing_decay =
      from_ms(positive(n, "ringing_decay_ms", to_ms(d.ringing_decay), 1, "a time in ms"));
  d.repeatability_sigma =
      non_negative(n, "repeatability_sigma", d.repeatability_sigma, k, "a 1-sigma error");
  d.stall_detect_time =
      from_ms(positive(n, "stall_detect_ms", to_ms(d.stall_detect_time), 1, "a time in ms"));
  return d;
}

drivers::AxisGeometry parse_axis_error(const YamlNode& n, AxisKind a) {
  n.expect_keys({"scale_error", "tilt_deg", "pivot_offset_mm"});
  drivers::AxisGeometry g;
  g.scale_error = n.get_double("scale_error", 0.0, "a relative scale error");
  if (std::abs(g.scale_error) > 0.01)
    n.at("scale_error").fail("a small relative error, |e| <= 0.01");
  if (auto t = n.find("tilt_deg")) {
    const auto v = t->as_doubles(2, "[a, b]: two small tilt angles in degrees (|angle| <= 1)");
    if (std::abs(v[0]) > 1 || std::abs(v[1]) > 1)
      t->fail("[a, b]: two small tilt angles in degrees (|angle| <= 1)");
    g.tilt_a_rad = deg2rad(v[0]);
    g.tilt_b_rad = deg2rad(v[1]);
  }
  if (auto p = n.find("pivot_offset_mm")) {
    if (drivers::is_prismatic(a)) p->fail("no pivot offset on a prismatic axis (revolute only)");
    const auto v = p->as_doubles(3, "[x, y, z] in mm");
    g.pivot_offset_mm = Vec3(v[0], v[1], v[2]);
  }
  return g;
}

drivers::StagePose parse_axis_values(const YamlNode& n, const std::vector<AxisKind>& axes) {
  drivers::StagePose q;
  for_each_axis(n, axes, [&](AxisKind a, const YamlNode& v) {
    q[a] = v.as_double("a position (mm or degrees)") * file_to_code(a);
  });
  return q;
}

constexpr DriverKind kStageDrivers[] = {DriverKind::kModbus, DriverKind::kSim};
constexpr DriverKind kLedDrivers[] = {DriverKind::kModbus, DriverKind::kSim};
constexpr DriverKind kCcdDrivers[] = {DriverKind::kSim, DriverKind::kUsb};

// `allowed` in the alphabetical order of the names (the error lists them so).
DriverKind parse_driver(const YamlNode& device, std::span<const DriverKind> allowed) {
  const YamlNode d = device.at("driver");
  const std::string v = d.as_string();
  for (DriverKind k : allowed)
    if (v == to_string(k)) return k;
  std::string list;
  for (DriverKind k : allowed)
    list += (list.empty() ? "" : " or ") + std::string("'") + to_string(k) + "'";
  d.fail(list);
}

StageDescription parse_stage(const YamlNode& n) {
  n.expect_map();
  StageDescription s;
  s.kind = parse_driver(n, kStageDrivers);
  s.node = n;
  if (s.kind == DriverKind::kSim)
    n.expect_keys({"driver", "axes", "soft_limits", "travel", "dynamics", "kinematic_errors",
                   "power_on", "home"});
  const YamlNode axes = n.at("axes");
  for (const auto& item : axes.items()) {
    const auto a = drivers::axis_from_string(item.as_string());
    if (!a) item.fail("an axis name: x, y, z, yaw, pitch or roll");
    if (!s.axes.empty() && drivers::index_of(*a) <= drivers::index_of(s.axes.back()))
      item.fail("axes in kinematic order x, y, z, yaw, pitch, roll, each once");
    s.axes.push_back(*a);
  }
  if (s.axes.empty()) axes.fail("a list of 1 to 6 axes");
  const YamlNode limits = n.at("soft_limits");
  for_each_axis(limits, s.axes, [&](AxisKind a, const YamlNode& v) {
    s.soft_limits.range[a] = parse_range(v, file_to_code(a));
  });
  for (AxisKind a : s.axes)
    if (!s.soft_limits.range[a])
      limits.fail(std::string("a soft limit for every axis (missing: ") + drivers::to_string(a) +
                  (drivers::is_prismatic(a) ? "" : "_deg") + ")");
  if (auto h = n.find("home")) {
    s.home = parse_axis_values(*h, s.axes);
    if (auto bad = s.soft_limits.first_violation(s.home, s.axes))
      h->fail(std::string("a home position inside the soft limits (") + drivers::to_string(*bad) +
              " is outside)");
  }
  if (s.kind != DriverKind::kSim) return s;

  drivers::sim::SimStageSpec spec;
  spec.axes = s.axes;
  spec.soft_limits = s.soft_limits;
  for (AxisKind a : s.axes) spec.dynamics[a] = default_dynamics(a);
  if (auto t = n.find("travel"))
    for_each_axis(*t, s.axes, [&](AxisKind a, const YamlNode& v) {
      spec.travel[a] = parse_range(v, file_to_code(a));
    });
  if (auto d = n.find("dynamics"))
    for_each_axis(*d, s.axes, [&](AxisKind a, const YamlNode& v) {
      spec.dynamics[a] = parse_dynamics(v, a, file_to_code(a));
    });
  if (auto e = n.find("kinematic_errors"))
    for_each_axis(*e, s.axes, [&](AxisKind a, const YamlNode& v) {
      spec.true_kinematics.axis[a] = parse_axis_error(v, a);
    });
  if (auto p = n.find("power_on")) spec.power_on = parse_axis_values(*p, s.axes);
  spec.home = s.home;
  s.sim = spec;
  return s;
}

drivers::sim::LedFault parse_led_fault(const YamlNode& n) {
  n.expect_keys({"kind", "factor", "off_probability"});
  drivers::sim::LedFault f;
  const YamlNode k = n.at("kind");
  const std::string kind = k.as_string();
  if (kind == "dead") {
    f.kind = drivers::sim::LedFaultKind::kDead;
  } else if (kind == "weak") {
    f.kind = drivers::sim::LedFaultKind::kWeak;
  } else if (kind == "flickering") {
    f.kind = drivers::sim::LedFaultKind::kFlickering;
  } else {
    k.fail("'dead', 'weak' or 'flickering'");
  }
  f.weak_factor = n.get_double("factor", f.weak_factor, "an emitted fraction in [0, 1]");
  if (!(f.weak_factor >= 0 && f.weak_factor <= 1))
    n.at("factor").fail("an emitted fraction in [0, 1]");
  f.flicker_off_probability =
      n.get_double("off_probability", f.flicker_off_probability, "a probability in [0, 1]");
  if (!(f.flicker_off_probability >= 0 && f.flicker_off_probability <= 1))
    n.at("off_probability").fail("a probability in [0, 1]");
  return f;
}

LedsDescription parse_leds(const YamlNode& n, const std::string& base_dir) {
  n.expect_map();
  LedsDescription d;
  d.kind = parse_driver(n, kLedDrivers);
  d.node = n;
  if (d.kind == DriverKind::kSim) n.expect_keys({"driver", "positions", "faults"});
  const YamlNode pos = n.at("positions");
  if (pos.is_scalar()) {
    const std::string file = resolve(base_dir, pos.as_string("a CSV path or a list of LEDs"));
    if (!std::filesystem::exists(file)) pos.fail("an existing CSV file led,X,Y,Z (" + file + ")");
    const CsvTable t = read_led_csv(file);
    std::set<std::string> seen;
    for (std::size_t r = 0; r < t.rows(); ++r) {
      LedDescription l;
      l.name = t.text(r, "led");
      if (l.name.empty() || !seen.insert(l.name).second)
        t.fail(r, "led", "a unique, non-empty LED name");
      l.position_world_mm = Vec3(t.number(r, "X"), t.number(r, "Y"), t.number(r, "Z"));
      if (t.has_column("brightness")) {
        l.brightness = t.number(r, "brightness");
        if (l.brightness < 0) t.fail(r, "brightness", "a relative brightness >= 0");
      }
      if (t.has_column("u_mm")) {
        const double u = t.number(r, "u_mm");
        if (!(u >= 0)) t.fail(r, "u_mm", "a standard uncertainty >= 0 (mm)");
        l.survey_uncertainty_mm = u;
      }
      d.leds.push_back(l);
    }
  } else {
    std::set<std::string> seen;
    for (const auto& item : pos.items()) {
      item.expect_keys({"name", "xyz", "brightness"});
      LedDescription l;
      l.name = item.get_string("name");
      if (l.name.empty() || !seen.insert(l.name).second)
        item.at("name").fail("a unique, non-empty LED name");
      const auto v = item.at("xyz").as_doubles(3, "[X, Y, Z] in mm (world frame)");
      l.position_world_mm = Vec3(v[0], v[1], v[2]);
      l.brightness = item.get_double("brightness", 1.0, "a relative brightness");
      if (l.brightness < 0) item.at("brightness").fail("a relative brightness >= 0");
      d.leds.push_back(l);
    }
  }
  if (d.leds.size() < 3) pos.fail("at least 3 LEDs");
  if (auto faults = n.find("faults")) {
    for (const auto& [name, f] : faults->entries()) {
      bool found = false;
      for (auto& l : d.leds) {
        if (l.name != name) continue;
        l.fault = parse_led_fault(f);
        found = true;
      }
      if (!found) f.fail("the name of an LED in positions (no LED '" + name + "')");
    }
  }
  return d;
}

drivers::sim::SimOptics parse_optics(const YamlNode& n) {
  n.expect_keys({"driver", "optics", "lens", "electronics"});
  drivers::sim::SimOptics o;
  if (auto op = n.find("optics")) {
    op->expect_keys({"led_intensity_e_per_s", "led_diameter_mm", "ambient_e_per_px_per_s",
                     "master_clock_hz", "timestamp_skew_ms"});
    o.led_intensity_e_per_s =
        positive(*op, "led_intensity_e_per_s", o.led_intensity_e_per_s, 1, "electrons per s");
    o.led_diameter_mm = positive(*op, "led_diameter_mm", o.led_diameter_mm, 1, "a diameter in mm");
    o.ambient_e_per_px_per_s = non_negative(*op, "ambient_e_per_px_per_s", o.ambient_e_per_px_per_s,
                                            1, "electrons per px per s");
    o.master_clock_hz = op->get_double("master_clock_hz", o.master_clock_hz, "a clock in Hz");
    if (!(o.master_clock_hz >= 0.8e6 && o.master_clock_hz <= 4e6))
      op->at("master_clock_hz").fail("a TCD1304 master clock from 0.8e6 to 4e6 Hz");
    if (auto sk = op->find("timestamp_skew_ms")) {
      const double ms = sk->as_double("a time in ms from -1000 to 1000");
      if (!(ms >= -1000 && ms <= 1000)) sk->fail("a time in ms from -1000 to 1000");
      o.timestamp_skew = drivers::Nanoseconds(static_cast<std::int64_t>(std::llround(ms * 1e6)));
    }
  }
  if (auto l = n.find("lens")) {
    l->expect_keys({"focus_distance_mm", "aperture_mm", "psf_sigma_px"});
    o.lens.focus_distance_mm =
        positive(*l, "focus_distance_mm", o.lens.focus_distance_mm, 1, "a distance in mm");
    o.lens.aperture_mm = non_negative(*l, "aperture_mm", o.lens.aperture_mm, 1, "a width in mm");
    o.lens.psf_sigma_px = positive(*l, "psf_sigma_px", o.lens.psf_sigma_px, 1, "a width in px");
  }
  if (auto e = n.find("electronics")) {
    e->expect_keys({"adc_bits", "dark_level_adu", "gain_e_per_adu", "full_well_e", "read_noise_e",
                    "dark_current_e_per_s", "prnu_rms", "dsnu_rms", "fixed_pattern_seed",
                    "nonlinearity"});
    auto& el = o.electronics;
    el.adc_bits = static_cast<int>(e->get_int("adc_bits", el.adc_bits));
    if (el.adc_bits < 8 || el.adc_bits > 16)
      e->at("adc_bits").fail("an ADC width from 8 to 16 bits");
    el.dark_level_adu = e->get_double("dark_level_adu", el.dark_level_adu, "a count");
    el.gain_e_per_adu = positive(*e, "gain_e_per_adu", el.gain_e_per_adu, 1, "electrons per count");
    el.full_well_e = positive(*e, "full_well_e", el.full_well_e, 1, "electrons");
    el.read_noise_e = non_negative(*e, "read_noise_e", el.read_noise_e, 1, "electrons rms");
    el.dark_current_e_per_s =
        non_negative(*e, "dark_current_e_per_s", el.dark_current_e_per_s, 1, "electrons per s");
    el.prnu_rms = non_negative(*e, "prnu_rms", el.prnu_rms, 1, "a relative rms");
    el.dsnu_rms = non_negative(*e, "dsnu_rms", el.dsnu_rms, 1, "a relative rms");
    el.fixed_pattern_seed = static_cast<std::uint64_t>(
        e->get_int("fixed_pattern_seed", static_cast<long long>(el.fixed_pattern_seed)));
    el.nonlinearity = non_negative(*e, "nonlinearity", el.nonlinearity, 1, "a fraction");
  }
  solver::RenderConditions rc;
  rc.optics = o.lens;
  if (auto v = solver::validate_render_inputs(solver::CcdGeometry::tcd1304(), rc, o.electronics);
      !v)
    n.fail("consistent optics and electronics: " + v.error().message);
  return o;
}

CcdDescription parse_ccd_device(const YamlNode& n) {
  n.expect_map();
  CcdDescription d;
  d.kind = parse_driver(n, kCcdDrivers);
  d.node = n;
  if (d.kind == DriverKind::kSim) d.sim_optics = parse_optics(n);
  return d;
}

solver::Sensor parse_sensor_ref(const YamlNode& n, const std::string& base_dir, std::string* path) {
  if (n.is_map()) return parse_sensor(n);
  const std::string file = resolve(base_dir, n.as_string("a sensor file path or a sensor mapping"));
  if (!std::filesystem::exists(file)) n.fail("an existing sensor file (" + file + ")");
  if (path) *path = file;
  return load_sensor_file(file);
}

WorldDescription parse_world(const YamlNode& n, const std::string& base_dir) {
  n.expect_keys({"seed", "sensor_as_built", "mount", "base", "leds"});
  WorldDescription w;
  const long long seed = n.get_int("seed", 1);
  if (seed < 0) n.at("seed").fail("a seed >= 0");
  w.seed = static_cast<std::uint64_t>(seed);
  w.sensor_as_built = parse_sensor_ref(n.at("sensor_as_built"), base_dir, nullptr);
  w.T_flange_body = parse_placement(n.at("mount"));
  w.T_world_base = parse_placement(n.at("base"));
  if (auto l = n.find("leds")) {
    w.leds_file = resolve(base_dir, l->as_string("a CSV path led,X,Y,Z (the true positions)"));
    if (!std::filesystem::exists(w.leds_file))
      l->fail("an existing CSV file led,X,Y,Z (" + w.leds_file + ")");
    const CsvTable t = read_led_csv(w.leds_file);
    std::set<std::string> seen;
    for (std::size_t r = 0; r < t.rows(); ++r) {
      const std::string name = t.text(r, "led");
      if (name.empty() || !seen.insert(name).second)
        t.fail(r, "led", "a unique, non-empty LED name");
      w.leds_world_mm.emplace_back(name,
                                   Vec3(t.number(r, "X"), t.number(r, "Y"), t.number(r, "Z")));
    }
  }
  return w;
}

double parse_standard(const YamlNode& n, double to_code, const char* unit) {
  const double v = n.as_double(std::string("a standard uncertainty >= 0 (") + unit + ")");
  if (!(v >= 0) || !std::isfinite(v))
    n.fail(std::string("a standard uncertainty >= 0 (") + unit + ")");
  return v * to_code;
}

UncertaintyDescription parse_uncertainty(const YamlNode& n, const std::vector<AxisKind>& axes) {
  n.expect_keys({"stage", "led_survey_mm", "extra"});
  UncertaintyDescription u;
  if (auto s = n.find("stage")) {
    for (const auto& [key, value] : s->entries()) {
      if (key == "angular_deg") {
        u.stage_angular_rad = parse_standard(value, deg2rad(1.0), "degrees");
        continue;
      }
      const auto a = axis_from_file_key(key);
      if (!a) value.fail(std::string(kExpectedAxisKey) + " or angular_deg (got key '" + key + "')");
      if (!has_axis(axes, *a))
        value.fail(std::string("an axis listed in stage.axes (this stage has no ") +
                   drivers::to_string(*a) + " axis)");
      u.stage_axis[*a] = parse_standard(value, file_to_code(*a), "mm or degrees");
    }
  }
  if (auto l = n.find("led_survey_mm")) u.led_survey_mm = parse_standard(*l, 1.0, "mm");
  if (auto e = n.find("extra")) {
    for (const auto& item : e->items()) {
      item.expect_keys({"source", "position_mm", "attitude_deg"});
      UncertaintyDescription::Extra x;
      x.source = item.get_string("source");
      if (x.source.empty()) item.at("source").fail("a non-empty source name");
      if (auto p = item.find("position_mm")) x.position_mm = parse_standard(*p, 1.0, "mm");
      if (auto a = item.find("attitude_deg"))
        x.attitude_rad = parse_standard(*a, deg2rad(1.0), "degrees");
      u.extra.push_back(std::move(x));
    }
  }
  return u;
}

}  // namespace

solver::Rigid parse_placement(const YamlNode& n) {
  n.expect_keys({"xyz", "rpy_deg"});
  const auto xyz = n.at("xyz").as_doubles(3, "[x, y, z] in mm");
  std::vector<double> rpy = {0, 0, 0};
  if (auto r = n.find("rpy_deg")) rpy = r->as_doubles(3, "[roll, pitch, yaw] in degrees");
  return solver::rigid_from_xyz_rpy(Vec3(xyz[0], xyz[1], xyz[2]),
                                    {deg2rad(rpy[2]), deg2rad(rpy[1]), deg2rad(rpy[0])});
}

RigParseResult parse_rig_all(const YamlNode& root, const std::string& base_dir) {
  RigParseResult res;
  RigDescription& r = res.rig;
  // Each section is checked on its own, so one pass reports every broken one;
  // a check that needs another section runs only when that one parsed.
  const auto guard = [&](auto&& f) {
    try {
      f();
      return true;
    } catch (const ConfigError& e) {
      res.errors.push_back(e);
      return false;
    }
  };
  if (!guard([&] { expect_file_kind(root, FileKind::kRig); })) return res;
  guard([&] {
    root.expect_keys({"rig", "stage", "leds", "ccd", "sensor", "calibration", "qualification",
                      "mount", "base", "world", "uncertainty"});
  });
  if (!root.is_map()) return res;
  r.file = root.file();
  guard([&] { r.name = root.get_string("rig"); });
  const bool stage_ok = guard([&] { r.stage = parse_stage(root.at("stage")); });
  const bool leds_ok = guard([&] { r.leds = parse_leds(root.at("leds"), base_dir); });
  const bool ccd_ok = guard([&] { r.ccd = parse_ccd_device(root.at("ccd")); });
  const bool sensor_ok =
      guard([&] { r.sensor = parse_sensor_ref(root.at("sensor"), base_dir, &r.sensor_file); });
  guard([&] {
    if (auto c = root.find("calibration")) {
      r.calibration_file = resolve(base_dir, c->as_string("a calibration file path"));
      if (!std::filesystem::is_regular_file(r.calibration_file))
        c->fail("an existing calibration file (" + r.calibration_file + ")");
      r.calibration = load_calibration_file(r.calibration_file);
      if (sensor_ok && r.calibration->sensor.size() != r.sensor.size())
        c->fail("a calibration of as many units as the sensor (" + std::to_string(r.sensor.size()) +
                "; the file has " + std::to_string(r.calibration->sensor.size()) + ")");
    }
  });
  guard([&] {
    if (auto q = root.find("qualification")) {
      r.qualification_file = resolve(base_dir, q->as_string("a qualification file path"));
      if (!std::filesystem::is_regular_file(r.qualification_file))
        q->fail("an existing qualification file (" + r.qualification_file + ")");
      r.qualification = load_qualification_file(r.qualification_file);
      if (leds_ok)
        if (const auto why = qualification_mismatch(*r.qualification, r.name, led_names(r.leds));
            !why.empty())
          q->fail("a qualification of this rig and its LED bank (" + r.qualification_file +
                  ": " + why + ")");
    }
  });
  guard([&] {
    if (auto m = root.find("mount")) r.mount = parse_placement(*m);
  });
  guard([&] {
    if (auto b = root.find("base")) r.base = parse_placement(*b);
  });
  guard([&] {
    if (auto w = root.find("world")) {
      r.world = parse_world(*w, base_dir);
      if (sensor_ok && r.world->sensor_as_built.size() != r.sensor.size())
        w->at("sensor_as_built")
            .fail("as many units as the nominal sensor (" + std::to_string(r.sensor.size()) + ")");
      if (leds_ok && !r.world->leds_file.empty())
        for (const auto& l : r.leds.leds) {
          bool found = false;
          for (const auto& [name, p] : r.world->leds_world_mm) found = found || name == l.name;
          if (!found)
            w->at("leds").fail("a true position for every LED of the rig (" + l.name +
                               " is not in " + r.world->leds_file + ")");
        }
    }
  });
  if (stage_ok)
    guard([&] {
      if (auto u = root.find("uncertainty")) r.uncertainty = parse_uncertainty(*u, r.stage.axes);
    });
  if (stage_ok && leds_ok && ccd_ok)
    guard([&] {
      if (r.any_sim() && !r.world && !root.has("world"))
        root.fail("a 'world' section (seed, sensor_as_built, mount, base): a device is simulated");
    });
  return res;
}

std::vector<std::string> led_names(const LedsDescription& leds) {
  std::vector<std::string> names;
  for (const auto& l : leds.leds) names.push_back(l.name);
  return names;
}

RigDescription parse_rig(const YamlNode& root, const std::string& base_dir) {
  auto res = parse_rig_all(root, base_dir);
  if (!res.errors.empty()) throw res.errors.front();
  return std::move(res.rig);
}

const char* to_string(DriverKind k) {
  switch (k) {
    case DriverKind::kSim:
      return "sim";
    case DriverKind::kModbus:
      return "modbus";
    case DriverKind::kUsb:
      return "usb";
  }
  return "?";
}

RigDescription load_rig_file(const std::string& path) {
  const YamlNode root = YamlNode::load_file(path);
  return parse_rig(root, std::filesystem::path(path).parent_path().string());
}

drivers::sim::SimWorldConfig sim_world_config(const RigDescription& rig) {
  if (!rig.world)
    throw ConfigError({rig.file, 0, 0}, "world", "", "a 'world' section for the simulated devices");
  drivers::sim::SimWorldConfig c;
  if (rig.stage.sim) {
    c.stage = *rig.stage.sim;
  } else {
    // A real stage driver in front of a simulated world (the Modbus simulator):
    // the axes and limits of the rig, default dynamics, an ideal stage.
    c.stage.axes = rig.stage.axes;
    c.stage.soft_limits = rig.stage.soft_limits;
    for (AxisKind a : rig.stage.axes) c.stage.dynamics[a] = default_dynamics(a);
  }
  for (const auto& l : rig.leds.leds) {
    solver::Vec3 p = l.position_world_mm;  // the survey is the truth unless world.leds says
    for (const auto& [name, truth] : rig.world->leds_world_mm)
      if (name == l.name) p = truth;
    c.leds.push_back({l.name, p, l.brightness, l.fault});
  }
  c.sensor_as_built = rig.world->sensor_as_built;
  c.T_flange_body = rig.world->T_flange_body;
  c.T_world_base = rig.world->T_world_base;
  if (rig.ccd.sim_optics) c.optics = *rig.ccd.sim_optics;
  c.seed = rig.world->seed;
  return c;
}

}  // namespace ypsrig::rig
