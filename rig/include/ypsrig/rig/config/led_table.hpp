// LED positions of a rig as the command line reads them: CSV `led,X,Y,Z`
// (world frame, mm; DESIGN.md "CSV interfaces"), one row per LED, ids unique
// and non-empty. Errors: ConfigError naming file, line and column.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "ypsrig/rig/config/csv.hpp"
#include "ypsrig/solver/geometry.hpp"

namespace ypsrig::rig {

struct LedTable {
  std::vector<std::string> ids;               // in file order
  std::vector<solver::Vec3> positions_world;  // mm, same order
  std::map<std::string, std::size_t> index;   // id -> position in the vectors
};

LedTable read_led_table(const CsvTable& table);
LedTable read_led_file(const std::string& path);

}  // namespace ypsrig::rig
