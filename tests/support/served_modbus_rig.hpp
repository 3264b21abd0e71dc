// The rig file of a test whose stage and LED bank are served over Modbus TCP
// by one `ypsrig sim serve` on 127.0.0.1:port (fixtures/stages/sim.yaml's map,
// the sim ceiling's 25 LEDs on coils 0..24) while the CCD is the in-process
// sim, which does not see the served world's LEDs: a test of stops and safe
// states at the hardware side, not of measurement.
#pragma once

#include <string>

namespace ypsrig::testing {

inline constexpr int kServedLeds = 25;

inline std::string served_modbus_rig_text(const std::string& rig_name, int port) {
  const std::string fixtures = std::string(YPSRIG_SOURCE_DIR) + "/fixtures";
  std::string coils;
  for (int i = 0; i < kServedLeds; ++i)
    coils += (i ? ", " : "") + std::string("L") + (i < 9 ? "0" : "") + std::to_string(i + 1) +
             ": " + std::to_string(i);
  const std::string p = std::to_string(port);
  return "rig: " + rig_name +
         "\n"
         "stage: {driver: modbus, map: " +
         fixtures + "/stages/sim.yaml, host: 127.0.0.1, port: " + p +
         ", unit: 1, axes: [x, y, z, yaw],\n"
         "        soft_limits: {x: [-300, 300], y: [-300, 300], z: [0, 200], "
         "yaw_deg: [-180, 180]}}\n"
         "leds: {driver: modbus, host: 127.0.0.1, port: " +
         p + ", unit: 1, positions: " + fixtures + "/rigs/sim-ceiling-leds.csv,\n       coils: {" +
         coils +
         "}}\n"
         "ccd: {driver: sim}\n"
         "sensor: " +
         fixtures +
         "/sensors/yps-paper.yaml\n"
         "mount: {xyz: [0, 0, 85], rpy_deg: [0, 0, 0]}\n"
         "base: {xyz: [0, 0, 0], rpy_deg: [0, 0, 0]}\n"
         "world: {seed: 1, sensor_as_built: " +
         fixtures +
         "/sensors/yps-paper.yaml,\n"
         "        mount: {xyz: [0, 0, 85], rpy_deg: [0, 0, 0]}, base: {xyz: [0, 0, 0], "
         "rpy_deg: [0, 0, 0]}}\n";
}

}  // namespace ypsrig::testing
