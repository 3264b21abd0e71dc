// The sim devices pass the shared contract suites (tests/contract/).
#include <memory>

#include "../../contract/led_bank_contract.hpp"
#include "../../contract/linear_ccd_array_contract.hpp"
#include "../../contract/stage_contract.hpp"
#include "sim_test_world.hpp"
#include "ypsrig/drivers/sim/sim_devices.hpp"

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
    q.x_mm = 120;
    q.y_mm = -80;
    q.z_mm = 100;
    q.yaw_rad = 1.2;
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

}  // namespace
}  // namespace ypsrig::drivers::sim

namespace ypsrig::drivers::contract {
INSTANTIATE_TYPED_TEST_SUITE_P(Sim, StageContract, ::testing::Types<sim::SimStageHarness>);
INSTANTIATE_TYPED_TEST_SUITE_P(Sim, LedBankContract, ::testing::Types<sim::SimLedHarness>);
INSTANTIATE_TYPED_TEST_SUITE_P(Sim, LinearCcdArrayContract, ::testing::Types<sim::SimCcdHarness>);
}  // namespace ypsrig::drivers::contract
