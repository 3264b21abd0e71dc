// The test sensor the solver's tests share: the paper's prototype as built —
// tilts, a focal error, a principal-point offset and distortion on one unit
// each, so no test passes by the nominal model's symmetry.
#pragma once

#include <cmath>

#include "ypsrig/solver/sensor.hpp"

namespace ypsrig::solver::testing {

inline Sensor as_built_sensor() {
  auto units = nominal_y_units(YLayout{});
  units[0].alpha_rad = deg2rad(0.3);
  units[1].beta_rad = deg2rad(-0.3);
  units[2].f_mm *= 1.01;
  units[2].y0_mm = 0.2;
  units[1].k3_per_mm2 = 10e-3 / std::pow(14.592, 3);
  return sensor_from_physical("as-built", CcdGeometry::tcd1304(), units);
}

}  // namespace ypsrig::solver::testing
