// `ypsrig reconstruct --calibration CAL --observations CSV [-o CSV]`
//
// Reconstructs each observed point in the body frame: `id,u1..uN` →
// `id,X,Y,Z,status` (mm; X,Y,Z are nan unless status is ok). The whole input
// is checked before any output is written. Exit 2 on bad input.
#include <cmath>
#include <iostream>
#include <memory>

#include "cli.hpp"
#include "ypsrig/reports/writers.hpp"
#include "ypsrig/rig/config/calibration_file.hpp"
#include "ypsrig/rig/config/csv.hpp"
#include "ypsrig/solver/reconstruction.hpp"

namespace ypsrig::cli {

namespace {

struct ReconstructOptions {
  std::string calibration, observations, out = "-";
};

int run_reconstruct(const ReconstructOptions& o) {
  const rig::CalibrationFile cal = rig::load_calibration_file(o.calibration);
  const solver::Sensor& sensor = cal.sensor;
  std::vector<std::string> cols = {"id"};
  for (std::size_t i = 0; i < sensor.size(); ++i) cols.push_back("u" + std::to_string(i + 1));
  const rig::CsvTable t = rig::CsvTable::read_file(o.observations, cols);
  const double u_max = sensor.ccd.effective_pixels - 0.5;
  std::vector<std::vector<std::optional<double>>> readings(t.rows());
  for (std::size_t r = 0; r < t.rows(); ++r) {
    if (t.text(r, "id").empty()) t.fail(r, "id", "a non-empty point id");
    for (std::size_t i = 0; i < sensor.size(); ++i) {
      const double u = t.number(r, cols[1 + i], true);
      if (std::isnan(u)) {
        readings[r].push_back(std::nullopt);
        continue;
      }
      if (u < -0.5 || u > u_max)
        t.fail(r, cols[1 + i],
               "a pixel coordinate in [-0.5, " + std::to_string(u_max) + "], 'nan' or empty");
      readings[r].push_back(sensor.ccd.y_from_u(u));
    }
  }
  solver::ReconstructionOptions ro;
  ro.sigma_y_mm = cal.sigma_px * sensor.ccd.pitch_mm;
  rig::AtomicOutput out(o.out);
  std::ostream& s = out.stream();
  s << "id,X,Y,Z,status\n";
  for (std::size_t r = 0; r < t.rows(); ++r) {
    const auto rec = solver::reconstruct(sensor, readings[r], ro);
    const bool ok = rec.status == solver::ReconstructionStatus::kOk;
    const solver::Vec3 p = ok ? rec.p_body : solver::Vec3::Constant(std::nan(""));
    s << reports::csv_text_cell(t.text(r, "id")) << "," << rig::csv_number(p.x()) << ","
      << rig::csv_number(p.y()) << "," << rig::csv_number(p.z()) << ","
      << solver::to_string(rec.status) << "\n";
  }
  out.commit();
  return kExitPass;
}

}  // namespace

void add_reconstruct_command(CLI::App& app, int& exit_code) {
  auto o = std::make_shared<ReconstructOptions>();
  auto* cmd =
      app.add_subcommand("reconstruct", "Reconstruct points in the body frame from unit readings");
  cmd->add_option("--calibration", o->calibration, "calibration file (from ypsrig calibrate)")
      ->required();
  cmd->add_option("--observations", o->observations,
                  "observations CSV: id,u1..uN (pixels; nan/empty = not seen)")
      ->required();
  cmd->add_option("-o,--output", o->out, "CSV to write: id,X,Y,Z,status (default: stdout)");
  cmd->callback([o, &exit_code] { exit_code = guarded([&] { return run_reconstruct(*o); }); });
}

}  // namespace ypsrig::cli
