// Observations of a moving sensor for `ypsrig track`: CSV `t_s,led,u1..uN`
// (DESIGN.md), one row per flash, t_s the flash's mid-exposure time in
// seconds (finite, not decreasing), led an id of the LED table, u pixels of
// SENSOR_MODEL.md (`nan` or empty = not seen) converted to readings y (mm).
// Errors: ConfigError naming file, line and column, the value and what was
// expected; the whole table is checked before anything is tracked.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "ypsrig/rig/config/csv.hpp"
#include "ypsrig/rig/config/led_table.hpp"
#include "ypsrig/solver/sensor.hpp"
#include "ypsrig/solver/tracking.hpp"

namespace ypsrig::rig {

// One unit's reading in a pixel column (u of SENSOR_MODEL.md) as y (mm):
// nullopt for `nan` or empty; a number outside [-0.5, N - 0.5] fails.
std::optional<double> read_reading_mm(const CsvTable& table, std::size_t row,
                                      const std::string& column, const solver::CcdGeometry& ccd);

// The column names for a sensor of sensor.size() units: t_s, led, u1..uN.
std::vector<std::string> flash_columns(const solver::Sensor& sensor);
std::vector<solver::Flash> read_flash_table(const CsvTable& table, const solver::Sensor& sensor,
                                            const LedTable& leds);

}  // namespace ypsrig::rig
