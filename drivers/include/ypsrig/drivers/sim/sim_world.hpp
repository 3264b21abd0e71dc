// SimWorld — the simulated rig's true state, which the simulated devices (and
// the Modbus simulator server and the emulated USB board) stand in front of.
//
// It holds what a real rig hides: the stage's true motion (trapezoidal
// profiles, settle ringing, encoder quantisation, a random repeatability error
// per move, small axis geometry errors), the LEDs (position, brightness, on/off,
// faults), the sensor AS BUILT (its true unit parameters), the true mount
// X = T_flange_body and base Y = T_world_base, ambient light, and the faults
// injected on request. From it, the lines each unit sees are rendered: every
// emitting LED is carried into the body frame through the TRUE geometry,
//   T_world_body = Y · K_true(q_true) · X,
// projected by the as-built unit and drawn with the TCD1304 response and noise.
//
// What the stage REPORTS (encoder counts, nominal kinematics) is therefore
// close to, but not exactly, where the sensor is — as on a real rig.
//
// Time: the world reads the Clock it was given; motion is a function of that
// time, evaluated when asked (nothing runs in the background). With a SimClock
// at scale 0 everything is instant and deterministic.
//
// Randomness: one seed; independent streams per purpose (stage repeatability,
// LED flicker, CCD noise), so the same seed and the same calls give
// bit-identical lines.
//
// Thread safety: every public member function is safe to call from several
// threads (one internal mutex; the Modbus server thread and the USB emulator
// thread may share one world). No call blocks on the clock while holding it.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "ypsrig/drivers/axis.hpp"
#include "ypsrig/drivers/clock.hpp"
#include "ypsrig/drivers/kinematics.hpp"
#include "ypsrig/drivers/linear_ccd_array.hpp"
#include "ypsrig/drivers/stage.hpp"
#include "ypsrig/solver/line_render.hpp"
#include "ypsrig/solver/sensor.hpp"

