// SimWorld's private parts, shared by its files (sim_world.cpp: construction,
// LEDs, truth; sim_motion.cpp: the stage; sim_render.cpp: the CCD lines and the
// render pool; sim_faults.cpp: fault injection; sim_snapshot.cpp: save and
// restore). Not installed: nothing outside drivers/sim includes it.
#pragma once

#include <array>
#include <condition_variable>
#include <deque>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "ypsrig/drivers/sim/sim_world.hpp"

namespace ypsrig::drivers::sim {
namespace detail {

using solver::Rigid;
using solver::Vec3;

inline double seconds(Nanoseconds t) {
  return static_cast<double>(t.count()) * 1e-9;
}

// splitmix64: turns (seed, stream, counter) into well-spread generator seeds,
// so each purpose has its own reproducible stream.
inline std::uint64_t mix(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}
inline std::uint64_t stream_seed(std::uint64_t seed, std::uint64_t stream, std::uint64_t counter) {
  return mix(mix(seed ^ mix(stream)) ^ counter);
}
enum Stream : std::uint64_t { kStageStream = 1, kFlickerStream = 2 };
// Unit u's CCD noise of a line set comes from stream kCcdUnitStream + u (its
// own, so that the units render in any order, on any thread).
constexpr std::uint64_t kCcdUnitStream = 0x100;

// A small persistent pool for the per-unit work of the line sets: urgent
// tasks (a set's lines) run before the others (the noise of a set to come).
// The caller of help_until() takes urgent tasks too while it waits. The
// tasks share state only under mutex() (they are notified through
// changed(), which is notified after every task).
class RenderPool {
 public:
  explicit RenderPool(std::size_t workers);
  ~RenderPool();  // queued tasks are dropped, running ones finish
  RenderPool(const RenderPool&) = delete;
  RenderPool& operator=(const RenderPool&) = delete;

  std::size_t workers() const { return threads_.size(); }
  void submit(std::function<void()> task, bool urgent);
  // Runs urgent tasks on the caller until done() holds (checked under
  // mutex()), waiting for the workers when there are none left.
  void help_until(const std::function<bool()>& done);
  std::mutex& mutex() { return m_; }
  std::condition_variable& changed() { return changed_; }

 private:
  void work();
  // Runs the task at `queue`'s front without the lock, then notifies changed().
  void run_front(std::unique_lock<std::mutex>& lock, std::deque<std::function<void()>>& queue);

  std::mutex m_;
  std::condition_variable wake_, changed_;
  std::deque<std::function<void()>> urgent_, later_;
  bool stop_ = false;
  std::vector<std::thread> threads_;  // last: started after the state above exists
};

inline std::string hex(std::uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%X", v);
  return buf;
}

// Constant-acceleration pieces of a motion profile.
struct Piece {
  double t0, p0, v0, a, dur;  // s, unit, unit/s, unit/s^2, s
};

// Mutable state of one axis. Times are seconds of the world's clock.
struct AxisState {
  AxisKind axis = AxisKind::kX;
  AxisDynamics dyn;
  std::vector<Piece> pieces;  // the running profile; empty = at rest at rest_pos
  double rest_pos = 0;        // where the profile ends (or the axis rests)
  double end_time = 0;        // profile end
  double ring_amp = 0;        // signed ringing amplitude from end_time
  double settled_time = 0;    // in position from here on
  double repeat_offset = 0;   // true carriage - motor position
  bool homed = false;
  bool homing = false;
  // A stall freezes the axis at stall_pos from stall_time; the drive notices at stall_alarm_time.
  bool stall_armed = false;
  std::optional<double> stall_time;
  double stall_pos = 0;
  // An alarm due at a known time (stall detection, over-travel on arrival).
  std::optional<std::pair<double, std::uint32_t>> pending_alarm;
  std::uint32_t alarm = 0;          // latched
  bool alarm_cause_active = false;  // the latched alarm's cause is still there

