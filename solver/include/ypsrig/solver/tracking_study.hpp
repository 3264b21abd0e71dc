// Synthetic moving scenarios for the SCAAT tracker (tracking.hpp) and their
// evaluation against the truth, for the tests, the bench and reports.
//
// A trajectory gives the true T_world_body at any time; a scenario flashes
// the LEDs one at a time at a fixed rate while the sensor moves, projects
// each through the sensor model (Sensor::reading_mm, SENSOR_MODEL.md) at the
// pose of that flash's mid-exposure, and adds Gaussian image noise. The
// evaluation runs the tracker, a one-shot solve_pose_direct over every
// window of the last `window` flashes (what a static solver would report),
// and the static Cramér–Rao bound of the LEDs of the last window.
//
// mm, rad, s. Pure functions; every random draw comes from the seed.
#pragma once

#include <cstdint>
#include <vector>

#include "ypsrig/solver/tracking.hpp"

namespace ypsrig::solver {

enum class TrajectoryKind {
  kLine,       // start + direction * speed * t
  kArc,        // a circle of radius_mm left of the heading (about start + radius Z x direction)
  kLissajous,  // start + (ax sin(2 pi fx t), ay sin(2 pi fy t + phase), 0)
};

struct TrajectoryOptions {
  TrajectoryKind kind = TrajectoryKind::kLine;
  Rigid start;                     // T_world_body at t = 0
  Vec3 direction = Vec3::UnitX();  // line: unit direction; arc: initial heading (horizontal)
  double speed_mm_s = 190.0;       // line and arc
  double radius_mm = 150.0;        // arc: turns left (counter-clockwise seen from +Z)
  double amplitude_x_mm = 100.0, amplitude_y_mm = 100.0;  // Lissajous
  double frequency_x_hz = 0.5, frequency_y_hz = 0.75, phase_rad = 0.0;
  // A yaw about world Z at this rate (rad/s), on top of the path; 0 = constant attitude.
  double yaw_rate_rad_s = 0.0;
};

// True pose at t_s (>= 0): the path's position, the start attitude yawed by
// yaw_rate * t about world Z.
Rigid trajectory_pose(const TrajectoryOptions& trajectory, double t_s);

struct MotionScenarioOptions {
  TrajectoryOptions trajectory;
  double duration_s = 2.0;
  double flash_rate_hz = 200.0;  // one LED per flash (per exposure)
  double sigma_y_mm = 0.0004;    // image noise added to every reading
  // LEDs are flashed round-robin in their order, skipping those seen by fewer
  // units than this at the true pose (the rig's planner knows the field of view).
  int min_units_seen = 3;
  std::uint64_t seed = 18;
};

struct MotionScenario {
  std::vector<Flash> flashes;  // in time order, readings noisy
  std::vector<Rigid> truth;    // T_world_body at each flash's time
};

MotionScenario simulate_motion(const Sensor& sensor, const std::vector<Vec3>& leds_world_mm,
                               const MotionScenarioOptions& options);

struct TrackingEvaluation {
  int flashes_evaluated = 0;                     // with an estimate, after `skip_s`
  double filter_position_rms_mm = std::nan("");  // |t_hat - t_true| RMS
  double filter_position_max_mm = std::nan("");
  double filter_attitude_rms_rad = std::nan("");
  // Mean of |t_hat - t_true|^2 / trace(position covariance) (about 1 when the
  // covariance is consistent).
  double filter_position_nees = std::nan("");
  double one_shot_position_rms_mm = std::nan("");  // static solve over each window
  double one_shot_attitude_rms_rad = std::nan("");
  int one_shot_windows = 0;
  // sqrt(trace) of the static CRB's position block for the LEDs of the last
  // window at the last true pose (a static solve's position RMS bound).
  double crb_position_rms_mm = std::nan("");
  TrackerSummary summary;
};

// Runs a fresh tracker over the scenario; errors are taken from skip_s on
// (after the filter settled). window: the one-shot's flashes (the tracker's
// init_flashes is the natural choice). Precondition: the tracker options are
// valid (else the evaluation is empty).
TrackingEvaluation evaluate_tracking(const Sensor& sensor, const std::vector<Vec3>& leds_world_mm,
                                     const MotionScenario& scenario,
                                     const TrackerOptions& tracker_options, double skip_s,
                                     int window);

// A 5 x 5 grid of ceiling LEDs at 500 mm spacing, ~2.1 m up, with a survey's
// few-mm irregularities (as fixtures/rigs/sim-ceiling-leds.csv).
std::vector<Vec3> ceiling_led_grid();

}  // namespace ypsrig::solver
