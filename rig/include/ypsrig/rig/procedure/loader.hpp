// Loading and validating procedure files (procedures/README.md).
//
// The whole file is checked before anything runs: unknown keys, wrong types,
// missing keys, bad limits, bad pose plans, duplicate step names. Each problem
// is a ConfigError naming file:line:column, the key, the value and what was
// expected. Validation continues after an error at the next step, so one pass
// reports every broken step; `load_procedure` throws the first error.
//
// Thread-safe (no shared state).
#pragma once

#include <string>
#include <vector>

#include "ypsrig/rig/config/yaml_reader.hpp"
#include "ypsrig/rig/procedure/procedure.hpp"

namespace ypsrig::rig::procedure {

struct ParseResult {
  Procedure procedure;              // complete only when errors is empty
  std::vector<ConfigError> errors;  // in file order
};

// `node` is the document root (a mapping with the key `procedure`); relative
// paths in it (CSV pose plans, calibration outputs) resolve against the
// directory of node.file().
ParseResult parse_procedure(const YamlNode& node);
ParseResult parse_procedure_file(const std::string& path);

// Throws the first ConfigError.
Procedure load_procedure(const std::string& path);
Procedure load_procedure_string(const std::string& text, const std::string& name);

}  // namespace ypsrig::rig::procedure