  // Profile position and velocity at t (before ringing).
  std::pair<double, double> profile(double t) const {
    for (const Piece& pc : pieces) {
      if (t < pc.t0 + pc.dur) {
        const double dt = std::max(0.0, t - pc.t0);
        return {pc.p0 + pc.v0 * dt + 0.5 * pc.a * dt * dt, pc.v0 + pc.a * dt};
      }
    }
    return {rest_pos, 0.0};
  }
  double ringing(double t) const {
    if (ring_amp == 0 || t < end_time) return 0;
    const double dt = t - end_time;
    return ring_amp * std::exp(-dt / seconds(dyn.ringing_decay)) *
           std::sin(2 * solver::kPi * dyn.ringing_frequency_hz * dt);
  }
  // Motor (encoder-side) position.
  double motor(double t) const {
    if (stall_time && t >= *stall_time) return stall_pos;
    return profile(t).first + ringing(t);
  }
  double encoder(double t) const {
    const double res = dyn.encoder_resolution;
    return res > 0 ? std::round(motor(t) / res) * res : motor(t);
  }
  bool profile_running(double t) const { return !pieces.empty() && t < end_time; }
  bool moving(double t) const {
    if (alarm != 0) return false;
    if (stall_time) return true;  // the drive keeps trying until it notices
    return profile_running(t);
  }
  bool in_position(double t) const {
    return alarm == 0 && !stall_time && t >= settled_time && !profile_running(t);
  }

  // Replaces the profile with a trapezoid from rest at p0 (time t) to target.
  void plan_trapezoid(double t, double p0, double target, double vmax, double amax);
  // Decelerates from the state at t to standstill.
  void plan_stop(double t, double decel);
  // Freezes the axis where it is now (alarm: the drive de-energises).
  void halt(double t);
  void set_ringing(double amp);
};

// The body's true pose at t: motor positions plus the carriage errors.
inline Rigid true_world_body(const SimWorldConfig& c, const std::vector<AxisState>& axes,
                             double t) {
  StagePose q;
  for (const auto& s : axes) q[s.axis] = s.motor(t) + s.repeat_offset;
  return c.T_world_base * c.stage.true_kinematics.T_base_flange(q) * c.T_flange_body;
}

}  // namespace detail

using namespace detail;

struct SimWorld::Impl {
  std::vector<AxisState> axes;  // in kinematic order, the stage's axes only
  bool enabled = false;
  std::uint64_t moves = 0;    // counter for the repeatability stream
  std::uint64_t renders = 0;  // counter for the noise streams
  std::vector<bool> led_on;
  std::vector<LedFault> led_fault;
  double ambient = 0;
  std::vector<StrayLight> stray;
  std::vector<MirrorReflection> mirrors;
  std::optional<solver::Reflection> lens_ghost;
  int drops_pending = 0;
  // Each unit's chip: its electronics (fixed_pattern_seed offset by the unit
  // index) and fixed pattern, computed once (constant after construction).
  std::vector<solver::Tcd1304Electronics> unit_electronics;
  std::vector<solver::FixedPattern> fixed_patterns;
  // render_lines' buffers of expected electrons, one per unit (reused).
  std::vector<std::vector<double>> expected;
  std::unique_ptr<RenderPool> pool;  // started at the first render
  // The render between start_render and collect_render: the scene taken
  // under the mutex, so that its jobs read nothing else that changes.
  struct Render {
    std::vector<solver::LineEmitter> emitters;
    solver::RenderConditions rc;
    std::vector<StrayLight> stray;
    std::uint64_t n = 0;  // noise stream counter
    RenderedLines out;
    std::vector<char> saturated;  // per unit
  };
  Render render;
  bool render_busy = false;  // started, not collected
  std::condition_variable render_free;
  std::size_t render_unfinished = 0;  // the render's unit tasks left (pool mutex)
  // Each unit's line noise (solver::line_noise_normals) of a set to come,
  // drawn by an idle worker: two slots, by the parity of the set's noise
  // counter (one for the set rendering, one for the next). Pool mutex.
  struct Normals {
    enum class State { kEmpty, kQueued, kDrawing, kReady };
    std::uint64_t n = 0;  // the set's noise counter
    State state = State::kEmpty;
    std::vector<double> z;
  };
  std::vector<std::array<Normals, 2>> normals;  // [unit][n & 1]
  bool stage_timeout = false, led_timeout = false, ccd_timeout = false;

  AxisState* find(AxisKind a) {
    for (auto& s : axes)
      if (s.axis == a) return &s;
    return nullptr;
  }
  // Advances the event-driven parts (stall detection, alarms due) to t.
  void update(double t) {
    for (auto& s : axes) {
      if (s.pending_alarm && t >= s.pending_alarm->first) {
        const double ta = s.pending_alarm->first;
        const std::uint32_t code = s.pending_alarm->second;
        s.pending_alarm.reset();
        s.halt(ta);
        s.alarm = code;
        s.alarm_cause_active = code == kAlarmStall ? s.stall_armed : false;
      }
      if (s.homing && s.in_position(t)) {
        s.homing = false;
        s.homed = true;
      }
    }
  }
};

}  // namespace ypsrig::drivers::sim
