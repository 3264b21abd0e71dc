// The one place that turns a RigDescription into device objects: it picks,
// per device, the implementation the rig file names (sim now; modbus and usb
// as their drivers land — they extend build_rig here).
//
// Ownership: RigDevices owns everything it built; devices refer to the clock
// and the world, which it destroys last. A rig whose devices are ALL sim gets
// `state` (drivers/rig_state.hpp): its token is the world's snapshot plus the
// simulated clock's reading; restoring it advances the clock to that reading
// when the clock is behind (a fresh process), then restores the world, so a
// resumed run continues bit for bit. Rigs with any real driver get none. Devices come back
// UNCONFIGURED (no I/O has happened). Errors: ConfigError (at the driver key) for a driver this
// build cannot construct.
#pragma once

#include <memory>

#include "ypsrig/drivers/clock.hpp"
#include "ypsrig/drivers/led_bank.hpp"
#include "ypsrig/drivers/linear_ccd_array.hpp"
#include "ypsrig/drivers/rig_state.hpp"
#include "ypsrig/drivers/sim/sim_world.hpp"
#include "ypsrig/drivers/stage.hpp"
#include "ypsrig/rig/config/rig_file.hpp"
#include "ypsrig/solver/motion_time.hpp"

namespace ypsrig::rig {

struct RigFactoryOptions {
  // Real seconds per simulated second for a rig with simulated devices
  // (0 = instant, the default for tests and batch runs; 1 = real time).
  double sim_clock_scale = 0.0;
};

struct RigDevices {
  // Declaration order = construction order; destroyed in reverse.
  std::unique_ptr<drivers::Clock> clock;  // SimClock when any device is sim, else SteadyClock
  std::unique_ptr<drivers::sim::SimWorld> world;  // when any device is sim
  std::unique_ptr<drivers::Stage> stage;
  std::unique_ptr<drivers::LedBank> leds;
  std::unique_ptr<drivers::LinearCcdArray> ccd;
  std::unique_ptr<drivers::RigStateSnapshots> state;  // all-sim rigs only, else null
};

RigDevices build_rig(const RigDescription& rig, const RigFactoryOptions& options = {});

// The stage's motion for ordering poses (engine::RigModel::motion), one entry
// per procedure axis (x, y, z, yaw, pitch, roll): a sim stage's dynamics,
// exactly as the simulator moves; a Modbus stage's commanded motion
// (modbus_stage_motion).
solver::StageMotion stage_motion(const RigDescription& rig);
// One line set's time beyond its integration: the sim world's readout; 0 when
// the rig has no simulated CCD.
drivers::Nanoseconds line_set_readout(const RigDescription& rig, const RigDevices& devices);

}  // namespace ypsrig::rig
