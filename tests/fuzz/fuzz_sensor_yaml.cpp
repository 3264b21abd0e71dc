// The sensor, calibration and qualification file loaders: any input either
// loads or raises ConfigError, whichever loader reads it.
#include <cstdint>
#include <string>

#include "ypsrig/rig/config/calibration_file.hpp"
#include "ypsrig/rig/config/qualification_file.hpp"
#include "ypsrig/rig/config/sensor_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const auto node = ypsrig::rig::YamlNode::load_string(text, "fuzz.yaml");
    try {
      (void)ypsrig::rig::parse_sensor(node);
    } catch (const ypsrig::rig::ConfigError&) {
    }
    try {
      (void)ypsrig::rig::parse_calibration_file(node);
    } catch (const ypsrig::rig::ConfigError&) {
    }
    (void)ypsrig::rig::parse_qualification_file(node);
  } catch (const ypsrig::rig::ConfigError&) {
  }
  return 0;
}
