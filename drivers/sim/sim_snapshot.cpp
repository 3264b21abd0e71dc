// SimWorld's snapshot: save_state / restore_state.
#include "sim_world_impl.hpp"

#include <bit>
#include <limits>
#include <span>

namespace ypsrig::drivers::sim {

// ------------------------------------------------------ state snapshot ----

namespace {

constexpr std::uint32_t kStateMagic = 0x57535059;  // "YPSW", little-endian

// Little-endian writer/reader of the snapshot; doubles by their bit pattern
// (exact round trip, NaN included).
struct StateWriter {
  std::vector<std::uint8_t> out;
  void u64(std::uint64_t v) {
    for (int i = 0; i < 8; ++i) out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  void u32(std::uint32_t v) {
    for (int i = 0; i < 4; ++i) out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  void u8(std::uint8_t v) { out.push_back(v); }
  void b(bool v) { u8(v ? 1 : 0); }
  void i64(std::int64_t v) { u64(static_cast<std::uint64_t>(v)); }
  void f64(double v) { u64(std::bit_cast<std::uint64_t>(v)); }
  void vec3(const Vec3& v) {
    for (int i = 0; i < 3; ++i) f64(v[i]);
  }
};

struct StateReader {
  std::span<const std::uint8_t> in;
  std::size_t pos = 0;
  bool ok = true;
  bool take(std::size_t n) {
    if (!ok || in.size() - pos < n) ok = false;
    return ok;
  }
  std::uint64_t u64() {
    if (!take(8)) return 0;
    std::uint64_t v = 0;
    for (int i = 0; i < 8; ++i) v |= std::uint64_t(in[pos++]) << (8 * i);
    return v;
  }
  std::uint32_t u32() {
    if (!take(4)) return 0;
    std::uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v |= std::uint32_t(in[pos++]) << (8 * i);
    return v;
  }
  std::uint8_t u8() { return take(1) ? in[pos++] : 0; }
  bool b() {
    const std::uint8_t v = u8();
    if (v > 1) ok = false;
    return v == 1;
  }
  std::int64_t i64() { return static_cast<std::int64_t>(u64()); }
  double f64() { return std::bit_cast<double>(u64()); }
  Vec3 vec3() {
    Vec3 v;
    for (int i = 0; i < 3; ++i) v[i] = f64();
    return v;
  }
  // A count of elements of at least `min_bytes` each that must fit in the rest.
  std::size_t count(std::size_t min_bytes) {
    const std::uint32_t n = u32();
    if (ok && static_cast<std::size_t>(n) * min_bytes > in.size() - pos) ok = false;
    return ok ? n : 0;
  }
};

// What a snapshot must match: the parts of the config its layout depends on.
std::uint64_t config_fingerprint(const SimWorldConfig& c) {
  std::uint64_t h = mix(c.seed);
  for (AxisKind a : c.stage.axes) h = mix(h ^ static_cast<std::uint64_t>(index_of(a)));
  h = mix(h ^ c.leds.size());
  h = mix(h ^ c.sensor_as_built.size());
  // And a few of its numbers, so that another world of the same shape is
  // told apart too (LED survey, true mount and base).
  auto add = [&h](const Vec3& v) {
    for (int i = 0; i < 3; ++i) h = mix(h ^ std::bit_cast<std::uint64_t>(v[i]));
  };
  for (const auto& l : c.leds) add(l.position_world_mm);
  add(c.T_flange_body.t);
  add(c.T_world_base.t);
  return h;
}

}  // namespace

std::vector<std::uint8_t> SimWorld::save_state() {
  std::lock_guard lock(mu_);
  const Impl& m = *impl_;
  StateWriter w;
  w.u32(kStateMagic);
  w.u32(kStateVersion);
  w.u64(config_fingerprint(config_));
  w.i64(clock_.now().count());  // the reading every time below refers to
  w.b(m.enabled);
  w.u64(m.moves);
  w.u64(m.renders);
  w.u32(static_cast<std::uint32_t>(m.axes.size()));
  for (const AxisState& s : m.axes) {
    w.u8(static_cast<std::uint8_t>(index_of(s.axis)));
    w.u32(static_cast<std::uint32_t>(s.pieces.size()));
    for (const Piece& pc : s.pieces) {
      w.f64(pc.t0);
      w.f64(pc.p0);
      w.f64(pc.v0);
      w.f64(pc.a);
      w.f64(pc.dur);
    }
    w.f64(s.rest_pos);
    w.f64(s.end_time);
    w.f64(s.ring_amp);
    w.f64(s.settled_time);
    w.f64(s.repeat_offset);
    w.b(s.homed);
    w.b(s.homing);
    w.b(s.stall_armed);
    w.b(s.stall_time.has_value());
    w.f64(s.stall_time.value_or(0));
    w.f64(s.stall_pos);
    w.b(s.pending_alarm.has_value());
    w.f64(s.pending_alarm ? s.pending_alarm->first : 0);
    w.u32(s.pending_alarm ? s.pending_alarm->second : 0);
    w.u32(s.alarm);
    w.b(s.alarm_cause_active);
  }
  w.u32(static_cast<std::uint32_t>(m.led_on.size()));
  for (std::size_t i = 0; i < m.led_on.size(); ++i) {
    w.b(m.led_on[i]);
    w.u8(static_cast<std::uint8_t>(m.led_fault[i].kind));
    w.f64(m.led_fault[i].weak_factor);
    w.f64(m.led_fault[i].flicker_off_probability);
  }
  w.f64(m.ambient);
  w.u32(static_cast<std::uint32_t>(m.stray.size()));
  for (const StrayLight& s : m.stray) {
    w.u64(s.unit);
    w.f64(s.center_px);
    w.f64(s.sigma_px);
    w.f64(s.peak_e_per_px_per_s);
  }
  w.u32(static_cast<std::uint32_t>(m.mirrors.size()));
  for (const MirrorReflection& r : m.mirrors) {
    w.u64(r.led);
    w.vec3(r.plane_point_world_mm);
    w.vec3(r.plane_normal_world);
    w.f64(r.relative_intensity);
  }
  w.b(m.lens_ghost.has_value());
  const solver::Reflection ghost = m.lens_ghost.value_or(solver::Reflection{});
  w.f64(ghost.fraction);
  w.f64(ghost.shift_px);
  w.f64(ghost.extra_sigma_px);
  w.i64(m.drops_pending);
  w.b(m.stage_timeout);
  w.b(m.led_timeout);
  w.b(m.ccd_timeout);
  return std::move(w.out);
}

Result<void> SimWorld::restore_state(std::span<const std::uint8_t> state) {
  auto bad = [](const std::string& why) -> Result<void> {
    return fail(Error{ErrorCode::kInvalidArgument, "sim world state: " + why, false, "sim world",
                      "restore_state"});
  };
  StateReader r{state};
  if (r.u32() != kStateMagic || !r.ok) return bad("not a sim world snapshot");
  if (const std::uint32_t v = r.u32(); v != kStateVersion)
    return bad("snapshot version " + std::to_string(v) + ", this build reads version " +
               std::to_string(kStateVersion));
  if (r.u64() != config_fingerprint(config_))
    return bad("the snapshot is of another world (seed, axes, LEDs or units differ)");
  const std::int64_t saved_ns = r.i64();

  std::lock_guard lock(mu_);
  // Every time moves with the clock: the same distance from now as from the
  // reading at save (and unchanged, bit for bit, when the clock shows it).
  const std::int64_t now_ns = clock_.now().count();
  const double shift =
      now_ns == saved_ns ? 0.0 : seconds(Nanoseconds(now_ns)) - seconds(Nanoseconds(saved_ns));
  auto shifted = [&](double t) { return shift == 0.0 ? t : t + shift; };

  Impl m;  // the parsed state; copied into impl_ only when all of it parsed
  m.enabled = r.b();
  m.moves = r.u64();
  m.renders = r.u64();
  const std::size_t n_axes = r.count(1);
  if (r.ok && n_axes != config_.stage.axes.size()) return bad("axis count differs");
  for (std::size_t i = 0; i < n_axes && r.ok; ++i) {
    AxisState s;
    s.axis = config_.stage.axes[i];
    s.dyn = config_.stage.dynamics[s.axis];
    if (r.u8() != static_cast<std::uint8_t>(index_of(s.axis))) return bad("axis order differs");
    const std::size_t n_pieces = r.count(40);
    for (std::size_t k = 0; k < n_pieces && r.ok; ++k) {
      Piece pc{};
      pc.t0 = shifted(r.f64());
      pc.p0 = r.f64();
      pc.v0 = r.f64();
      pc.a = r.f64();
      pc.dur = r.f64();
      s.pieces.push_back(pc);
    }
    s.rest_pos = r.f64();
    s.end_time = shifted(r.f64());
    s.ring_amp = r.f64();
    s.settled_time = shifted(r.f64());
    s.repeat_offset = r.f64();
    s.homed = r.b();
    s.homing = r.b();
    s.stall_armed = r.b();
    const bool stalled = r.b();
    const double stall_time = shifted(r.f64());
    if (stalled) s.stall_time = stall_time;
    s.stall_pos = r.f64();
    const bool pending = r.b();
    const double due = shifted(r.f64());
    const std::uint32_t code = r.u32();
    if (pending) s.pending_alarm = {due, code};
    s.alarm = r.u32();
    s.alarm_cause_active = r.b();
    m.axes.push_back(std::move(s));
  }
  const std::size_t n_leds = r.count(18);
  if (r.ok && n_leds != config_.leds.size()) return bad("LED count differs");
  for (std::size_t i = 0; i < n_leds && r.ok; ++i) {
    m.led_on.push_back(r.b());
    LedFault f;
    const std::uint8_t kind = r.u8();
    if (kind > static_cast<std::uint8_t>(LedFaultKind::kFlickering)) return bad("LED fault kind");
    f.kind = static_cast<LedFaultKind>(kind);
    f.weak_factor = r.f64();
    f.flicker_off_probability = r.f64();
    m.led_fault.push_back(f);
  }
  m.ambient = r.f64();
  const std::size_t n_stray = r.count(32);
  for (std::size_t i = 0; i < n_stray && r.ok; ++i) {
    StrayLight s;
    s.unit = r.u64();
    s.center_px = r.f64();
    s.sigma_px = r.f64();
    s.peak_e_per_px_per_s = r.f64();
    m.stray.push_back(s);
  }
  const std::size_t n_mirrors = r.count(64);
  for (std::size_t i = 0; i < n_mirrors && r.ok; ++i) {
    MirrorReflection mr;
    mr.led = r.u64();
    mr.plane_point_world_mm = r.vec3();
    mr.plane_normal_world = r.vec3();
    mr.relative_intensity = r.f64();
    m.mirrors.push_back(mr);
  }
  const bool has_ghost = r.b();
  solver::Reflection ghost;
  ghost.fraction = r.f64();
  ghost.shift_px = r.f64();
  ghost.extra_sigma_px = r.f64();
  if (has_ghost) m.lens_ghost = ghost;
  const std::int64_t drops = r.i64();
  if (drops < 0 || drops > std::numeric_limits<int>::max()) r.ok = false;
  m.drops_pending = static_cast<int>(drops);
  m.stage_timeout = r.b();
  m.led_timeout = r.b();
  m.ccd_timeout = r.b();
  if (!r.ok) return bad("truncated or corrupt snapshot");
  if (r.pos != state.size()) return bad("trailing bytes after the snapshot");
  // Field by field: members of Impl that are not state (caches) stay.
  Impl& dst = *impl_;
  dst.axes = std::move(m.axes);
  dst.enabled = m.enabled;
  dst.moves = m.moves;
  dst.renders = m.renders;
  dst.led_on = std::move(m.led_on);
  dst.led_fault = std::move(m.led_fault);
  dst.ambient = m.ambient;
  dst.stray = std::move(m.stray);
  dst.mirrors = std::move(m.mirrors);
  dst.lens_ghost = m.lens_ghost;
  dst.drops_pending = m.drops_pending;
  dst.stage_timeout = m.stage_timeout;
  dst.led_timeout = m.led_timeout;
  dst.ccd_timeout = m.ccd_timeout;
  return {};
}

}  // namespace ypsrig::drivers::sim
