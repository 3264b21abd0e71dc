// Procedure loader: any input yields a ParseResult or a ConfigError; a
// procedure that loads also expands its plans within their bounds (a grid
// that cannot advance, an unsatisfiable random plan end in a ConfigError).
#include <cstdint>
#include <string>

#include "ypsrig/rig/procedure/loader.hpp"
#include "ypsrig/rig/procedure/pose_plan.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const auto node = ypsrig::rig::YamlNode::load_string(text, "fuzz-procedure.yaml");
    const auto r = ypsrig::rig::procedure::parse_procedure(node);
    if (r.errors.empty()) {
      auto env = ypsrig::rig::procedure::StageEnvelope::unlimited();
      env.visible_leds = [](const ypsrig::StagePose& t) {
        return t[ypsrig::AxisKind::kX] > 0 ? 5 : 0;  // half the volume visible
      };
      for (const auto& e : ypsrig::rig::procedure::check_against_rig(r.procedure, env))
        (void)e.what();
    }
  } catch (const ypsrig::rig::ConfigError&) {
  }
  return 0;
}
