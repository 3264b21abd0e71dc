// `ypsrig validate FILE...` — checks procedure, rig, sensor, calibration and
// register-map files without touching hardware. The kind of a file is
// recognised by its content (rig/config/file_kind.hpp).
// Prints every error (file:line:column: key: got 'value', expected ...) and
// exits 2 when any file is bad, 0 when all are good.
#include <filesystem>
#include <iostream>

#include "cli.hpp"
#include "ypsrig/rig/config/calibration_file.hpp"
#include "ypsrig/foundation/utc.hpp"
#include "ypsrig/rig/config/file_kind.hpp"
#include "ypsrig/rig/config/qualification_file.hpp"
#include "ypsrig/rig/config/register_map_file.hpp"
#include "ypsrig/rig/config/rig_file.hpp"
#include "ypsrig/rig/config/sensor_file.hpp"
#include "ypsrig/rig/config/yaml_reader.hpp"
#include "ypsrig/rig/procedure/loader.hpp"

namespace ypsrig::cli {

namespace {

std::size_t count_steps(const std::vector<rig::procedure::Step>& steps) {
  std::size_t n = 0;
  for (const auto& s : steps) {
    ++n;
    if (const auto* g = std::get_if<rig::procedure::GroupStep>(&s.body)) n += count_steps(g->steps);
  }
  return n;
}

// Errors of one file (empty = good); prints a one-line summary when good.
std::vector<rig::ConfigError> validate_file(const std::string& path, std::ostream& out) {
  try {
    const auto doc = rig::YamlNode::load_file(path);
    switch (rig::detect_file_kind(doc)) {
      case rig::FileKind::kProcedure: {
        auto r = rig::procedure::parse_procedure(doc);
        if (r.errors.empty()) {
          const auto& p = r.procedure;
          out << path << ": ok (procedure '" << p.name << "' version " << p.version << ", "
              << count_steps(p.setup) << " setup / " << count_steps(p.main) << " main / "
              << count_steps(p.teardown) << " teardown steps)\n";
        }
        return r.errors;
      }
      case rig::FileKind::kRig: {
        const auto dir = std::filesystem::path(path).parent_path().string();
        auto res = rig::parse_rig_all(doc, dir);
        const auto& r = res.rig;
        if (res.errors.empty())
          out << path << ": ok (rig '" << r.name << "': stage " << rig::to_string(r.stage.kind) << ", leds "
              << rig::to_string(r.leds.kind) << ", ccd " << rig::to_string(r.ccd.kind) << ")\n";
        return res.errors;
      }
      case rig::FileKind::kSensor: {
        const auto s = rig::parse_sensor(doc);
        out << path << ": ok (sensor '" << s.name << "', " << s.size() << " units)\n";
        return {};
      }
      case rig::FileKind::kCalibration: {
        const auto c = rig::parse_calibration_file(doc);
        out << path << ": ok (calibration of sensor '" << c.sensor.name << "', " << c.units.size()
            << " units)\n";
        return {};
      }
      case rig::FileKind::kRegisterMap: {
        const auto m = rig::parse_register_map(doc);
        out << path << ": ok (register map '" << m.name << "')\n";
        return {};
      }
      case rig::FileKind::kQualification: {
        const auto q = rig::parse_qualification_file(doc);
        const bool old = rig::expired(q, ypsrig::utc_now_millis());
        out << path << ": ok (qualification of rig '" << q.rig.name << "', " << q.leds.size()
            << " LEDs, valid until " << q.valid_until_utc << (old ? ": EXPIRED" : "") << ")\n";
        return {};
      }
      case rig::FileKind::kUnknown:
        break;
    }
    return {rig::ConfigError(doc.location(), "", "",
                             "a procedure, rig, sensor, calibration, register-map or qualification "
                             "file (top-level key 'procedure', 'rig', 'sensor', 'format' or 'map')")};
  } catch (const rig::ConfigError& e) {
    return {e};
  }
}

}  // namespace

void add_validate_command(CLI::App& app, int& exit_code) {
  auto* cmd = app.add_subcommand(
      "validate", "Check procedure, rig, sensor, calibration, register-map and qualification files (no "
      "hardware)");
  auto files = std::make_shared<std::vector<std::string>>();
  cmd->add_option("FILE", *files, "files to check")->required()->check(CLI::ExistingFile);
  cmd->callback([files, &exit_code] {
    exit_code = guarded([&] {
      int bad = 0;
      for (const auto& f : *files) {
        const auto errors = validate_file(f, std::cout);
        for (const auto& e : errors) std::cerr << e.what() << "\n";
        bad += errors.empty() ? 0 : 1;
      }
      return bad ? kExitBadInput : kExitPass;
    });
  });
}

}  // namespace ypsrig::cli
