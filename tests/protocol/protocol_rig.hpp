// ProtocolRig — the simulated rig at protocol level, for the fault matrix and
// the nightly regression: ONE SimWorld on one real-time clock, shown to the
// real drivers through real protocols:
//   - ModbusSimServer on 127.0.0.1 (ephemeral port, map fixtures/stages/sim)
//     serves the world's stage (stride addressing) and its LEDs (coils); the
//     real ModbusStage and ModbusLedBank (libmodbus) connect to it;
//   - UsbBoardEmulator renders the world's lines (so the lines match the
//     stage's true position and the lit LED) and EmulatedUsbBus presents it to
//     the real UsbCcdArray (libusb, through umockdev: the process must run
//     under umockdev-wrapper).
// The world is fixtures/rigs/sim.yaml's (its sensor as built, true mount and
// base, stage geometry errors, optics) with fast stage dynamics so a pose
// takes a fraction of a second of real time.
//
// Served devices are wrapped by RecordingDevices, which counts the stop
// commands the server hands to the drive (the "stop command received" of
// the safe state).
//
// Lifetime: members in declaration order; the drivers go before the bus and
// the server (libusb handles must close before the umockdev testbed goes).
// Thread safety: the server thread and the USB handler thread share the
// world (thread-safe); everything else is used from the test thread.
#pragma once

#include <atomic>
#include <chrono>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "umockdev_board.hpp"
#include "ypsrig/drivers/modbus/modbus_led_bank.hpp"
#include "ypsrig/drivers/modbus/modbus_stage.hpp"
#include "ypsrig/drivers/sim/modbus_sim_server.hpp"
#include "ypsrig/drivers/sim/sim_world.hpp"
#include "ypsrig/drivers/sim/usb_board_emulator.hpp"
#include "ypsrig/drivers/usb/usb_ccd_array.hpp"
#include "ypsrig/rig/config/register_map_file.hpp"
#include "ypsrig/rig/config/rig_file.hpp"
#include "ypsrig/rig/engine/measurement_path.hpp"

namespace ypsrig::protocol {

namespace sim = drivers::sim;
namespace mb = drivers::modbus;
using namespace std::chrono_literals;

inline const std::string kSourceDir = YPSRIG_SOURCE_DIR;

// Forwards to the world's devices and counts what a safe state needs to see.
class RecordingDevices final : public sim::ServedDevices {
 public:
  explicit RecordingDevices(sim::SimWorld& world) : inner_(world) {}
  int axis_count() const override { return inner_.axis_count(); }
  int led_count() const override { return inner_.led_count(); }
  AxisState axis(int i) override { return inner_.axis(i); }
  void move(int i, double target, double speed) override { inner_.move(i, target, speed); }
  void home(int i) override { inner_.home(i); }
  void stop(int i) override {
    ++stops_;
    inner_.stop(i);
  }
  void reset_alarm(int i) override { inner_.reset_alarm(i); }
  void enable(int i) override { inner_.enable(i); }
  void set_led(int i, bool on) override { inner_.set_led(i, on); }
  bool led(int i) override { return inner_.led(i); }
  void arm_alarm(int i, std::chrono::milliseconds after, int code) override {
    inner_.arm_alarm(i, after, code);
  }
  void arm_stall(int i) override { inner_.arm_stall(i); }
  void clear_faults() override { inner_.clear_faults(); }
  void commit() override { inner_.commit(); }
  std::optional<std::array<double, 7>> true_body_pose() override { return inner_.true_body_pose(); }
  // Stop commands (per axis) the drive has received.
  std::uint64_t stops() const { return stops_.load(); }

