// Register-map loader: any input loads or raises ConfigError.
#include <cstdint>
#include <string>

#include "ypsrig/rig/config/register_map_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const auto node = ypsrig::rig::YamlNode::load_string(text, "fuzz-map.yaml");
    (void)ypsrig::rig::parse_register_map(node);
  } catch (const ypsrig::rig::ConfigError&) {
  }
  return 0;
}
