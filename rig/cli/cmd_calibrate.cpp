// `ypsrig calibrate --sensor SENSOR --points CSV --model lcoef4|dlt7|physical [-o CAL]`
//
// Fits every unit of the sensor to points with known body coordinates and
// writes a calibration file (stdout without -o). Per-unit RMS and the design
// verdict go to stderr. Exit 2 on bad input, including points that cannot
// determine the model (design verdict "insufficient"); nothing is written then.
#include <cmath>
#include <iomanip>
#include <iostream>
#include <memory>

#include "cli.hpp"
#include "ypsrig/foundation/digest.hpp"
#include "ypsrig/foundation/utc.hpp"
#include "ypsrig/rig/config/calibration_file.hpp"
#include "ypsrig/rig/config/csv.hpp"
#include "ypsrig/rig/config/sensor_file.hpp"

namespace ypsrig::cli {

namespace {

struct CalibrateOptions {
  std::string sensor, points, model, out = "-";
  double sigma_px = 0.05;
  double huber_px = 0;
};

std::vector<solver::CalibrationPoint> read_points(const std::string& path,
                                                  const solver::Sensor& sensor) {
  std::vector<std::string> cols = {"X", "Y", "Z"};
  for (std::size_t i = 0; i < sensor.size(); ++i) cols.push_back("u" + std::to_string(i + 1));
  const rig::CsvTable t = rig::CsvTable::read_file(path, cols);
  if (t.rows() == 0)
    throw rig::ConfigError({path, 0, 0}, "", "no data rows", "at least one calibration point");
  const double u_max = sensor.ccd.effective_pixels - 0.5;
  std::vector<solver::CalibrationPoint> pts;
  for (std::size_t r = 0; r < t.rows(); ++r) {
    solver::CalibrationPoint p{{t.number(r, "X"), t.number(r, "Y"), t.number(r, "Z")}, {}};
    for (std::size_t i = 0; i < sensor.size(); ++i) {
      const std::string& c = cols[3 + i];
      const double u = t.number(r, c, true);
      if (std::isnan(u)) {
        p.y_mm.push_back(std::nullopt);
        continue;
      }
      if (u < -0.5 || u > u_max)
        t.fail(r, c, "a pixel coordinate in [-0.5, " + std::to_string(u_max) + "], 'nan' or empty");
      p.y_mm.push_back(sensor.ccd.y_from_u(u));
    }
    pts.push_back(std::move(p));
  }
  return pts;
}

solver::UnitModelKind kind_of(const std::string& s) {
  if (s == "lcoef4") return solver::UnitModelKind::kLcoef4;
  if (s == "dlt7") return solver::UnitModelKind::kDlt7;
  return solver::UnitModelKind::kPhysical;
}

int run_calibrate(const CalibrateOptions& o) {
  const solver::Sensor sensor = rig::load_sensor_file(o.sensor);
  const auto points = read_points(o.points, sensor);
  solver::CalibrationOptions co;
  co.sigma_px = o.sigma_px;
  co.huber_px = o.huber_px;
  const auto cal = solver::calibrate_sensor(sensor, points, kind_of(o.model), co);
  if (!cal)
    throw rig::ConfigError({o.points, 0, 0}, "", "",
                           "points that determine the model: " + cal.error().message);

  std::cerr << "calibration of " << sensor.name << " (" << o.model << ", " << points.size()
            << " points):\n";
  for (std::size_t i = 0; i < cal->units.size(); ++i) {
    const auto& u = cal->units[i];
    std::cerr << "  unit " << i + 1 << ": rms " << std::setprecision(3) << u.rms_px << " px over "
              << u.points_used << " points";
    if (!u.not_identifiable.empty()) {
      std::cerr << "; not identifiable:";
      for (const auto& n : u.not_identifiable) std::cerr << " " << n;
    }
    std::cerr << "\n";
  }
  std::cerr << "design: " << solver::to_string(cal->design.verdict) << "\n";
  if (!cal->design.message.empty()) std::cerr << cal->design.message << "\n";
  if (cal->design.verdict == solver::DesignVerdict::kInsufficient) {
    std::cerr << "ypsrig: " << o.points << ": the points cannot determine the " << o.model
              << " model; no calibration written\n";
    return kExitBadInput;
  }

  const auto digest = ypsrig::sha256_file(o.points);
  if (!digest) {
    std::cerr << "ypsrig: " << digest.error().describe() << "\n";
    return kExitBadInput;
  }
  const auto file = rig::make_calibration_file(*cal, o.points, *digest, ypsrig::utc_now());
  rig::AtomicOutput out(o.out);
  rig::write_calibration_file(out.stream(), file);
  out.commit();
  return kExitPass;
}

}  // namespace

void add_calibrate_command(CLI::App& app, int& exit_code) {
  auto o = std::make_shared<CalibrateOptions>();
  auto* cmd = app.add_subcommand(
      "calibrate", "Calibrate a sensor's units from points with known body coordinates");
  cmd->add_option("--sensor", o->sensor, "sensor file (YAML; the nominal sensor)")->required();
  cmd->add_option("--points", o->points,
                  "points CSV: X,Y,Z,u1..uN (body mm, pixels; nan/empty = not seen)")
      ->required();
  cmd->add_option("--model", o->model, "unit model to fit")
      ->required()
      ->check(CLI::IsMember({"lcoef4", "dlt7", "physical"}));
  cmd->add_option("-o,--output", o->out, "calibration file to write (default: stdout)");
  cmd->add_option("--sigma-px", o->sigma_px, "image noise per reading, pixels")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--huber-px", o->huber_px,
                  "robust Huber loss scale, pixels (0 = plain least squares)")
      ->check(CLI::NonNegativeNumber);
  cmd->callback([o, &exit_code] { exit_code = guarded([&] { return run_calibrate(*o); }); });
}

}  // namespace ypsrig::cli
