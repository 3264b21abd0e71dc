// The `track` step's file form (procedures/README.md, "Track steps"): its
// path, flash rate, settle time and filter settings; the loader
// (loader.cpp) adds its name and limits.
#include <cmath>

#include "loader_parts.hpp"
#include "ypsrig/solver/geometry.hpp"

namespace ypsrig::rig::procedure::detail {

namespace {

// A number in [lo, hi] at `key` (or `fallback` when absent).
double in_range(const YamlNode& n, const std::string& key, double fallback, double lo, double hi,
                const std::string& expected) {
  const auto v = n.find(key);
  if (!v) return fallback;
  const double x = v->as_double(expected);
  if (!(x >= lo && x <= hi)) v->fail(expected);
  return x;
}

// Bounds of a track path: a test rig's path, not an endurance run.
constexpr double kMaxTrackSeconds = 600;
constexpr double kMaxFlashRateHz = 10'000;

TrackPath parse_track_path(const YamlNode& n) {
  n.expect_keys({"line", "arc", "lissajous", "ramp_s"});
  TrackPath t;
  t.where = n.location();
  const int kinds = int(n.has("line")) + int(n.has("arc")) + int(n.has("lissajous"));
  if (kinds != 1) n.fail("exactly one of 'line', 'arc', 'lissajous'");
  t.ramp_s = in_range(n, "ramp_s", t.ramp_s, 0.01, 60, "a ramp time in s from 0.01 to 60");
  auto pose_of = [](const YamlNode& m) {
    if (!m.is_map()) m.fail("a mapping of axis values, e.g. {x: 0, y: 0, z: 90, yaw_deg: 0}");
    return parse_pose_row(m, {}).target;
  };
  if (auto l = n.find("line")) {
    l->expect_keys({"from", "to", "speed_mm_s"});
    t.kind = TrackPath::Kind::kLine;
    t.from = pose_of(l->at("from"));
    t.to = pose_of(l->at("to"));
    t.speed_mm_s =
        in_range(*l, "speed_mm_s", t.speed_mm_s, 0.1, 10'000, "a speed in mm/s from 0.1 to 10000");
    const double d = std::hypot(t.to[AxisKind::kX] - t.from[AxisKind::kX],
                                t.to[AxisKind::kY] - t.from[AxisKind::kY],
                                t.to[AxisKind::kZ] - t.from[AxisKind::kZ]);
    if (d < 1) l->at("to").fail("an end at least 1 mm (x, y, z) from 'from'");
    if (d / t.speed_mm_s > kMaxTrackSeconds) l->fail("a line of at most 600 s at its speed");
  } else if (auto a = n.find("arc")) {
    a->expect_keys({"center", "radius_mm", "z", "start_angle_deg", "turns", "speed_mm_s", "yaw_deg",
                    "yaw_rate_deg_s"});
    t.kind = TrackPath::Kind::kArc;
    const auto c = a->at("center").as_doubles(2, "a centre [x, y] in mm");
    t.center_x = c[0];
    t.center_y = c[1];
    t.radius_mm =
        in_range(*a, "radius_mm", t.radius_mm, 1, 10'000, "a radius in mm from 1 to 10000");
    t.z = a->get_double("z", 0.0, "a height in mm");
    t.start_angle_rad =
        solver::deg2rad(a->get_double("start_angle_deg", 0.0, "an angle in degrees"));
    t.turns = in_range(*a, "turns", t.turns, 0.01, 100, "a number of turns from 0.01 to 100");
    t.speed_mm_s =
        in_range(*a, "speed_mm_s", t.speed_mm_s, 0.1, 10'000, "a speed in mm/s from 0.1 to 10000");
    t.yaw_start_rad = solver::deg2rad(a->get_double("yaw_deg", 0.0, "an angle in degrees"));
    t.yaw_rate_rad_s = solver::deg2rad(
        in_range(*a, "yaw_rate_deg_s", 0.0, -3600, 3600, "a yaw rate in deg/s from -3600 to 3600"));
    if (2 * solver::kPi * t.radius_mm * t.turns / t.speed_mm_s > kMaxTrackSeconds)
      a->fail("an arc of at most 600 s at its speed");
  } else {
    const auto j = n.at("lissajous");
    j.expect_keys({"center", "amplitude", "frequency_hz", "duration_s"});
    t.kind = TrackPath::Kind::kLissajous;
    t.center = pose_of(j.at("center"));
    t.amplitude = pose_of(j.at("amplitude"));
    const auto f = j.at("frequency_hz");
    if (!f.is_map()) f.fail("a mapping of axis keys to frequencies in Hz");
    for (const auto& [key, v] : f.entries()) {
      const auto ax = axis_from_file_key(key);
      if (!ax) throw ConfigError(v.location(), v.path(), key, axis_expected(key));
      const double hz = v.as_double("a frequency in Hz from 0 to 100");
      if (!(hz >= 0 && hz <= 100)) v.fail("a frequency in Hz from 0 to 100");
      t.frequency_hz[*ax] = hz;
    }
    t.duration_s = in_range(j, "duration_s", t.duration_s, 0.1, kMaxTrackSeconds,
                            "a duration in s from 0.1 to 600");
  }
  return t;
}

}  // namespace

TrackStep parse_track_body(const YamlNode& b) {
  TrackStep t;
  t.path = parse_track_path(b.at("path"));
  t.flash_rate_hz = in_range(b, "flash_rate_hz", t.flash_rate_hz, 1, kMaxFlashRateHz,
                             "a flash rate in Hz from 1 to 10000");
  t.settle_s =
      in_range(b, "settle_s", t.settle_s, 0, kMaxTrackSeconds, "a settle time in s from 0 to 600");
  if (auto f = b.find("filter")) {
    f->expect_keys({"motion", "q_accel_mm2_s3", "q_jerk_mm2_s5", "q_angular_rad2_s3",
                    "gate_probability", "refine_leds"});
    if (auto m = f->find("motion")) {
      const std::string v = m->as_string();
      if (v != "ca" && v != "cv")
        m->fail("'ca' (constant acceleration) or 'cv' (constant velocity)");
      t.filter.constant_velocity = v == "cv";
    }
    auto density = [&](const char* key, std::optional<double>& into) {
      if (f->has(key))
        into = in_range(*f, key, 0, 1e-12, 1e12, "a noise density from 1e-12 to 1e12");
    };
    density("q_accel_mm2_s3", t.filter.q_accel_mm2_s3);
    density("q_jerk_mm2_s5", t.filter.q_jerk_mm2_s5);
    density("q_angular_rad2_s3", t.filter.q_angular_rad2_s3);
    if (f->has("gate_probability"))
      t.filter.gate_probability =
          in_range(*f, "gate_probability", 0, 0.5, 1 - 1e-12, "a probability in [0.5, 1)");
    if (auto r = f->find("refine_leds")) t.filter.refine_leds = r->as_bool();
  }
  return t;
}

}  // namespace ypsrig::rig::procedure::detail
