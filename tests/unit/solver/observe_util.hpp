// Exact (noise-free) image readings of world LEDs at a pose, for the solver
// tests.
#pragma once

#include <vector>

#include "ypsrig/solver/pose.hpp"

namespace ypsrig::solver::testing {

inline std::vector<LedObservation> observe(const Sensor& s, const Rigid& T_world_body,
                                           const std::vector<Vec3>& leds) {
  std::vector<LedObservation> obs;
  const Rigid T_body_world = T_world_body.inverse();
  for (const Vec3& a : leds) {
    LedObservation o{a, {}};
    for (std::size_t i = 0; i < s.size(); ++i)
      o.y_mm.push_back(s.reading_mm(i, T_body_world.apply(a)));
    obs.push_back(std::move(o));
  }
  return obs;
}

}  // namespace ypsrig::solver::testing
