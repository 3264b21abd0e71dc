// What a run measured with, between the engine's types (solver::Sensor,
// solver::SensorCalibration, solver::Rigid) and the journal's plain records
// (SensorModelRecord, PlacementRecord): the sensor goes into the journal as
// calibration-file text (fixtures/README.md, "Calibration files"), so that a
// report rebuilds the exact model of every pose from the journal alone.
//
// Units: as in the journal (mm, radians; file text in the calibration file's
// units, degrees). Errors: parse_sensor_text throws ConfigError (named
// "journal sensor_models") for text that is not a calibration file.
// Thread safety: pure functions.
#pragma once

#include <string>

#include "ypsrig/rig/config/calibration_file.hpp"
#include "ypsrig/rig/journal/journal.hpp"
#include "ypsrig/solver/calibration.hpp"
#include "ypsrig/solver/geometry.hpp"
#include "ypsrig/solver/sensor.hpp"

namespace ypsrig::rig::journal {

// A sensor without a calibration (a rig file's nominal sensor): every unit's
// parameters, rms_px 0 and points_used 0 (no fit).
CalibrationFile uncalibrated_file(const solver::Sensor& sensor);

// The rig file's nominal sensor (source "rig").
SensorModelRecord rig_sensor_record(const solver::Sensor& sensor, const std::string& path,
                                    const std::string& sha256);
// A calibration file given to the run (source "calibration").
SensorModelRecord calibration_file_record(const CalibrationFile& file, const std::string& path,
                                          const std::string& sha256);
// A calibrate step's result (source "calibrate"); `written` is the file it
// wrote ("" = none), `created` its date.
SensorModelRecord calibrate_step_record(const solver::SensorCalibration& cal,
                                        const std::string& step, int attempt, bool joint,
                                        const std::string& written, const std::string& created);

CalibrationFile parse_sensor_text(const std::string& text);

// A file the run used or wrote, as its attachment `name`: the absolute path,
// SHA-256 and size ("" and -1 for a file that cannot be read).
AttachmentRecord file_attachment(const std::string& name, const std::string& path,
                                 const std::string& mimetype);

PoseValues pose_values(const solver::Rigid& T);  // w >= 0
solver::Rigid rigid(const PoseValues& v);
PlacementRecord placement_record(const std::string& source, const std::string& step, int attempt,
                                 const solver::Rigid& T_flange_body,
                                 const solver::Rigid& T_world_base, double rms_mm);

}  // namespace ypsrig::rig::journal
