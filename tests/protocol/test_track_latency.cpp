// Latency of the track step through the real capture drivers (issue 18, in
// the spirit of ASTM E3124): from a flash's mid-exposure to its pose being
// available, on the real-time clock, with the LEDs switched over Modbus TCP
// (real libmodbus against ModbusSimServer) and the lines read over USB (real
// libusb against the emulated board under umockdev). The stage is the
// in-process sim stage on the same world: the Modbus register maps have no
// contouring mode yet, so a Modbus stage cannot follow a path (Stage::follow
// says so). The distribution (min, median, p95, max) is printed and kept.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "protocol_rig.hpp"
#include "ypsrig/drivers/sim/sim_devices.hpp"
#include "ypsrig/rig/engine/measurement_path.hpp"
#include "ypsrig/rig/journal/journal.hpp"
#include "ypsrig/rig/procedure/loader.hpp"

namespace ypsrig::protocol {
namespace {

namespace fs = std::filesystem;
namespace engine = rig::engine;
namespace journal = rig::journal;
using journal::Outcome;

// What the pose may take beyond the frame itself (half the integration and
// the readout, which no implementation can beat): the USB transfer, the peak
// finding of three lines, one filter update and the LED switching over
// Modbus — a few ms on an idle machine; the bound leaves room for a loaded
// 2-core CI machine.
constexpr double kProcessingAllowanceMs = 30.0;

// The procedure's accuracy limit is a sanity bound (the filter tracks at
// all), not the dynamic accuracy (tests/unit/engine: dynamic.yaml): at 25
// flashes/s over a 2.3 s line it measures 2.1-2.2 mm RMS, and a loaded CI
// machine (ASan, other tests) delays flashes off their slots.
constexpr const char* kProcedure = R"(procedure: track-latency
version: 1
setup:
  - name: home
    home: all
main:
  - track:
      name: line
      path: {line: {from: {x: -100, z: 60}, to: {x: 100, z: 60}, speed_mm_s: 100}, ramp_s: 0.3}
      flash_rate_hz: 25
      settle_s: 0.5
      limits:
        dynamic_position_error_mm: {max: 10}
        latency_ms: {max: 1000}
        timestamp_offset_ms: {range: [-1000, 1000]}
teardown:
  - name: lights-off
    leds: off
)";

std::vector<double> column(const fs::path& csv, const std::string& name) {
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> head;
  std::stringstream hs(line);
  for (std::string c; std::getline(hs, c, ',');) head.push_back(c);
  const auto at = std::find(head.begin(), head.end(), name) - head.begin();
  std::vector<double> out;
  while (std::getline(in, line)) {
    std::stringstream ls(line);
    std::string c;
    for (long i = 0; i <= at && std::getline(ls, c, ','); ++i) {
    }
    const double v = std::strtod(c.c_str(), nullptr);
    if (std::isfinite(v)) out.push_back(v);
  }
  return out;
}

TEST(TrackLatency, FromMidExposureToPoseThroughTheRealDrivers) {
  const auto rig_desc = rig::load_rig_file(kSourceDir + "/fixtures/rigs/sim.yaml");
  Simulators sims(protocol_world(rig_desc));
  auto started = sims.start();
  ASSERT_TRUE(started) << started.error().describe();
  sim::SimStage stage(sims.world);
  mb::ModbusLedBank leds(led_config(sims.world.led_count(), sims.port()));
  drivers::UsbCcdArrayOptions ccd_options;
  ccd_options.geometry = rig_desc.sensor.ccd;
  drivers::UsbCcdArray ccd(ccd_options, sims.clock);

  const fs::path dir = fs::temp_directory_path() / ("ypsrig-track-latency-" +
                                                    std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  {
    engine::RigModel model = truth_model(rig_desc, sims.world.config());
    model.readout = sims.world.readout_time();
    engine::PathOptions path;
    path.settle_timeout = 5s;
    path.home_timeout = 10s;
    path.capture_timeout = 500ms;
    path.output_dir = dir.string();
    engine::HardwareExecutor exec({stage, leds, ccd, sims.clock}, model, path);
    auto up = exec.bring_up();
    ASSERT_TRUE(up) << up.error().describe();
    const auto procedure = rig::procedure::load_procedure_string(kProcedure, "track-latency.yaml");
    auto j = journal::Journal::open((dir / "journal.db").string(),
                                    journal::Durability::kProcessCrash);
    ASSERT_TRUE(j) << j.error().describe();
    journal::RunIdentity id;
    id.procedure_name = procedure.name;
    id.procedure_version = procedure.version;
    id.serial = "TRACK-LATENCY";
    auto run = j->begin_run(id);
    ASSERT_TRUE(run);
    engine::RunControl control;
    engine::Sequencer seq(procedure, exec, sims.clock, control, &*j, *run);
    const auto report = seq.run({});
    EXPECT_EQ(report.outcome, Outcome::kPass) << report.message;
    for (const auto& st : report.steps)
      for (const auto& m : st.measurements)
        std::printf("%s.%s = %.3f\n", st.step.c_str(), m.spec.name.c_str(), m.value);
    for (drivers::Device* d : {static_cast<drivers::Device*>(&ccd),
                               static_cast<drivers::Device*>(&leds),
                               static_cast<drivers::Device*>(&stage)})
      if (d->state() == drivers::LifecycleState::kActive) (void)d->deactivate();
  }
  EXPECT_GT(sims.board.counters().frames_sent, 50u) << "the lines did not come over USB";

  auto lat = column(dir / "line-1.track.csv", "latency_ms");
  ASSERT_GT(lat.size(), 40u) << "2.3 s at 25 flashes/s";
  std::sort(lat.begin(), lat.end());
  const double frame_ms =
      0.5 * double(ccd.integration_time().count()) / 1e3 +
      std::chrono::duration<double, std::milli>(sims.world.readout_time()).count();
  const double p50 = lat[lat.size() / 2], p95 = lat[lat.size() * 95 / 100];
  std::printf("track latency over %zu flashes: min %.2f ms, median %.2f, p95 %.2f, max %.2f "
              "(half the integration + readout: %.2f ms)\n",
              lat.size(), lat.front(), p50, p95, lat.back(), frame_ms);
  // Never before the frame can exist (a timestamp from the wrong end of the
  // exposure, or a clock mix-up, would show here) ...
  EXPECT_GE(lat.front(), frame_ms - 0.5);
  // ... and not much after it.
  EXPECT_LE(p95, frame_ms + kProcessingAllowanceMs);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace ypsrig::protocol
