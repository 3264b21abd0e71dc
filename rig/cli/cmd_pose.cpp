// `ypsrig pose --calibration CAL | --sensor SENSOR --leds CSV --observations CSV
//              [--method direct|horn|paper] [-o CSV]`
//
// Solves the sensor's pose per `pose` id from the LEDs it read:
// LEDs `led,X,Y,Z` (world, mm), observations `pose,led,u1..uN` (pixels; nan or
// empty = not seen) → `pose,x,y,z,qw,qx,qy,qz,yaw_deg,pitch_deg,roll_deg,
// n_leds,rms_px,status` (SENSOR_MODEL.md conventions; numbers are nan unless
// status is ok). Poses appear in the order of their first observation. The
// whole input is checked before any output is written. Exit 2 on bad input.
#include <cmath>
#include <map>
#include <memory>
#include <set>

#include "cli.hpp"
#include "ypsrig/reports/writers.hpp"
#include "ypsrig/rig/config/calibration_file.hpp"
#include "ypsrig/rig/config/csv.hpp"
#include "ypsrig/rig/config/flash_table.hpp"
#include "ypsrig/rig/config/led_table.hpp"
#include "ypsrig/rig/config/sensor_file.hpp"
#include "ypsrig/solver/pose.hpp"

namespace ypsrig::cli {

namespace {

struct PoseCliOptions {
  std::string calibration, sensor, leds, observations, method = "direct", out = "-";
  double sigma_px = 0.05;
};

struct PoseInput {
  std::string id;
  std::vector<solver::LedObservation> leds;
};

int run_pose(const PoseCliOptions& o) {
  solver::Sensor sensor;
  double sigma_px = o.sigma_px;
  if (!o.calibration.empty()) {
    rig::CalibrationFile cal = rig::load_calibration_file(o.calibration);
    sensor = std::move(cal.sensor);
    sigma_px = cal.sigma_px;
  } else {
    sensor = rig::load_sensor_file(o.sensor);
  }

  const rig::LedTable leds = rig::read_led_file(o.leds);

  std::vector<std::string> cols = {"pose", "led"};
  for (std::size_t i = 0; i < sensor.size(); ++i) cols.push_back("u" + std::to_string(i + 1));
  const rig::CsvTable t = rig::CsvTable::read_file(o.observations, cols);
  std::vector<PoseInput> poses;
  std::map<std::string, std::size_t> pose_index;
  std::set<std::pair<std::string, std::string>> seen_pairs;
  for (std::size_t r = 0; r < t.rows(); ++r) {
    const std::string& pid = t.text(r, "pose");
    const std::string& lid = t.text(r, "led");
    if (pid.empty()) t.fail(r, "pose", "a non-empty pose id");
    const auto led = leds.index.find(lid);
    if (led == leds.index.end()) t.fail(r, "led", "an LED id listed in " + o.leds);
    if (!seen_pairs.emplace(pid, lid).second) t.fail(r, "led", "each LED at most once per pose");
    solver::LedObservation obs{leds.positions_world[led->second], {}};
    for (std::size_t i = 0; i < sensor.size(); ++i)
      obs.y_mm.push_back(rig::read_reading_mm(t, r, cols[2 + i], sensor.ccd));
    const auto [it, added] = pose_index.emplace(pid, poses.size());
    if (added) poses.push_back({pid, {}});
    poses[it->second].leds.push_back(std::move(obs));
  }

  solver::PoseOptions po;
  po.sigma_y_mm = sigma_px * sensor.ccd.pitch_mm;
  auto solve = o.method == "horn"    ? &solver::solve_pose_horn
               : o.method == "paper" ? &solver::solve_pose_paper
                                     : &solver::solve_pose_direct;
  rig::AtomicOutput out(o.out);
  std::ostream& s = out.stream();
  s << "pose,x,y,z,qw,qx,qy,qz,yaw_deg,pitch_deg,roll_deg,n_leds,rms_px,status\n";
  const double nan = std::nan("");
  for (const PoseInput& p : poses) {
    const solver::PoseResult r = solve(sensor, p.leds, po);
    const bool ok = r.status == solver::PoseStatus::kOk;
    const solver::PoseReport rep = solver::report_pose(r.T_world_body);
    auto num = [&](double v) { return rig::csv_number(ok ? v : nan); };
    s << reports::csv_text_cell(p.id) << "," << num(rep.xyz_mm.x()) << "," << num(rep.xyz_mm.y())
      << "," << num(rep.xyz_mm.z()) << "," << num(rep.q.w()) << "," << num(rep.q.x()) << ","
      << num(rep.q.y()) << "," << num(rep.q.z()) << "," << num(rep.yaw_deg) << ","
      << num(rep.pitch_deg) << "," << num(rep.roll_deg) << "," << r.n_leds << "," << num(r.rms_px)
      << "," << solver::to_string(r.status) << "\n";
  }
  out.commit();
  return kExitPass;
}

}  // namespace

void add_pose_command(CLI::App& app, int& exit_code) {
  auto o = std::make_shared<PoseCliOptions>();
  auto* cmd =
      app.add_subcommand("pose", "Solve the sensor's pose from LEDs with known world positions");
  cmd->footer(
      "Output CSV: pose,x,y,z,qw,qx,qy,qz,yaw_deg,pitch_deg,roll_deg,n_leds,rms_px,status\n"
      "  x,y,z: body origin in the world frame (mm); q: Hamilton quaternion R_world_body, qw >= "
      "0;\n"
      "  yaw/pitch/roll: R = Rz(yaw) Ry(pitch) Rx(roll), degrees, yaw in (-180, 180];\n"
      "  n_leds: LEDs used; rms_px: image residual RMS (pixels); numbers are nan unless\n"
      "  status is ok. Status: ok, too_few_leds, collinear, ill_conditioned, not_converged.\n"
      "Methods: direct = maximum likelihood on the image readings (>= 3 LEDs; 2 LEDs leave the\n"
      "  rotation about their baseline unknown), horn = rigid fit to reconstructed LEDs,\n"
      "  paper = the paper's two-vector method (first three reconstructed LEDs).");
  auto* cal =
      cmd->add_option("--calibration", o->calibration, "calibration file (from ypsrig calibrate)");
  auto* sen = cmd->add_option("--sensor", o->sensor,
                              "sensor file (nominal models) instead of a calibration");
  cal->excludes(sen);
  sen->excludes(cal);
  cmd->add_option("--leds", o->leds, "LEDs CSV: led,X,Y,Z (world, mm)")->required();
  cmd->add_option("--observations", o->observations,
                  "observations CSV: pose,led,u1..uN (pixels; nan/empty = not seen)")
      ->required();
  cmd->add_option("--method", o->method, "direct (default), horn or paper")
      ->check(CLI::IsMember({"direct", "horn", "paper"}));
  cmd->add_option("--sigma-px", o->sigma_px,
                  "image noise (pixels) with --sensor; a calibration carries its own")
      ->check(CLI::PositiveNumber);
  cmd->add_option("-o,--output", o->out, "CSV to write (default: stdout)");
  cmd->callback([o, &exit_code] {
    if (o->calibration.empty() && o->sensor.empty())
      throw CLI::RequiredError("--calibration or --sensor");
    exit_code = guarded([&] { return run_pose(*o); });
  });
}

}  // namespace ypsrig::cli
