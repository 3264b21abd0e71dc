// Motion time of a multi-axis stage: how long a point-to-point move takes
// from the command until the stage reports in position.
//
// Model (exact for the simulated stage, drivers/sim/sim_world.cpp, and the
// usual one of a positioning drive): every axis starts at the same instant,
// from rest, and runs its own trapezoidal velocity profile (accelerate at
// max_acceleration, cruise at max_velocity if the move is long enough, brake
// at max_acceleration; a triangle when it is not); after its profile an axis
// rings with amplitude ringing_amplitude · min(1, travel / ringing_reference)
// decaying as exp(-t / ringing_decay_s), is in position once that envelope
// is inside in_position_window, and must then stay there settle_s. The move
// is over when the slowest axis is in position.
//
// Units: an axis' own (mm or rad) and seconds. All functions are pure and
// thread-safe. Preconditions (programming errors): velocities and
// accelerations > 0, times and windows >= 0, equal-length position vectors
// as long as the StageMotion's axis list.
#pragma once

#include <span>
#include <vector>

namespace ypsrig::solver {

struct AxisMotion {
  double max_velocity = 1;        // unit/s, > 0
  double max_acceleration = 1;    // unit/s^2, > 0
  double settle_s = 0;            // dwell inside the window before "in position"
  double ringing_amplitude = 0;   // unit, at full scale; 0 = no ringing
  double ringing_reference = 0;   // travel of full ringing amplitude; 0 = always full
  double ringing_decay_s = 0;     // e-folding time of the ringing envelope
  double in_position_window = 0;  // unit; |error| inside this counts as in position
};

// Duration of the trapezoidal (or triangular) profile over |distance|:
// 2·sqrt(d/a) when d <= v²/a, else d/v + v/a. Zero distance takes 0.
double trapezoid_time_s(double distance, double max_velocity, double max_acceleration);

// One axis from the command to in position over |distance|: profile, ringing
// decay into the window, settle. Zero distance: settle_s only.
double axis_move_time_s(const AxisMotion& axis, double distance);

// The stage: its axes in the order of the position vectors.
struct StageMotion {
  std::vector<AxisMotion> axes;

  // Command to in position of a move from `from` to `to`: the slowest axis.
  double move_time_s(std::span<const double> from, std::span<const double> to) const;
  // Row-major (n+1)×(n+1) matrix of move times between `start` (node 0) and
  // `poses` (nodes 1..n); symmetric, zero diagonal.
  std::vector<double> travel_matrix(std::span<const double> start,
                                    const std::vector<std::vector<double>>& poses) const;
};

}  // namespace ypsrig::solver
