// SimWorld's snapshot: save_state / restore_state.
#include "sim_world_impl.hpp"

#include <bit>
#include <limits>
#include <span>
#include <string>

#include "ypsrig/foundation/little_endian.hpp"

namespace ypsrig::drivers::sim {

// ------------------------------------------------------ state snapshot ----

namespace {

constexpr std::uint32_t kStateMagic = 0x57535059;  // "YPSW", little-endian

// The snapshot's two archives. serialize() below is the format, once, for
// both directions: the writer reads each field it is given, the reader sets
// it. Little-endian; doubles by their bit pattern (exact round trip, NaN
// included); times through time(), which the reader shifts to the clock's now.
struct StateWriter {
  static constexpr bool kLoading = false;
  std::vector<std::uint8_t> out;

  void u64(std::uint64_t& v) { little_endian::append(out, v); }
  void u32(std::uint32_t& v) { little_endian::append(out, v); }
  void u8(std::uint8_t& v) { out.push_back(v); }
  void b(bool& v) { out.push_back(v ? 1 : 0); }
  void i64(std::int64_t& v) { little_endian::append(out, static_cast<std::uint64_t>(v)); }
  void f64(double& v) { little_endian::append(out, std::bit_cast<std::uint64_t>(v)); }
  void time(double& t) { f64(t); }
  void vec3(Vec3& v) {
    for (int i = 0; i < 3; ++i) f64(v[i]);
  }
  // Writes the element count `n`; returns it.
  std::size_t count(std::size_t n, std::size_t /*min_bytes*/) {
    auto v = static_cast<std::uint32_t>(n);
    u32(v);
    return n;
  }
  bool ok() const { return true; }
  void fail(const char*) {}  // the writer's own state always fits
  void corrupt() {}
};

struct StateReader {
  static constexpr bool kLoading = true;
  std::span<const std::uint8_t> in;
  double shift = 0;  // s added to every time (0: times unchanged, bit for bit)
  std::size_t pos = 0;
  bool good = true;
  std::string why;  // the first specific failure, if any

