// Sensor description files (fixtures/sensors/*.yaml; schema in fixtures/README.md).
//
// Either a nominal layout (`layout: {type: y, f_mm, l1_mm, l2_mm, yaw0_deg}`)
// or an explicit list of `units` with every physical parameter, so an as-built
// sensor can be written down. Angles in files are degrees (keys end in _deg).
// Errors: ConfigError with file:line:column, key, value and what was expected.
#pragma once

#include <string>

#include "ypsrig/rig/config/yaml_reader.hpp"
#include "ypsrig/solver/sensor.hpp"

namespace ypsrig::rig {

solver::Sensor load_sensor_file(const std::string& path);
// A sensor mapping embedded in another document (a rig file's `sensor_as_built`).
solver::Sensor parse_sensor(const YamlNode& node);
solver::CcdGeometry parse_ccd(const YamlNode& node);
solver::PhysicalUnit parse_physical_unit(const YamlNode& node);

}  // namespace ypsrig::rig
