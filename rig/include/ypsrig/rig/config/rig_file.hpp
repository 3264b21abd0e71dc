// Rig description files (fixtures/rigs/*.yaml; schema in fixtures/README.md,
// section "Rig files"): which implementation stands behind each device, the
// stage's axes and soft limits, the LEDs and their world positions, the
// nominal sensor, the mount X and base Y if known — and, for simulated
// devices, the simulated world's truth (as-built sensor, true X and Y, stage
// dynamics and geometry errors, LED brightness and faults, optics, seed).
//
// Units in files: mm, degrees (keys end in _deg, or an axis key yaw_deg /
// pitch_deg / roll_deg whose values are degrees); converted here to mm and
// radians. Relative paths are resolved against the rig file's directory.
//
// Drivers other than `sim` (modbus, usb) are recognised; their own keys are
// left to their parsers, which get the device's YamlNode (`node`).
// Errors: ConfigError with file:line:column, key, value and what was expected.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "ypsrig/drivers/axis.hpp"
#include "ypsrig/drivers/sim/sim_world.hpp"
#include "ypsrig/rig/config/calibration_file.hpp"
#include "ypsrig/rig/config/qualification_file.hpp"
#include "ypsrig/rig/config/yaml_reader.hpp"
#include "ypsrig/solver/geometry.hpp"
#include "ypsrig/solver/sensor.hpp"

namespace ypsrig::rig {

// The implementation a device section names (`driver:`), parsed once by the
// loader; code branches on the kind, never on the spelling.
enum class DriverKind { kSim, kModbus, kUsb };
const char* to_string(DriverKind k);  // "sim", "modbus", "usb" (as in the rig file)

struct StageDescription {
  DriverKind kind = DriverKind::kSim;   // kSim | kModbus
  std::vector<drivers::AxisKind> axes;  // kinematic order
  drivers::SoftLimits soft_limits;      // mm / rad; one range per axis (required)
  // mm / rad: where homing ends, inside the soft limits (`home:`, optional;
  // absent axes 0). A home step that finds every axis referenced moves here
  // instead of homing (procedures/README.md, `home`).
  drivers::StagePose home;
  // kind == kSim: dynamics, travel, TRUE geometry errors, power-on and home.
  // (axes and soft_limits are copied in.)
  std::optional<drivers::sim::SimStageSpec> sim;
  std::optional<YamlNode> node;  // the `stage` mapping, for the driver's own keys
};

struct LedDescription {
  std::string name;
  solver::Vec3 position_world_mm = solver::Vec3::Zero();  // as surveyed (sim: the truth)
  double brightness = 1.0;                                // sim only: relative emission
  drivers::sim::LedFault fault;                           // sim only: a built-in fault
  std::optional<double> survey_uncertainty_mm{};          // CSV column u_mm (standard, per axis)
};

struct LedsDescription {
  DriverKind kind = DriverKind::kSim;  // kSim | kModbus
  std::vector<LedDescription> leds;  // index = LedBank index
  std::optional<YamlNode> node;
};

struct CcdDescription {
  DriverKind kind = DriverKind::kSim;                 // kSim | kUsb
  std::optional<drivers::sim::SimOptics> sim_optics;  // kind == kSim
  std::optional<YamlNode> node;
};

// The simulated world's truth (section `world`); present when any device is sim.
struct WorldDescription {
  std::uint64_t seed = 1;
  solver::Sensor sensor_as_built;
  solver::Rigid T_flange_body;  // true mount X
  solver::Rigid T_world_base;   // true base Y
  // `leds: FILE` (led,X,Y,Z CSV, world mm): the LEDs' true positions, by
  // name; every LED of the rig must be in it. Empty = the surveyed positions
  // of `leds` are the truth. (resolved path, "" when absent)
  std::string leds_file;
  std::vector<std::pair<std::string, solver::Vec3>> leds_world_mm;
};

// Standard uncertainties (1 sigma) of the rig's reference, section
// `uncertainty` (fixtures/README.md, "Uncertainty"): what the stage's ground
// truth, the LED survey and extra influences (temperature, ...) add to every
// measured pose error (solver/uncertainty.hpp propagates them).
struct UncertaintyDescription {
  // Per axis, in the axis' unit (mm or rad): the reported axis position's
  // error against the carriage (scale, straightness, repeatability).
  drivers::AxisArray<double> stage_axis{};
  double stage_angular_rad = 0;  // unmodelled flange rotation about each axis (tilts, wobble)
  double led_survey_mm = 0;      // per LED and axis, unless the LED's CSV row has u_mm
  struct Extra {
    std::string source{};
    double position_mm = 0;   // per world axis
    double attitude_rad = 0;  // per body axis
  };
  std::vector<Extra> extra{};
};

struct RigDescription {
  std::string name;
  std::string file;  // the rig file, as given
  StageDescription stage;
  LedsDescription leds;
  CcdDescription ccd;
  std::string sensor_file;  // resolved path of the nominal sensor file
  solver::Sensor sensor;    // the nominal sensor (what the procedure believes)
  // `calibration: FILE`: the calibration the rig measures with (resolved
  // path; "" = none, measure with `sensor`). Loaded and checked (as many
  // units as `sensor`) with the rig file; `ypsrig run --calibration` overrides it.
  std::string calibration_file;
  std::optional<CalibrationFile> calibration;
  // `qualification: FILE`: the rig qualification its runs use (resolved path;
  // "" = none); loaded and checked against the rig's name and LED bank with
  // the rig file; `ypsrig run --qualification` overrides it.
  std::string qualification_file;
  std::optional<QualificationFile> qualification;
  std::optional<solver::Rigid> mount;  // nominal X = T_flange_body, if known
  std::optional<solver::Rigid> base;   // nominal Y = T_world_base, if known
  std::optional<WorldDescription> world;
  UncertaintyDescription uncertainty{};  // all zero without an `uncertainty` section

  bool any_sim() const {
    return stage.kind == DriverKind::kSim || leds.kind == DriverKind::kSim ||
           ccd.kind == DriverKind::kSim;
  }
};

RigDescription load_rig_file(const std::string& path);

// The LED bank's names, in bank order.
std::vector<std::string> led_names(const LedsDescription& leds);
// From text (tests); relative paths resolve against `base_dir`. Throws the
// first ConfigError.
RigDescription parse_rig(const YamlNode& root, const std::string& base_dir);

// Every error of the file, one per broken section (stage, leds, ccd, sensor,
// calibration, mount, base, world) in file order, as `ypsrig validate` shows
// them; `rig` is complete only when `errors` is empty.
struct RigParseResult {
  RigDescription rig;
  std::vector<ConfigError> errors;
};
RigParseResult parse_rig_all(const YamlNode& root, const std::string& base_dir);

// `{xyz: [x, y, z], rpy_deg: [roll, pitch, yaw]}` (mm, degrees;
// R = Rz(yaw) · Ry(pitch) · Rx(roll)).
solver::Rigid parse_placement(const YamlNode& node);

// The SimWorld configuration of a rig whose devices are simulated. Throws
// ConfigError (at the rig's `world` key) when the description has no world.
drivers::sim::SimWorldConfig sim_world_config(const RigDescription& rig);

}  // namespace ypsrig::rig
