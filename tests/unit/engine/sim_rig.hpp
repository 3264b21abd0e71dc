// The in-process simulated rig of the engine tests: one SimWorld on a
// virtual clock with its stage, LEDs and CCD board, and the rig model that
// knows the world's truth (sensor as built, LEDs, mount, base). Header-only;
// every test builds its own.
#pragma once

#include "ypsrig/drivers/sim/sim_devices.hpp"
#include "ypsrig/rig/engine/measurement_path.hpp"

namespace ypsrig::rig::engine::testing {

struct SimRig {
  explicit SimRig(const drivers::sim::SimWorldConfig& cfg) : world(cfg, clock) {}
  drivers::SimClock clock;
  drivers::sim::SimWorld world;
  drivers::sim::SimStage stage{world};
  drivers::sim::SimLedBank leds{world};
  drivers::sim::SimCcdArray ccd{world};
};

inline RigModel true_model(const drivers::sim::SimWorldConfig& cfg) {
  RigModel m;
  m.sensor = cfg.sensor_as_built;
  for (const auto& l : cfg.leds) m.leds_world_mm.push_back(l.position_world_mm);
  m.T_flange_body = cfg.T_flange_body;
  m.T_world_base = cfg.T_world_base;
  return m;
}

}  // namespace ypsrig::rig::engine::testing
