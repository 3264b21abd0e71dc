// A small simulated rig for the driver unit tests: the paper's sensor (as
// built with small errors), a 4-axis stage, a 3 x 3 LED grid 2 m up.
// Header-only; every test that includes it builds its own world.
#pragma once

#include "ypsrig/drivers/sim/sim_world.hpp"

namespace ypsrig::drivers::sim::testing {

// The LED at (0, 0, 2000) in the test world.
inline constexpr std::size_t kCentreLed = 4;

inline SimWorldConfig test_world_config(std::uint64_t seed = 7) {
  SimWorldConfig c;
  c.seed = seed;
  c.stage.axes = {AxisKind::kX, AxisKind::kY, AxisKind::kZ, AxisKind::kYaw};
  for (AxisKind a : {AxisKind::kX, AxisKind::kY})
    c.stage.soft_limits.range[a] = AxisRange{-200, 200};
  c.stage.soft_limits.range[AxisKind::kZ] = AxisRange{0, 150};
  c.stage.soft_limits.range[AxisKind::kYaw] = AxisRange{-solver::kPi, solver::kPi};
  for (AxisKind a : {AxisKind::kX, AxisKind::kY}) c.stage.travel[a] = AxisRange{-220, 220};
  AxisDynamics& yaw = c.stage.dynamics[AxisKind::kYaw];
  yaw.max_velocity = 1.0;
  yaw.max_acceleration = 5.0;
  yaw.quick_stop_deceleration = 40;
  yaw.homing_velocity = 0.5;
  yaw.encoder_resolution = 1e-5;
  yaw.in_position_window = 5e-5;
  yaw.ringing_amplitude = 2e-4;
  yaw.ringing_reference = 1.0;
  yaw.repeatability_sigma = 2e-5;
  c.stage.power_on[AxisKind::kX] = 12.3;
  c.stage.power_on[AxisKind::kZ] = 40;
  c.stage.true_kinematics.axis[AxisKind::kX].scale_error = 1e-4;
  c.stage.true_kinematics.axis[AxisKind::kZ].tilt_a_rad = 2e-4;
  c.stage.true_kinematics.axis[AxisKind::kYaw].pivot_offset_mm = solver::Vec3(0.05, -0.03, 0);

  std::vector<solver::PhysicalUnit> units = solver::nominal_y_units(solver::YLayout{});
  units[0].f_mm += 0.05;
  units[1].y0_mm = 0.02;
  units[2].alpha_rad = 1e-3;
  c.sensor_as_built =
      solver::sensor_from_physical("as-built", solver::CcdGeometry::tcd1304(), units);
  c.T_flange_body =
      solver::rigid_from_xyz_rpy(solver::Vec3(0.4, -0.2, 85.0), {0.002, 0.001, -0.001});
  c.T_world_base = solver::rigid_from_xyz_rpy(solver::Vec3(1.0, 2.0, 0.0), {0.001, 0, 0});
  int k = 0;
  for (int i = -1; i <= 1; ++i)
    for (int j = -1; j <= 1; ++j)
      c.leds.push_back(
          SimLed{"L" + std::to_string(++k), solver::Vec3(400.0 * i, 400.0 * j, 2000.0), 1.0, {}});
  return c;
}

}  // namespace ypsrig::drivers::sim::testing
