// `ypsrig track --calibration CAL --leds CSV --observations CSV [-o CSV]`
//
// Tracks a moving sensor flash by flash with the SCAAT filter
// (solver/tracking.hpp): LEDs `led,X,Y,Z` (world, mm), observations
// `t_s,led,u1..uN` (one row per flash, mid-exposure time in s, pixels, nan or
// empty = not seen) → exactly one row per input row, same order:
// `t_s,x,y,z,qw,qx,qy,qz,yaw_deg,pitch_deg,roll_deg,sx_mm,sy_mm,sz_mm,status`,
// the pose after that flash (SENSOR_MODEL.md conventions) and the position
// sigmas from the filter's covariance; numbers are nan while the status has
// no estimate (acquiring, lost). The whole input is checked before any
// output is written (times finite and not decreasing). Exit 2 on bad input.
// A summary of the run (flashes, updates, gated, lost) goes to stderr.
#include <cmath>
#include <iostream>
#include <memory>

#include "cli.hpp"
#include "ypsrig/rig/config/calibration_file.hpp"
#include "ypsrig/rig/config/flash_table.hpp"
#include "ypsrig/rig/config/led_table.hpp"
#include "ypsrig/solver/tracking.hpp"

namespace ypsrig::cli {

namespace {

struct TrackCliOptions {
  std::string calibration, leds, observations, out = "-", motion = "ca";
  solver::TrackerOptions tracker;
};

int run_track(TrackCliOptions o) {
  rig::CalibrationFile cal = rig::load_calibration_file(o.calibration);
  const solver::Sensor sensor = std::move(cal.sensor);
  const rig::LedTable leds = rig::read_led_file(o.leds);
  const rig::CsvTable t = rig::CsvTable::read_file(o.observations, rig::flash_columns(sensor));
  const std::vector<solver::Flash> flashes = rig::read_flash_table(t, sensor, leds);

  o.tracker.sigma_y_mm = cal.sigma_px * sensor.ccd.pitch_mm;
  o.tracker.motion = o.motion == "cv" ? solver::MotionModel::kConstantVelocity
                                      : solver::MotionModel::kConstantAcceleration;
  auto tracker = solver::ScaatTracker::create(sensor, leds.positions_world, o.tracker);
  if (!tracker) throw rig::ConfigError({o.observations, 0, 0}, "", "", tracker.error().message);

  rig::AtomicOutput out(o.out);
  std::ostream& s = out.stream();
  s << "t_s,x,y,z,qw,qx,qy,qz,yaw_deg,pitch_deg,roll_deg,sx_mm,sy_mm,sz_mm,status\n";
  const double nan = std::nan("");
  for (const solver::Flash& f : flashes) {
    const solver::TrackUpdate u = tracker->update(f);
    const bool ok = solver::has_estimate(u.status);
    const solver::PoseReport rep = solver::report_pose(u.T_world_body);
    auto num = [&](double v) { return rig::csv_number(ok ? v : nan); };
    s << rig::csv_number(f.t_s) << "," << num(rep.xyz_mm.x()) << "," << num(rep.xyz_mm.y()) << ","
      << num(rep.xyz_mm.z()) << "," << num(rep.q.w()) << "," << num(rep.q.x()) << ","
      << num(rep.q.y()) << "," << num(rep.q.z()) << "," << num(rep.yaw_deg) << ","
      << num(rep.pitch_deg) << "," << num(rep.roll_deg) << "," << num(u.sigma_position_mm.x())
      << "," << num(u.sigma_position_mm.y()) << "," << num(u.sigma_position_mm.z()) << ","
      << solver::to_string(u.status) << "\n";
  }
  out.commit();
  const solver::TrackerSummary& sum = tracker->summary();
  std::cerr << "ypsrig track: " << sum.flashes << " flashes, " << sum.updates << " updates, "
            << sum.gated_flashes << " gated flashes, " << sum.gated_readings << " gated readings, "
            << sum.coasted_flashes << " coasted, " << sum.lost << " lost, " << sum.init_failures
            << " failed static windows\n";
  return kExitPass;
}

}  // namespace

void add_track_command(CLI::App& app, int& exit_code) {
  auto o = std::make_shared<TrackCliOptions>();
  auto* cmd = app.add_subcommand(
      "track", "Track a moving sensor flash by flash (SCAAT extended Kalman filter)");
  cmd->footer(
      "Input CSV: t_s,led,u1..uN — one row per flash, t_s = mid-exposure time (s, finite, not\n"
      "  decreasing), led = an id of the LED file, u = pixels (nan or empty = not seen).\n"
      "Output CSV, one row per input row in the same order:\n"
      "  t_s,x,y,z,qw,qx,qy,qz,yaw_deg,pitch_deg,roll_deg,sx_mm,sy_mm,sz_mm,status\n"
      "  the pose after that flash (x,y,z mm world; q Hamilton R_world_body, qw >= 0;\n"
      "  R = Rz(yaw) Ry(pitch) Rx(roll), degrees) and the position sigmas (mm, 1 sigma).\n"
      "Status: acquiring (collecting the first window; numbers nan), init (the filter started\n"
      "  from a static solve over the window), tracking (every reading used), partly_gated\n"
      "  (some readings rejected by the innovation gate), gated (all rejected: prediction),\n"
      "  coasting (nothing seen: prediction), lost (the filter gave up and re-acquires; nan),\n"
      "  bad_input (never from this command: its input is checked first).");
  cmd->add_option("--calibration", o->calibration, "calibration file (from ypsrig calibrate)")
      ->required();
  cmd->add_option("--leds", o->leds, "LEDs CSV: led,X,Y,Z (world, mm)")->required();
  cmd->add_option("--observations", o->observations,
                  "observations CSV: t_s,led,u1..uN (pixels; nan/empty = not seen)")
      ->required();
  cmd->add_option("-o,--output", o->out, "CSV to write (default: stdout)");
  cmd->add_option("--motion", o->motion,
                  "motion model: ca = constant acceleration (default), cv = constant velocity")
      ->check(CLI::IsMember({"ca", "cv"}));
  cmd->add_option("--q-accel", o->tracker.q_accel_mm2_s3,
                  "cv process noise: white acceleration density (mm^2/s^3)")
      ->capture_default_str();
  cmd->add_option("--q-jerk", o->tracker.q_jerk_mm2_s5,
                  "ca process noise: white jerk density (mm^2/s^5)")
      ->capture_default_str();
  cmd->add_option("--q-angular", o->tracker.q_angular_rad2_s3,
                  "process noise: white angular acceleration density (rad^2/s^3)")
      ->capture_default_str();
  cmd->add_option("--init-flashes", o->tracker.init_flashes,
                  "flashes of the static window that starts the filter")
      ->capture_default_str();
  cmd->add_option("--gate-probability", o->tracker.gate_probability,
                  "innovation gate: chi-square probability (0..1)")
      ->capture_default_str();
  cmd->add_flag("--refine-leds", o->tracker.refine_leds,
                "refine the LED positions on line (SCAAT autocalibration)");
  cmd->add_option("--led-sigma-mm", o->tracker.led_sigma_mm,
                  "with --refine-leds: prior sigma of each surveyed LED coordinate (mm)")
      ->capture_default_str();
  cmd->callback([o, &exit_code] {
    std::string why;
    if (!o->tracker.IsValid(&why)) throw CLI::ValidationError("track", why);
    exit_code = guarded([&] { return run_track(*o); });
  });
}

}  // namespace ypsrig::cli
