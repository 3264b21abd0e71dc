// The sim devices pass the shared contract suites (tests/contract/).
#include <memory>

#include "../../contract/led_bank_contract.hpp"
#include "../../contract/linear_ccd_array_contract.hpp"
#include "../../contract/stage_contract.hpp"
#include "sim_test_world.hpp"
#include "ypsrig/drivers/sim/sim_devices.hpp"
#include "ypsrig/rig/config/rig_file.hpp"
#include "ypsrig/rig/rig_factory.hpp"

namespace ypsrig::drivers::sim {
namespace {

using namespace std::chrono_literals;

// Common part: an instant simulated clock and a world on it.
struct SimRig {
  SimClock clock{0.0};
  std::unique_ptr<SimWorld> world = std::make_unique<SimWorld>(testing::test_world_config(), clock);
};

struct SimStageHarness {
  SimRig rig;
  SimStage dev{*rig.world};
  Stage& stage() { return dev; }
  Clock& clock() { return rig.clock; }
  Nanoseconds move_timeout() const { return 60s; }
  // Encoder quantisation plus the in-position window the drive settles into.
  double position_tolerance(AxisKind a) const {
    const AxisDynamics& d = rig.world->config().stage.dynamics[a];
    return d.in_position_window + d.encoder_resolution;
  }
  StagePose reachable_target() const {
    StagePose q;
    q[AxisKind::kX] = 120;
    q[AxisKind::kY] = -80;
    q[AxisKind::kZ] = 100;
    q[AxisKind::kYaw] = 1.2;
    return q;
  }
  bool inject_alarm(AxisKind a, std::uint32_t code) {
    rig.world->inject_alarm(a, code);
    return true;
  }
  bool inject_stall(AxisKind a) {
    rig.world->inject_stall(a);
    return true;
  }
  bool inject_timeout(bool on) {
    rig.world->set_stage_timeout(on);
    return true;
  }
  void clear_faults() { rig.world->clear_faults(); }
};

struct SimLedHarness {
  SimRig rig;
  SimLedBank dev{*rig.world};
  LedBank& leds() { return dev; }
  bool inject_timeout(bool on) {
    rig.world->set_led_timeout(on);
    return true;
  }
};

struct SimCcdHarness {
  SimRig rig;
  SimCcdArray dev{*rig.world};
  LinearCcdArray& ccd() { return dev; }
  Clock& clock() { return rig.clock; }
  Nanoseconds capture_timeout() const { return 1s; }
  bool illuminate(bool on) {
    rig.world->all_leds_off();
    if (on) rig.world->set_led(4, true);  // the centre LED, above the sensor
    return true;
  }
  bool inject_dropped_frame() {
    rig.world->drop_frames(1);
    return true;
  }
  bool inject_timeout(bool on) {
    rig.world->set_ccd_timeout(on);
    return true;
  }
};

// The devices of fixtures/rigs/sim.yaml, as the rig factory builds them.
struct SimRigFileStageHarness {
  rig::RigDevices d = rig::build_rig(
      rig::load_rig_file(std::string(YPSRIG_SOURCE_DIR) + "/fixtures/rigs/sim.yaml"));
  Stage& stage() { return *d.stage; }
  Clock& clock() { return *d.clock; }
  Nanoseconds move_timeout() const { return 60s; }
  double position_tolerance(AxisKind a) const {
    const AxisDynamics& dyn = d.world->config().stage.dynamics[a];
    return dyn.in_position_window + dyn.encoder_resolution;
  }
  StagePose reachable_target() const { return {-210, 140, 160, -2.5, 0, 0}; }
  bool inject_alarm(AxisKind a, std::uint32_t code) {
    d.world->inject_alarm(a, code);
    return true;
  }
  bool inject_stall(AxisKind a) {
    d.world->inject_stall(a);
    return true;
  }
  bool inject_timeout(bool on) {
    d.world->set_stage_timeout(on);
    return true;
  }
  void clear_faults() { d.world->clear_faults(); }
};

}  // namespace
}  // namespace ypsrig::drivers::sim

namespace ypsrig::drivers::contract {
using SimStages = ::testing::Types<sim::SimStageHarness, sim::SimRigFileStageHarness>;
INSTANTIATE_TYPED_TEST_SUITE_P(Sim, StageContract, SimStages);
INSTANTIATE_TYPED_TEST_SUITE_P(Sim, LedBankContract, ::testing::Types<sim::SimLedHarness>);
INSTANTIATE_TYPED_TEST_SUITE_P(Sim, LinearCcdArrayContract, ::testing::Types<sim::SimCcdHarness>);
}  // namespace ypsrig::drivers::contract
