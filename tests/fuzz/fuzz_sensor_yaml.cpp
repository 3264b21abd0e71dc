// Sensor-file loader: any input either loads or raises ConfigError.
#include <cstdint>
#include <string>

#include "ypsrig/rig/config/sensor_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const auto node = ypsrig::rig::YamlNode::load_string(text, "fuzz.yaml");
    (void)ypsrig::rig::parse_sensor(node);
  } catch (const ypsrig::rig::ConfigError&) {
  }
  return 0;
}
