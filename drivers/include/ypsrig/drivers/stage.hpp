// Stage — a motion stage with 1 to 6 axes (prismatic X, Y, Z; revolute yaw,
// pitch, roll; axis.hpp for units and order).
//
// Lifecycle (device.hpp): configure() = connect (read only), activate() =
// enable the drives, deactivate() = stop and disable. In kConfigured only
// poll() works; in kActive all verbs do.
//
// Motion is asynchronous, as on the drives: home() and move_to() START an
// operation and return; poll() reports progress; wait_until_settled() is the
// polling loop every caller uses. A move must be completed (or stopped) before
// the next one starts.
//
// Soft limits are checked by move_to() before anything is sent: a target
// outside them is refused with kInvalidArgument and the stage does not move.
//
// Errors: kState (wrong lifecycle state, not homed, busy), kInvalidArgument
// (outside soft limits, an axis the stage does not have, non-finite value),
// kDevice (an alarm is active; Error::where names the axis and the code),
// kTimeout (retryable: no answer in time), kIo / kProtocol / kDisconnected
// (transport). Thread-compatible.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "ypsrig/drivers/axis.hpp"
#include "ypsrig/drivers/clock.hpp"
#include "ypsrig/drivers/device.hpp"

namespace ypsrig::drivers {

// A drive alarm. Codes are the drive's own (e.g. Oriental AZ alarm codes);
// the simulator uses kAlarmStall / kAlarmOverTravel of sim/sim_world.hpp.
struct StageAlarm {
  AxisKind axis = AxisKind::kX;
  std::uint32_t code = 0;  // never 0 for an active alarm
  std::string text;        // the drive's description, if it has one
};

struct AxisStatus {
  AxisKind axis = AxisKind::kX;
  double position = 0;  // actual (encoder) position, mm or rad
  bool homed = false;
  bool moving = false;           // the drive is executing a profile (or homing)
  bool in_position = false;      // profile done and settled inside the in-position window
  std::uint32_t alarm_code = 0;  // 0 = no alarm
};

enum class MotionState {
  kIdle,    // nothing running; every axis in position (or never moved)
  kHoming,  // home() running
  kMoving,  // a move is running or settling
  kAlarm,   // at least one axis in alarm; motion stopped
};
const char* to_string(MotionState s);

struct StageStatus {
  StagePose actual;              // actual axis positions (absent axes 0)
  std::vector<AxisStatus> axes;  // one per stage axis, in kinematic order
  MotionState motion = MotionState::kIdle;

  bool homed() const;                       // every axis homed
  bool settled() const;                     // motion == kIdle and every axis in position
  std::optional<StageAlarm> alarm() const;  // first axis in alarm
};

// A path in axis space for a stage's contouring mode (a continuous motion
// through many points, as PVT / linear-interpolation modes of motion
// controllers run it): knots at increasing times t_s (s, from 0 = when
// follow() is called) with each axis' position q (mm, rad) and velocity v
// (mm/s, rad/s). Between two knots an axis moves at the constant acceleration
// that takes its velocity from one knot's to the next's. The first knot is
// where the stage rests (velocities 0); the last knot's velocities are 0.
struct StageTrajectory {
  struct Knot {
    double t_s = 0;
    StagePose q;
    StagePose v;
  };
  std::vector<Knot> knots;
  double duration_s() const { return knots.empty() ? 0.0 : knots.back().t_s; }
};

class Stage : public Device {
 public:
  // The axes this stage has, in kinematic order. No I/O; any state.
  virtual const std::vector<AxisKind>& axes() const = 0;
  // The soft limits move_to() checks. No I/O; any state.
  virtual const SoftLimits& soft_limits() const = 0;

  // kConfigured or kActive: reads positions, flags and alarms.
  virtual Result<StageStatus> poll() = 0;
  // kActive: starts homing of every axis (refused while an alarm is active).
  virtual Result<void> home() = 0;
  // Where home() leaves the axes (their reference position), if the driver
  // knows it; nullopt if not (a caller that would skip a needless home then
  // homes). No I/O; any state.
  virtual std::optional<StagePose> home_position() const;
  // kActive, homed, not busy, no alarm: starts a move of the stage's axes to
  // `target`. Values for axes the stage does not have must be 0.
  virtual Result<void> move_to(const StagePose& target) = 0;
  // kActive, homed, at rest at the trajectory's first knot, no alarm: starts
  // following `path` (StageTrajectory); poll() reports kMoving until its end
  // has settled, stop() and quick_stop() end it as they end a move. Every
  // knot is checked against the soft limits (validate_target) and the
  // drive's velocity and acceleration limits before anything moves
  // (kInvalidArgument naming the knot, axis and value). A stage without a
  // contouring mode returns kState (the default).
  virtual Result<void> follow(const StageTrajectory& path);
  // kActive: decelerates every axis to standstill with the normal profile.
  virtual Result<void> stop() = 0;
  // kConfigured or kActive: stops at the drives' maximum deceleration (the
  // safety path: allowed even when not enabled, and with an alarm active).
  virtual Result<void> quick_stop() = 0;
  // kActive: clears alarms whose cause is gone; kDevice if one remains.
  virtual Result<void> reset_alarm() = 0;
};

// Polls every `period` of `clock` until the stage is settled. Returns the
// settled status, or: the poll error; kDevice when an alarm appears (the alarm
// in the message and Error::where); kTimeout (retryable) after `timeout`; the
// error `interrupted` returns (checked before every poll; e.g. a stop request:
// the wait ends at once, the stage still moving — the caller stops it).
Result<StageStatus> wait_until_settled(
    Stage& stage, Clock& clock, Nanoseconds timeout,
    Nanoseconds period = std::chrono::milliseconds(10),
    const std::function<std::optional<Error>()>& interrupted = {});

// The checks every move_to() makes before anything is sent, in this order,
// axis by axis in kinematic order over ALL six axes: a non-finite value (on
// any axis, present or not), a non-zero value on an axis the stage does not
// have; then the soft limits of the stage's `axes`. The first failure is
// kInvalidArgument with Error::where "axis <name>" or "soft limit <name>".
Result<void> validate_target(const std::string& device, const StagePose& target,
                             const std::vector<AxisKind>& axes, const SoftLimits& limits);

// The checks every follow() makes before anything moves: at least 2 knots,
// times finite, starting at 0 and strictly increasing; every knot's q passes
// validate_target (its Error::where prefixed "knot <i> "), every v is finite
// and 0 on axes the stage does not have, the first and last knots' v are 0.
// kInvalidArgument, the message naming the knot, the axis and the value.
Result<void> validate_trajectory(const std::string& device, const StageTrajectory& path,
                                 const std::vector<AxisKind>& axes, const SoftLimits& limits);

// The error move_to() returns for a target outside the soft limits.
Error soft_limit_error(const std::string& device, AxisKind axis, double value,
                       const AxisRange& range);

}  // namespace ypsrig::drivers
