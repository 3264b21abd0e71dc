// The nightly regression at protocol level (issue 9): procedures/
// nightly-regression.yaml run by the real `ypsrig run` executable on a rig
// whose stage and LEDs are Modbus TCP devices (real libmodbus) and whose
// CCD board is on USB (real libusb), all served by this process: one
// SimWorld behind ModbusSimServer on 127.0.0.1 and the emulated board
// (umockdev; the child inherits the testbed through the environment that
// umockdev-wrapper and the testbed set up, so its libusb finds the board).
//
// Why a child process and not in-process: the nightly then exercises exactly
// what a station runs — rig-file parsing, the rig factory (real drivers on a
// real-time clock), the run session's journal, record and exit code — and the JUnit
// comes from `ypsrig report RUN --format junit`, validated with xmllint
// against the shipped schema (tests/data/junit-10.xsd). The run's JUnit,
// JSON record and journal are kept in YPSRIG_NIGHTLY_DIR for the CI server to
// archive.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "protocol_rig.hpp"
#include "support/run_command.hpp"

namespace ypsrig::protocol {
namespace {

namespace fs = std::filesystem;

// The hardware rig file the child runs: sim.yaml's stage axes, soft limits,
// LED positions, nominal sensor, mount and base, with the devices replaced by
// the protocol-level simulators on `port`.
std::string hardware_rig(const rig::RigDescription& sim, int port) {
  const std::string rigs = kSourceDir + "/fixtures/rigs/";
  std::string s;
  s += "# Written by test_nightly_regression: fixtures/rigs/sim.yaml on Modbus TCP + USB.\n";
  s += "rig: protocol-nightly\n";
  s += "stage:\n  driver: modbus\n  map: " + kSourceDir + "/fixtures/stages/sim.yaml\n";
  s += "  host: 127.0.0.1\n  port: " + std::to_string(port) + "\n";
  s += "  axes: [x, y, z, yaw]\n";
  s += "  soft_limits: {x: [-300, 300], y: [-300, 300], z: [0, 200], yaw_deg: [-180, 180]}\n";
  s += "leds:\n  driver: modbus\n  host: 127.0.0.1\n  port: " + std::to_string(port) + "\n";
  s += "  unit: 1\n  positions: " + rigs + "sim-ceiling-leds.csv\n  coils:\n";
  for (std::size_t i = 0; i < sim.leds.leds.size(); ++i)
    s += "    " + sim.leds.leds[i].name + ": " + std::to_string(i) + "\n";
  s += "ccd: {driver: usb}\n";
  s += "sensor: " + kSourceDir + "/fixtures/sensors/yps-paper.yaml\n";
  s += "mount: {xyz: [0, 0, 85], rpy_deg: [0, 0, 0]}\n";
  s += "base: {xyz: [0, 0, 0], rpy_deg: [0, 0, 0]}\n";
  return s;
}

TEST(NightlyRegression, PassesThroughTheProtocolLevelSimulators) {
  const auto sim_rig = rig::load_rig_file(kSourceDir + "/fixtures/rigs/sim.yaml");
  ASSERT_EQ(sim_rig.stage.axes.size(), 4u) << "hardware_rig() writes sim.yaml's four axes";
  Simulators sims(protocol_world(sim_rig));
  auto started = sims.start();
  ASSERT_TRUE(started) << started.error().describe();

  const fs::path out = YPSRIG_NIGHTLY_DIR;
  fs::remove_all(out);
  fs::create_directories(out);
  const fs::path rig_file = out / "protocol-rig.yaml";
  std::ofstream(rig_file) << hardware_rig(sim_rig, sims.port());

  const auto run =
      testing::run_ypsrig("run " + kSourceDir + "/procedures/nightly-regression.yaml --rig " +
                          rig_file.string() + " --batch --serial NIGHTLY --out " + out.string());
  std::ofstream(out / "run.log") << run.output;
  EXPECT_EQ(run.code, 0) << run.output;
  EXPECT_NE(run.output.find("outcome=PASS"), std::string::npos) << run.output;
  EXPECT_GT(sims.server.requests_served(), 100u) << "the stage and LEDs were not on Modbus";
  EXPECT_GT(sims.board.counters().frames_sent, 100u) << "the lines did not come over USB";

  const fs::path junit = out / "nightly-regression-junit.xml";
  const auto rep = testing::run_ypsrig("report 1 --format junit -o " + junit.string() + " --db " +
                                       (out / "journal.db").string());
  ASSERT_EQ(rep.code, 0) << rep.output;
  if (testing::run_shell("xmllint --version 2>&1").code != 0)
    GTEST_SKIP() << "xmllint missing (libxml2-utils): the JUnit was written, not validated";
  const auto v = testing::run_shell("xmllint --noout --schema " + kSourceDir +
                                    "/tests/data/junit-10.xsd " + junit.string() + " 2>&1");
  EXPECT_EQ(v.code, 0) << v.output;
  const std::string xml = testing::slurp(junit);
  EXPECT_NE(xml.find("accuracy"), std::string::npos) << "the accuracy step is in the JUnit";
  EXPECT_EQ(xml.find("<failure"), std::string::npos) << xml;
  EXPECT_EQ(xml.find("<error"), std::string::npos) << xml;
}

}  // namespace
}  // namespace ypsrig::protocol
