// The kind of a ypsrig YAML file, recognised by its content (its top-level
// keys), so that a file given in the wrong place is named for what it is:
// "this is a sensor file, not a calibration file".
//
//   procedure     `procedure:`            register map  `map:`
//   rig           `rig:`                  calibration   `format:` or `model:`
//   sensor        `sensor:` with `layout:` or `units:` (and no format/model)
//   qualification `format: ypsrig-qualification-...`
//
// Thread-safe (no state).
#pragma once

#include "ypsrig/rig/config/yaml_reader.hpp"

namespace ypsrig::rig {

enum class FileKind {
  kUnknown,
  kProcedure,
  kRig,
  kSensor,
  kCalibration,
  kRegisterMap,
  kQualification
};

// "procedure", "rig", "sensor", "calibration", "register map", "qualification"
// ("unknown").
const char* to_string(FileKind k);

FileKind detect_file_kind(const YamlNode& doc);

// Throws ConfigError at the document when it is recognisably another kind
// than `expected` (an unrecognised document is left to the loader's checks).
void expect_file_kind(const YamlNode& doc, FileKind expected);

}  // namespace ypsrig::rig
