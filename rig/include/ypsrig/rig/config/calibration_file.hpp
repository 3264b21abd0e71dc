// Calibration files (written by `ypsrig calibrate`, read by `reconstruct`,
// `pose` and the rig). Schema: fixtures/README.md, "Calibration files".
//
// A calibration file holds the calibrated sensor (ccd and one model per unit,
// all of the same kind), each unit's residual RMS (px), its parameters with
// their uncertainties, the design verdict, and the provenance of the points
// (file name, SHA-256, count, creation time in ISO 8601 UTC).
//
// Writing is deterministic: fixed key order, shortest round-trip numbers, so
// the same calibration gives the same bytes. Reading goes through YamlNode;
// errors are ConfigError with file:line:column, key, value and what was
// expected. Each unit's parameter covariance (UnitCalibration::covariance,
// internal units) is stored as `covariance:` rows when the fit computed one;
// files without it load with an empty covariance. null_space is not stored.
// Thread-safe (no state).
#pragma once

#include <ostream>
#include <string>
#include <vector>

#include "ypsrig/rig/config/yaml_reader.hpp"
#include "ypsrig/solver/calibration.hpp"

namespace ypsrig::rig {

struct CalibrationFile {
  // Directly usable by solver::reconstruct and pose solving.
  solver::Sensor sensor;
  solver::UnitModelKind model = solver::UnitModelKind::kPhysical;
  // Per unit: model, rms_px, parameters (file units, with sigma; +inf when not
  // identifiable), points_used, not_identifiable.
  std::vector<solver::UnitCalibration> units;
  solver::DesignCheck design;
  double sigma_px = 0.05;     // image noise the uncertainties assume
  std::string source_file;    // the points file as given
  std::string source_sha256;  // lowercase hex of its bytes
  int source_points = 0;
  std::string created;  // ISO 8601 UTC, e.g. 2026-12-12T07:30:00Z
};

CalibrationFile make_calibration_file(const solver::SensorCalibration& cal, std::string source_file,
                                      std::string source_sha256, std::string created);

std::string calibration_file_text(const CalibrationFile& file);
void write_calibration_file(std::ostream& out, const CalibrationFile& file);

// Throws ConfigError (unreadable file, syntax, unknown key, wrong type or range).
CalibrationFile load_calibration_file(const std::string& path);
CalibrationFile parse_calibration_file(const YamlNode& root);


}  // namespace ypsrig::rig