namespace ypsrig::drivers::sim {

// Alarm codes the simulated drives raise by themselves (injected alarms carry
// the caller's code).
inline constexpr std::uint32_t kAlarmStall = 0x10;       // excessive position deviation
inline constexpr std::uint32_t kAlarmOverTravel = 0x66;  // hardware travel limit reached

// Dynamics and errors of one simulated axis; values in the axis' unit
// (mm or rad) and seconds. The defaults suit a prismatic axis in mm; give a
// revolute axis values in rad (the rig loader has defaults for both).
struct AxisDynamics {
  double max_velocity = 50;                                 // per s
  double max_acceleration = 250;                            // per s^2
  double quick_stop_deceleration = 2000;                    // per s^2
  double homing_velocity = 20;                              // per s
  double encoder_resolution = 0.0005;                       // one count
  double in_position_window = 0.002;                        // |encoder - target| for in-position
  Nanoseconds settle_time = std::chrono::milliseconds(20);  // inside the window this long
  // Ringing after a profile ends: amplitude * exp(-t / decay) * sin(2 pi f t);
  // amplitude scales with the move length up to `ringing_amplitude` (full at
  // `ringing_reference` travel).
  double ringing_amplitude = 0.02;
  double ringing_reference = 50;
  double ringing_frequency_hz = 12;
  Nanoseconds ringing_decay = std::chrono::milliseconds(40);
  // 1-sigma of the true carriage position about the encoder reading, drawn
  // anew for every move of the axis (backlash, screw errors the encoder does
  // not see).
  double repeatability_sigma = 0.002;
  Nanoseconds stall_detect_time = std::chrono::milliseconds(300);  // stall -> kAlarmStall
};

struct SimStageSpec {
  std::vector<AxisKind> axes = {AxisKind::kX, AxisKind::kY, AxisKind::kZ, AxisKind::kYaw};
  SoftLimits soft_limits;  // what SimStage checks
  // Hardware travel; a move beyond it stops at the end with kAlarmOverTravel.
  AxisArray<std::optional<AxisRange>> travel;
  AxisArray<AxisDynamics> dynamics;
  StageKinematics true_kinematics;  // the stage as built (nominal = all zero)
  StagePose power_on;               // encoder position at power-on (unhomed)
  StagePose home;                   // where homing ends
};

enum class LedFaultKind { kNone, kDead, kWeak, kFlickering };
struct LedFault {
  LedFaultKind kind = LedFaultKind::kNone;
  double weak_factor = 0.2;              // kWeak: emitted fraction
  double flicker_off_probability = 0.5;  // kFlickering: chance a line set sees it dark
};

struct SimLed {
  std::string name;
  solver::Vec3 position_world_mm = solver::Vec3::Zero();  // TRUE position
  double brightness = 1.0;  // relative to the nominal LED of SimOptics
  LedFault fault;
};

// The optical and electrical response of the capture chain; the lines are
// drawn by solver/line_render.hpp with these parameters.
struct SimOptics {
  solver::Tcd1304Electronics electronics;  // fixed_pattern_seed is offset by the unit index
  solver::LensOptics lens;                 // the same lens on every unit
  // Photoelectrons per second of a brightness-1 LED's whole line image at 1 m
  // on axis (LineEmitter::intensity_e_per_s).
  double led_intensity_e_per_s = 5e7;
  double led_diameter_mm = 5.0;          // emitting disc of every LED
  double ambient_e_per_px_per_s = 2000;  // uniform ambient light on every effective pixel
  double master_clock_hz = 2.0e6;        // readout of one set takes 4 * raw_elements / fM
  // The board's line-set timestamps are late by this (a unit whose clock or
  // trigger is skewed; 0 = exact). Only the stamp is off, not the exposure.
  Nanoseconds timestamp_skew{0};
};

// Stray light on one unit: a broad Gaussian hump of extra light.
struct StrayLight {
  std::size_t unit = 0;
  double center_px = 1824;
  double sigma_px = 400;
  double peak_e_per_px_per_s = 1e5;
};

// A specular reflection in the scene: a ghost of LED `led` mirrored in a plane
// (world frame), as bright as `relative_intensity` of the LED. Every unit sees
// it, at the mirrored position (a geometrically consistent wrong LED).
struct MirrorReflection {
  std::size_t led = 0;
  solver::Vec3 plane_point_world_mm = solver::Vec3::Zero();
  solver::Vec3 plane_normal_world = solver::Vec3::UnitZ();
  double relative_intensity = 0.3;
};

struct SimWorldConfig {
  SimStageSpec stage;
  std::vector<SimLed> leds;
  solver::Sensor sensor_as_built = solver::paper_prototype_sensor();
  solver::Rigid T_flange_body;  // true mount X
  solver::Rigid T_world_base;   // true base Y
  SimOptics optics;
  std::uint64_t seed = 1;
  // Threads that render the units' lines of one set (the caller's included;
  // a persistent pool, started at the first render): 0 = one per core, at
  // most one per unit. Its workers also draw the next set's noise while
  // idle. The lines do not depend on it (each unit draws from its own
  // stream).
  std::size_t render_threads = 0;
};

// One rendered set: raw lines per unit (CcdGeometry::raw_elements each).
struct RenderedLines {
  std::vector<std::vector<std::uint16_t>> lines;
  bool saturated = false;
};

class SimWorld final {
 public:
  // Throws std::invalid_argument on an inconsistent config (a programming or
  // loader error: e.g. a stage without axes, LED faults out of range).
  SimWorld(SimWorldConfig config, Clock& clock);
  ~SimWorld();
  SimWorld(const SimWorld&) = delete;
  SimWorld& operator=(const SimWorld&) = delete;

  Clock& clock() const { return clock_; }
  const SimWorldConfig& config() const { return config_; }  // immutable after construction

  // ---- stage: the drive's view (no soft limits here; devices check those) ----
  // Encoder positions, flags and alarms now.
  StageStatus stage_status();
  // Drive enable (an enabled drive holds position and accepts moves).
  void stage_enable(bool on);
  bool stage_enabled();
  // Start homing / a move; kState when disabled or busy, kDevice when an alarm
  // is active (Error::where names the axis and code).
  Result<void> stage_home();
  Result<void> stage_move(const StagePose& target);
  // Start following `path` (stage.hpp, StageTrajectory) from now: each axis
  // at the constant acceleration between knots that joins their velocities
  // (so velocity is continuous; positions follow by integration), then at
  // rest at the end, in position after the settle time. kState when disabled,
  // busy, or an axis is more than its in-position window away from the first
  // knot; kDevice on an alarm; kInvalidArgument when a knot's velocity or a
  // segment's acceleration exceeds the axis' max_velocity / max_acceleration
  // (message: knot, axis, value, limit) or the path leaves the travel.
  // Every axis the stage has must be in `path` (absent axes are held at 0).
  Result<void> stage_follow(const StageTrajectory& path);
  void stage_stop();        // normal deceleration
  void stage_quick_stop();  // quick-stop deceleration
  // Clears latched alarms whose cause is gone; kDevice when one remains.
  Result<void> stage_reset_alarm();

