// Rig qualification files: what a rig-qualification run (a golden sensor on
// the rig) established about the rig, for the acceptance runs that follow.
// Schema: fixtures/README.md, "Qualification files".
//
// It holds: when it was made and until when it is valid (ISO 8601 UTC); the
// rig, procedure and golden-sensor calibration it was made with (paths and
// SHA-256); the run (UUID, journal id); the LED table the rig measures with
// from then on (the re-surveyed positions, world mm, with each LED's
// standard uncertainty u_mm per axis); the stage repeatability the golden
// sensor could vouch for (1 sigma per axis, mm and degrees: a budget term of
// every later pose); and the run's measurements (the evidence).
//
// A run that uses a qualification (the rig file's `qualification:` or
// `ypsrig run --qualification`) measures with its LED table and adds its
// stage term to the uncertainty budget; check_qualification() decides
// whether it may (rig and LED names, validity date).
//
// Writing is deterministic (fixed key order, shortest round-trip numbers).
// Reading throws ConfigError with file:line:column, key, value and what was
// expected. Thread-safe (no state).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "ypsrig/rig/config/yaml_reader.hpp"
#include "ypsrig/solver/geometry.hpp"

namespace ypsrig::rig {

struct QualificationFile {
  std::string qualified_utc;    // ISO 8601 UTC: the qualification run's end
  std::string valid_until_utc;  // ISO 8601 UTC
  struct Source {
    std::string name;  // the rig's or procedure's name ("" for the calibration)
    std::string version;
    std::string file;  // as the run had it
    std::string sha256;
  };
  Source rig, procedure, calibration;
  std::string run_uuid;
  std::int64_t run_id = 0;
  std::string journal;
  std::string software_version;
  struct Led {
    std::string name;
    solver::Vec3 position_world_mm = solver::Vec3::Zero();
    double u_mm = 0;  // standard uncertainty per axis
  };
  std::vector<Led> leds;  // the LED bank's order
  // The stage's repeatability (1 sigma per axis) the golden sensor vouches
  // for; absent when the run measured none.
  std::optional<double> stage_position_mm, stage_attitude_deg;
  struct Result {
    std::string step, name, unit;
    double value = 0;
  };
  std::vector<Result> results;
};

std::string qualification_file_text(const QualificationFile& q);

// Throws ConfigError (unreadable file, syntax, unknown key, wrong type or range).
QualificationFile load_qualification_file(const std::string& path);
QualificationFile parse_qualification_file(const YamlNode& root);

// Why `q` cannot qualify the rig named `rig_name` whose LED bank has
// `led_names` (in bank order), or "" when it can: another rig, or another
// LED bank (names, count or order). Expiry is separate (expired()).
std::string qualification_mismatch(const QualificationFile& q, const std::string& rig_name,
                                   const std::vector<std::string>& led_names);

// Whether `q` has expired at `now_millis` (ms since the epoch, UTC).
bool expired(const QualificationFile& q, std::int64_t now_millis);

}  // namespace ypsrig::rig