  bool take(std::size_t n) {
    if (!good || in.size() - pos < n) good = false;
    return good;
  }
  template <typename T>
  T next() {
    if (!take(sizeof(T))) return 0;
    const T v = little_endian::load<T>(in.data() + pos);
    pos += sizeof(T);
    return v;
  }
  void u64(std::uint64_t& v) { v = next<std::uint64_t>(); }
  void u32(std::uint32_t& v) { v = next<std::uint32_t>(); }
  void u8(std::uint8_t& v) { v = next<std::uint8_t>(); }
  void b(bool& v) {
    const std::uint8_t x = next<std::uint8_t>();
    if (x > 1) good = false;
    v = x == 1;
  }
  void i64(std::int64_t& v) { v = static_cast<std::int64_t>(next<std::uint64_t>()); }
  void f64(double& v) { v = std::bit_cast<double>(next<std::uint64_t>()); }
  void time(double& t) {
    f64(t);
    if (shift != 0.0) t += shift;
  }
  void vec3(Vec3& v) {
    for (int i = 0; i < 3; ++i) f64(v[i]);
  }
  // A count of elements of at least `min_bytes` each that must fit in the rest.
  std::size_t count(std::size_t /*n*/, std::size_t min_bytes) {
    const std::uint32_t n = next<std::uint32_t>();
    if (good && static_cast<std::size_t>(n) * min_bytes > in.size() - pos) good = false;
    return good ? n : 0;
  }
  bool ok() const { return good && why.empty(); }
  void fail(const char* reason) {
    if (why.empty()) why = reason;
  }
  void corrupt() { good = false; }
};

// The world's state after the header, in order. `m` is SimWorld::Impl (a
// reader meets an empty one).
template <class Archive, class WorldState>
void serialize(Archive& ar, WorldState& m, const SimWorldConfig& c) {
  constexpr bool kLoading = Archive::kLoading;
  ar.b(m.enabled);
  ar.u64(m.moves);
  ar.u64(m.renders);
  const std::size_t n_axes = ar.count(m.axes.size(), 1);
  if constexpr (kLoading) {
    if (ar.ok() && n_axes != c.stage.axes.size()) return ar.fail("axis count differs");
    m.axes.resize(n_axes);
  }
  for (std::size_t i = 0; i < n_axes && ar.ok(); ++i) {
    AxisState& s = m.axes[i];
    if constexpr (kLoading) {
      s.axis = c.stage.axes[i];
      s.dyn = c.stage.dynamics[s.axis];
    }
    const auto expected = static_cast<std::uint8_t>(index_of(s.axis));
    std::uint8_t index = expected;
    ar.u8(index);
    if (index != expected) return ar.fail("axis order differs");
    const std::size_t n_pieces = ar.count(s.pieces.size(), 40);
    if constexpr (kLoading) s.pieces.resize(n_pieces);
    for (Piece& pc : s.pieces) {
      ar.time(pc.t0);
      ar.f64(pc.p0);
      ar.f64(pc.v0);
      ar.f64(pc.a);
      ar.f64(pc.dur);
    }
    ar.f64(s.rest_pos);
    ar.time(s.end_time);
    ar.f64(s.ring_amp);
    ar.time(s.settled_time);
    ar.f64(s.repeat_offset);
    ar.b(s.homed);
    ar.b(s.homing);
    ar.b(s.stall_armed);
    bool stalled = s.stall_time.has_value();
    double stall_time = s.stall_time.value_or(0);
    ar.b(stalled);
    ar.time(stall_time);
    if constexpr (kLoading)
      if (stalled) s.stall_time = stall_time;
    ar.f64(s.stall_pos);
    bool pending = s.pending_alarm.has_value();
    double due = s.pending_alarm ? s.pending_alarm->first : 0;
    std::uint32_t code = s.pending_alarm ? s.pending_alarm->second : 0;
    ar.b(pending);
    ar.time(due);
    ar.u32(code);
    if constexpr (kLoading)
      if (pending) s.pending_alarm = {due, code};
    ar.u32(s.alarm);
    ar.b(s.alarm_cause_active);
  }
  const std::size_t n_leds = ar.count(m.led_on.size(), 18);
  if constexpr (kLoading) {
    if (ar.ok() && n_leds != c.leds.size()) return ar.fail("LED count differs");
    m.led_on.resize(n_leds);
    m.led_fault.resize(n_leds);
  }
  for (std::size_t i = 0; i < n_leds && ar.ok(); ++i) {
    bool on = m.led_on[i];
    ar.b(on);
    m.led_on[i] = on;
    LedFault& f = m.led_fault[i];
    auto kind = static_cast<std::uint8_t>(f.kind);
    ar.u8(kind);
    if (kind > static_cast<std::uint8_t>(LedFaultKind::kFlickering))
      return ar.fail("LED fault kind");
    f.kind = static_cast<LedFaultKind>(kind);
    ar.f64(f.weak_factor);
    ar.f64(f.flicker_off_probability);
  }
  ar.f64(m.ambient);
  const std::size_t n_stray = ar.count(m.stray.size(), 32);
  if constexpr (kLoading) m.stray.resize(n_stray);
  for (StrayLight& s : m.stray) {
    std::uint64_t unit = s.unit;
    ar.u64(unit);
    s.unit = static_cast<std::size_t>(unit);
    ar.f64(s.center_px);
    ar.f64(s.sigma_px);
    ar.f64(s.peak_e_per_px_per_s);
  }
  const std::size_t n_mirrors = ar.count(m.mirrors.size(), 64);
  if constexpr (kLoading) m.mirrors.resize(n_mirrors);
  for (MirrorReflection& r : m.mirrors) {
    std::uint64_t led = r.led;
    ar.u64(led);
    r.led = static_cast<std::size_t>(led);
    ar.vec3(r.plane_point_world_mm);
    ar.vec3(r.plane_normal_world);
    ar.f64(r.relative_intensity);
  }
  bool has_ghost = m.lens_ghost.has_value();
  solver::Reflection ghost = m.lens_ghost.value_or(solver::Reflection{});
  ar.b(has_ghost);
  ar.f64(ghost.fraction);
  ar.f64(ghost.shift_px);
  ar.f64(ghost.extra_sigma_px);
  if constexpr (kLoading)
    if (has_ghost) m.lens_ghost = ghost;
  std::int64_t drops = m.drops_pending;
  ar.i64(drops);
  if (drops < 0 || drops > std::numeric_limits<int>::max()) ar.corrupt();
  m.drops_pending = static_cast<int>(drops);
  ar.b(m.stage_timeout);
  ar.b(m.led_timeout);
  ar.b(m.ccd_timeout);
}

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
  StateWriter w;
  std::uint32_t magic = kStateMagic, version = kStateVersion;
  std::uint64_t fingerprint = config_fingerprint(config_);
  std::int64_t saved_ns = clock_.now().count();  // the reading every time refers to
  w.u32(magic);
  w.u32(version);
  w.u64(fingerprint);
  w.i64(saved_ns);
  serialize(w, *impl_, config_);
  return std::move(w.out);
}

Result<void> SimWorld::restore_state(std::span<const std::uint8_t> state) {
  auto bad = [](const std::string& why) -> Result<void> {
    return fail(Error{ErrorCode::kInvalidArgument, "sim world state: " + why, false, "sim world",
                      "restore_state"});
  };
  StateReader r;
  r.in = state;
  std::uint32_t magic = 0, version = 0;
  std::uint64_t fingerprint = 0;
  std::int64_t saved_ns = 0;
  r.u32(magic);
  if (magic != kStateMagic || !r.ok()) return bad("not a sim world snapshot");
  r.u32(version);
  if (version != kStateVersion)
    return bad("snapshot version " + std::to_string(version) + ", this build reads version " +
               std::to_string(kStateVersion));
  r.u64(fingerprint);
  if (fingerprint != config_fingerprint(config_))
    return bad("the snapshot is of another world (seed, axes, LEDs or units differ)");
  r.i64(saved_ns);

  std::lock_guard lock(mu_);
  // Every time moves with the clock: the same distance from now as from the
  // reading at save (and unchanged, bit for bit, when the clock shows it).
  const std::int64_t now_ns = clock_.now().count();
  r.shift =
      now_ns == saved_ns ? 0.0 : seconds(Nanoseconds(now_ns)) - seconds(Nanoseconds(saved_ns));

  Impl m;  // the parsed state; copied into impl_ only when all of it parsed
  serialize(r, m, config_);
  if (!r.why.empty()) return bad(r.why);
  if (!r.good) return bad("truncated or corrupt snapshot");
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