 private:
  sim::SimWorldDevices inner_;
  std::atomic<std::uint64_t> stops_{0};
};

// Fast dynamics (real time): a 100 mm move is ~0.1 s, homing from sim.yaml's
// power-on position well under a second. Prismatic values in mm, yaw in rad.
inline void make_fast(sim::SimWorldConfig& c) {
  for (drivers::AxisKind a : c.stage.axes) {
    sim::AxisDynamics& d = c.stage.dynamics[a];
    const double k = drivers::is_prismatic(a) ? 1.0 : 1.0 / 100.0;  // mm -> rad scale
    d.max_velocity = 1000 * k;
    d.max_acceleration = 20000 * k;
    d.quick_stop_deceleration = 50000 * k;
    d.homing_velocity = 1000 * k;
    d.settle_time = 5ms;
    d.ringing_amplitude = 0.2 * d.in_position_window;
  }
}

// The world of fixtures/rigs/sim.yaml (optionally only the LEDs within
// `led_radius_mm` of the world's Z axis), made fast.
inline sim::SimWorldConfig protocol_world(const rig::RigDescription& rig,
                                          double led_radius_mm = 1e9) {
  sim::SimWorldConfig c = rig::sim_world_config(rig);
  std::vector<sim::SimLed> kept;
  for (const auto& l : c.leds)
    if (std::hypot(l.position_world_mm.x(), l.position_world_mm.y()) <= led_radius_mm)
      kept.push_back(l);
  c.leds = kept;
  make_fast(c);
  return c;
}

// World + clock + Modbus server + USB board, without the drivers (the
// nightly harness runs the drivers in a child `ypsrig run`).
struct Simulators {
  sim::ScaledRealClock clock{1.0};
  sim::SimWorld world;
  RecordingDevices devices{world};
  sim::ModbusSimServer server;
  sim::UsbBoardConfig board_config;
  sim::UsbBoardEmulator board;
  emulation::EmulatedUsbBus bus;

  explicit Simulators(sim::SimWorldConfig config)
      : world(std::move(config), clock),
        server(rig::load_register_map_file(kSourceDir + "/fixtures/stages/sim.yaml"), devices,
               sim::ServerOptions{}),
        board(board_config, sim::sim_world_renderer(world), &clock) {
    bus.add_board(board, drivers::usb::kDefaultVid, drivers::usb::kDefaultPid);
  }
  Result<void> start() { return server.start(); }
  int port() const { return server.port(); }
};

// The rig file's model with the simulated truth in place of its sensor,
// LEDs, mount and base, and no motion model (poses keep their drawn order):
// the accuracy limits can be tight, and a wrong reading cannot hide in
// calibration error.
inline rig::engine::RigModel truth_model(const rig::RigDescription& rig,
                                         const sim::SimWorldConfig& truth) {
  rig::engine::RigModel model = rig::engine::RigModel::from(rig);
  model.sensor = truth.sensor_as_built;
  model.leds_world_mm.clear();
  model.led_survey_mm.clear();
  for (const auto& l : truth.leds) model.leds_world_mm.push_back(l.position_world_mm);
  model.T_flange_body = truth.T_flange_body;
  model.T_world_base = truth.T_world_base;
  model.motion = {};
  return model;
}

// Link settings of the drivers: short timeouts so a fault shows quickly, long
// enough for a loaded 2-core machine.
inline constexpr std::chrono::milliseconds kResponseTimeout = 200ms;

inline mb::ModbusStageConfig stage_config(const rig::RigDescription& rig, int port) {
  mb::ModbusStageConfig c;
  c.map = rig::load_register_map_file(kSourceDir + "/fixtures/stages/sim.yaml");
  c.link = mb::link_config_for(c.map, mb::TcpEndpoint{"127.0.0.1", port}, "stage");
  c.link.response_timeout = kResponseTimeout;
  c.axes = rig.stage.axes;
  c.soft_limits = rig.stage.soft_limits;
  c.name = "modbus stage";
  return c;
}

inline mb::ModbusLedBankConfig led_config(std::size_t leds, int port) {
  mb::ModbusLedBankConfig c;
  c.link.endpoint = mb::TcpEndpoint{"127.0.0.1", port};
  c.link.device = "leds";
  c.link.response_timeout = kResponseTimeout;
  c.unit = 1;
  for (std::size_t i = 0; i < leds; ++i) {
    c.coils.push_back(static_cast<int>(i));
    c.names.push_back("L" + std::to_string(i));
  }
  c.name = "modbus leds";
  return c;
}

// Polls `done` every 10 ms until it holds or `timeout` passes.
template <class F>
bool eventually(F done, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    if (done()) return true;
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(10ms);
  }
}

}  // namespace ypsrig::protocol