  // ---- LEDs (outputs as commanded; faults act on emission only) ----
  std::size_t led_count() const { return config_.leds.size(); }
  void set_led(std::size_t index, bool on);  // precondition: index < led_count()
  void all_leds_off();
  std::vector<bool> led_states();

  // ---- CCD: render the line set integrated over `integration`, ending now ----
  // While the stage moves during the exposure each emitter is drawn at the
  // body pose of mid-exposure and smeared by its motion relative to the body
  // over the exposure (LineEmitter::v_body_mm_per_s, the mean velocity from
  // the start to the end pose); at rest the pose at the end is used as is.
  RenderedLines render_lines(Microseconds integration);
  // The same for an exposure that ended at `end` (the clock's time; not
  // after now): a board that renders after its exposure ended (a thread
  // woken late) still draws the scene of the exposure.
  RenderedLines render_lines(Microseconds integration, Nanoseconds end);
  // render_lines in two halves, for a board that reads out while its host
  // computes: start_render takes the scene of the exposure and starts the
  // units' lines on the render pool; collect_render waits for them (the
  // caller's thread takes its share) and returns them. The world may change
  // in between: the scene was taken. One render at a time: start_render
  // waits while another thread's render is uncollected, so a thread collects
  // its render before it starts another. collect_render without a render
  // started is a programming error (std::logic_error).
  void start_render(Microseconds integration, Nanoseconds end);
  RenderedLines collect_render();
  // Readout time of one line set (4 * raw_elements / master clock).
  Nanoseconds readout_time() const;

  // ---- truth (what a real rig cannot know) ----
  StagePose true_axis_positions();      // carriage positions, repeatability error included
  solver::Rigid true_T_world_flange();  // Y · K_true(q_true)
  solver::Rigid true_T_world_body();    // Y · K_true(q_true) · X
  // LED positions in the body frame now, through the true geometry.
  solver::Vec3 true_led_in_body(std::size_t index);

  // ---- fault injection (each one stays until cleared, unless noted) ----
  void inject_stall(AxisKind axis);                      // axis stops; kAlarmStall follows
  void inject_alarm(AxisKind axis, std::uint32_t code);  // latched until stage_reset_alarm()
  void set_stage_timeout(bool on);                       // the stage stops answering
  void set_led_fault(std::size_t index, LedFault fault);
  void set_led_timeout(bool on);            // the LED module stops answering
  void set_ambient(double e_per_px_per_s);  // ambient light level
  void add_stray_light(const StrayLight& s);
  void add_reflection(const MirrorReflection& r);
  // A ghost inside the unit optics (lens barrel, window), on every unit.
  void set_lens_reflection(std::optional<solver::Reflection> r);
  void drop_frames(int count);    // the next `count` line sets are lost (consumed by the board)
  void set_ccd_timeout(bool on);  // the board stops answering
  // Removes every injected cause (stall, timeouts, LED faults back to the
  // config, stray light, reflections, pending drops, ambient back to the
  // config). Latched alarms stay until reset.
  void clear_faults();

  // Fault state, for the device implementations.
  bool stage_timeout();
  bool led_timeout();
  bool ccd_timeout();
  bool consume_dropped_frame();  // true (once per pending drop) if this set is lost

  // ---- state snapshot (resume after a crash) ----
  // An opaque, versioned serialisation of everything mutable: the noise
  // stream counters, every axis' motion state (profile, ringing, settle,
  // repeatability error, homing, stall, pending and latched alarms), drive
  // enable, LED on/off and faults, ambient, stray light, reflections, pending
  // frame drops and timeouts. The config is not in it (it is immutable; a
  // fingerprint of it is, so a snapshot of another world is refused).
  // Times are stored with the clock reading they refer to: restore_state()
  // shifts them by (now - that reading), so a restored world continues from
  // the clock's now, whatever time it shows; on a clock that shows the same
  // time the state is restored bit for bit. Restoring then making the same
  // calls gives bit-identical lines. Reading the state does not change it.
  std::vector<std::uint8_t> save_state();
  // kInvalidArgument for a snapshot of another version, another world or a
  // truncated/corrupt one; the world is then unchanged.
  Result<void> restore_state(std::span<const std::uint8_t> state);
  static constexpr std::uint32_t kStateVersion = 1;

 private:
  struct Impl;

  SimWorldConfig config_;
  Clock& clock_;
  std::unique_ptr<Impl> impl_;  // everything mutable, behind the mutex
  mutable std::mutex mu_;
};

}  // namespace ypsrig::drivers::sim
