// Rig-file loader: any input loads or raises ConfigError. Relative paths
// resolve against the shipped fixtures so valid seeds reach the device parsers.
#include <cstdint>
#include <string>

#include "ypsrig/rig/config/rig_file.hpp"

#ifndef YPSRIG_SOURCE_DIR
#define YPSRIG_SOURCE_DIR "."
#endif

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const auto node = ypsrig::rig::YamlNode::load_string(text, "fuzz-rig.yaml");
    (void)ypsrig::rig::parse_rig(node, YPSRIG_SOURCE_DIR "/fixtures/rigs");
  } catch (const ypsrig::rig::ConfigError&) {
  }
  return 0;
}
