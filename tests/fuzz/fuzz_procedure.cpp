// Procedure loader: any input yields a ParseResult or a ConfigError.
#include <cstdint>
#include <string>

#include "ypsrig/rig/procedure/loader.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const auto node = ypsrig::rig::YamlNode::load_string(text, "fuzz-procedure.yaml");
    (void)ypsrig::rig::procedure::parse_procedure(node);
  } catch (const ypsrig::rig::ConfigError&) {
  }
  return 0;
}
