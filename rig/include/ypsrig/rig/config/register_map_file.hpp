// Loads a stage register map (fixtures/stages/*.yaml; schema in
// fixtures/README.md, "Register maps") into drivers' RegisterMap.
//
// Errors: ConfigError naming file:line:column, the key, the value and what
// was expected — for syntax, unknown keys, unknown field/bit names, values
// outside a type's range, and an inconsistent map (RegisterMap::validate()).
#pragma once

#include <string>

#include "ypsrig/drivers/modbus/register_map.hpp"
#include "ypsrig/rig/config/yaml_reader.hpp"

namespace ypsrig::rig {

drivers::modbus::RegisterMap parse_register_map(const YamlNode& root);
drivers::modbus::RegisterMap load_register_map_file(const std::string& path);

// A shipped map by name ("sim", "oriental-az", ...) or a path: a name without
// '/' or ".yaml" resolves to <fixtures_dir>/stages/<name>.yaml.
std::string resolve_register_map_path(const std::string& name_or_path,
                                      const std::string& fixtures_dir);

}  // namespace ypsrig::rig
