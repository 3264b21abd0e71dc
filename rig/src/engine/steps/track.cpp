// track: the sensor in motion. The stage follows the step's path (its
// contouring mode) while the LEDs flash one per exposure at the step's rate;
// every flash updates the SCAAT filter (solver/tracking.hpp) and is compared
// with the stage's truth at its mid-exposure time.
//
// Per flash, in this order: the next LED in turn of those the model predicts
// visible by every unit at the path's pose of that moment is lit, one line
// set is captured, the LED goes off; the line images are found against the
// dark set taken at the path's start; the filter takes the flash at its
// mid-exposure time t = timestamp - integration / 2 (the board's stamp); the
// pose is then available (latency = clock now - t); the stage is polled.
// The truth at t is the polled axis positions interpolated linearly between
// the polls around it (one per flash: a 10 ms spacing at 100 mm/s^2 is off
// by ~1 µm), through Y · K(q) · X of the model. Errors count from settle_s
// after the path's start, for flashes with an estimate.
//
// timestamp_offset_ms: if the flashes' stamps are late by d, the pose the
// filter reports for time t is the true pose of t - d, so the error is about
// -d · (v, w), the truth's linear and angular velocity. d is fitted by
// weighted least squares over consecutive flash pairs after settle_s (the
// pair's mean error against the truth's velocity between the two), each
// error component weighted by the filter's variance of it (its pose
// covariance's position and attitude blocks, trace / 3). A filter's own lag
// shows as an offset too; on the sim rig it is below 0.2 ms (the tests).
//
// Every flash is written as a row of `<step>-<attempt>.track.csv` in the
// run's output directory (attached to the run): the flash, the pose and its
// sigmas (the `ypsrig track` columns), the truth, the errors and the latency.
#include <fmt/format.h>
#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "../executor_support.hpp"
#include "ypsrig/rig/config/csv.hpp"
#include "ypsrig/solver/fov.hpp"
#include "ypsrig/solver/tracking.hpp"

namespace ypsrig::rig::engine {

using namespace detail;
using procedure::Metric;

namespace {

// A flash count a track step may take (memory of the filter is O(1); the
// CSV row is ~300 bytes): 10 minutes at 1.6 kHz.
constexpr double kMaxTrackFlashes = 1'000'000;

struct Poll {
  double t_s = 0;
  drivers::StagePose q;
};

drivers::StagePose interpolate(const Poll& a, const Poll& b, double t) {
  if (!(b.t_s > a.t_s)) return b.q;
  const double w = (t - a.t_s) / (b.t_s - a.t_s);
  drivers::StagePose q;
  for (drivers::AxisKind ax : drivers::kAllAxes) q[ax] = a.q[ax] + w * (b.q[ax] - a.q[ax]);
  return q;
}

double seconds_of(Nanoseconds t) {
  return std::chrono::duration<double>(t).count();
}

}  // namespace

Result<std::vector<double>> HardwareExecutor::track(StepContext& ctx,
                                                    const procedure::TrackStep& t) {
  const drivers::StageTrajectory path = procedure::sample_path(t.path);
  const std::size_t units = model_.sensor.size();
  const double frame_s = seconds_of(Nanoseconds(dev_.ccd.integration_time()) + model_.readout);
  const double period_s = 1.0 / t.flash_rate_hz;
  auto refuse = [&](std::string why) {
    return fail(Error{ErrorCode::kInvalidArgument, std::move(why), false, "", ctx.step.name});
  };
  if (frame_s > period_s)
    return refuse(fmt::format(
        "flash_rate_hz {:g} is faster than the board can capture: one line set takes {:.3f} ms "
        "(integration + readout), at most {:.1f} Hz",
        t.flash_rate_hz, frame_s * 1e3, 1.0 / frame_s));
  if (path.duration_s() * t.flash_rate_hz > kMaxTrackFlashes)
    return refuse(fmt::format("{:.0f} flashes ({:g} s at {:g} Hz); at most {:.0f} per track step",
                              path.duration_s() * t.flash_rate_hz, path.duration_s(),
                              t.flash_rate_hz, kMaxTrackFlashes));
  solver::TrackerOptions to;
  to.sigma_y_mm = solver::PoseOptions{}.sigma_y_mm;
  // A stage's path starts from rest: the filter's defaults allow a sensor
  // carried by hand (50 mm, 1 m/s), whose first prediction at a 50 Hz rate
  // already exceeds the 50 mm loss threshold. A stage moves at most a few
  // 100 mm/s and its window's motion stays within millimetres.
  to.init_sigma_position_mm = 10;
  to.init_sigma_velocity_mm_s = 300;
  const procedure::TrackFilter& tf = t.filter;
  if (tf.constant_velocity)
    to.motion = *tf.constant_velocity ? solver::MotionModel::kConstantVelocity
                                      : solver::MotionModel::kConstantAcceleration;
  if (tf.q_accel_mm2_s3) to.q_accel_mm2_s3 = *tf.q_accel_mm2_s3;
  if (tf.q_jerk_mm2_s5) to.q_jerk_mm2_s5 = *tf.q_jerk_mm2_s5;
  if (tf.q_angular_rad2_s3) to.q_angular_rad2_s3 = *tf.q_angular_rad2_s3;
  if (tf.gate_probability) to.gate_probability = *tf.gate_probability;
  to.refine_leds = tf.refine_leds;
  auto tracker = solver::ScaatTracker::create(model_.sensor, model_.leds_world_mm, to);
  if (!tracker) return refuse(tracker.error().message);

  // To the path's start, at rest; the dark set there.
  if (auto r = rest_after_stop(ctx); !r) return fail(r.error());
  ctx.activity(ActivityKind::kMoving);
  last_target_ = path.knots.back().q;
  if (auto r = dev_.stage.move_to(path.knots.front().q); !r)
    return fail(with_step(r.error(), ctx.step.name));
  auto st = drivers::wait_until_settled(dev_.stage, dev_.clock, opt_.settle_timeout, kSettlePoll,
                                        [&ctx] { return ctx.interruption(); });
  if (!st) return fail(with_step(st.error(), ctx.step.name));
  auto dark = capture_dark(ctx, dev_, opt_);
  if (!dark) return fail(dark.error());

  // The per-flash file.
  namespace fs = std::filesystem;
  const std::string csv_name = fmt::format("{}-{}.track.csv", ctx.step.name, ctx.attempt);
  const fs::path csv_path =
      opt_.output_dir.empty() ? fs::path(csv_name) : fs::path(opt_.output_dir) / csv_name;
  std::ofstream csv(csv_path);
  if (!csv)
    return fail(
        Error{ErrorCode::kIo, "cannot write " + csv_path.string(), false, "", ctx.step.name});
  csv << "t_s,led";
  for (std::size_t u = 0; u < units; ++u) csv << ",u" << (u + 1);
  csv << ",x,y,z,qw,qx,qy,qz,yaw_deg,pitch_deg,roll_deg,sx_mm,sy_mm,sz_mm,status,"
         "true_x,true_y,true_z,position_error_mm,attitude_error_deg,latency_ms\n";

  ctx.activity(ActivityKind::kMoving);
  if (auto r = dev_.stage.follow(path); !r) return fail(with_step(r.error(), ctx.step.name));
  const Nanoseconds t0 = dev_.clock.now();
  Poll last{seconds_of(t0), st->actual};
  Samples s;
  solver::LineScratch scratch(dev_.ccd.geometry());
  std::size_t turn = 0;  // round-robin position over the LEDs
  // The previous flash's truth and error, for the timestamp offset fit.
  struct Prev {
    double t_s;
    solver::Rigid truth;
    solver::Vec3 e_pos, e_rot;  // mm; rad, world rotation vector of R_est R_true^T
    double w_pos, w_rot;        // 1 / variance
  };
  std::optional<Prev> prev;
  double offset_num = 0, offset_den = 0;
  std::int64_t flashes = 0, rejected = 0;
  int logged_losses = 0;
  const std::vector<std::string>& names = dev_.leds.led_names();
  const double period_ns = period_s * 1e9;
  for (;;) {
    if (auto e = ctx.interruption()) return fail(std::move(*e));
    // The next flash on the rate's grid from the path's start; a flash that
    // could not keep the grid (a retried capture) moves to the next slot.
    const double now_ns = double((dev_.clock.now() - t0).count());
    const auto slot = static_cast<std::int64_t>(std::ceil(now_ns / period_ns - 1e-9));
    const double slot_s = double(slot) * period_s;
    if (slot_s + frame_s > path.duration_s()) break;
    dev_.clock.sleep_for(Nanoseconds(std::llround(slot_s * 1e9 - now_ns)));
    // The LED: the next in turn that every unit should see at the path's pose now.
    const double tp = std::min(slot_s, path.duration_s());
    const auto kn = std::min(path.knots.size() - 1,
                             static_cast<std::size_t>(tp / procedure::kTrackKnotSeconds));
    const auto visible = solver::visible_leds(model_.sensor, model_.T_world_body(path.knots[kn].q),
                                              model_.leds_world_mm);
    std::optional<std::size_t> led;
    for (std::size_t k = 0; k < model_.leds_world_mm.size() && !visible.empty(); ++k) {
      const std::size_t cand = (turn + k) % model_.leds_world_mm.size();
      if (std::find(visible.begin(), visible.end(), cand) != visible.end()) {
        led = cand;
        turn = cand + 1;
        break;
      }
    }
    solver::Flash f;
    f.y_mm.assign(units, std::nullopt);
    std::optional<Flash> shot;
    if (led) {
      auto fl = flash_and_find(ctx, dev_, opt_, *led, *dark, units, scratch);
      if (!fl) return fail(fl.error());
      shot = std::move(*fl);
      f.led = *led;
      f.t_s = seconds_of(shot->set.timestamp - t0) - 0.5 * seconds_of(shot->set.integration);
      for (std::size_t u = 0; u < shot->peaks.size(); ++u)
        if (shot->peaks[u].status == solver::PeakStatus::kOk)
          f.y_mm[u] = dev_.ccd.geometry().y_from_u(shot->peaks[u].u_px);
    } else {
      f.t_s = slot_s;  // nothing to flash: the filter coasts
    }
    const solver::TrackUpdate up = tracker->update(f);
    // Why the filter gave up (or failed to start), logged for the first few.
    if ((up.status == solver::TrackStatus::kLost || !up.message.empty()) && logged_losses < 10) {
      ++logged_losses;
      if (auto j =
              ctx.log(LogLevel::kWarning, fmt::format("track: flash at {:.4f} s: {} ({})", f.t_s,
                                                      solver::to_string(up.status), up.message));
          !j)
        return fail(j.error());
    }
    const double latency_ms = (seconds_of(dev_.clock.now() - t0) - f.t_s) * 1e3;
    ++flashes;
    if (up.status != solver::TrackStatus::kTracking && up.status != solver::TrackStatus::kInit)
      ++rejected;
    auto polled = dev_.stage.poll();
    if (!polled) return fail(with_step(polled.error(), ctx.step.name));
    const Poll now{seconds_of(dev_.clock.now()), polled->actual};
    const solver::Rigid T_true =
        model_.T_world_body(interpolate(last, now, seconds_of(t0) + f.t_s));
    last = now;

    double pos_err = kNaN, att_err = kNaN;
    const bool est = solver::has_estimate(up.status);
    if (est) {
      pos_err = (up.T_world_body.t - T_true.t).norm();
      att_err = Eigen::AngleAxisd(up.T_world_body.R.transpose() * T_true.R).angle() * 180.0 / M_PI;
    }
    if (est && f.t_s >= t.settle_s) {
      const Eigen::AngleAxisd rot(up.T_world_body.R * T_true.R.transpose());
      const double var_rot = up.pose_covariance.topLeftCorner<3, 3>().trace() / 3;
      const double var_pos = up.pose_covariance.bottomRightCorner<3, 3>().trace() / 3;
      const Prev cur{f.t_s,
                     T_true,
                     up.T_world_body.t - T_true.t,
                     rot.angle() * rot.axis(),
                     var_pos > 0 ? 1 / var_pos : 0,
                     var_rot > 0 ? 1 / var_rot : 0};
      if (prev && cur.t_s > prev->t_s) {
        const double dt = cur.t_s - prev->t_s;
        const solver::Vec3 v = (cur.truth.t - prev->truth.t) / dt;
        const Eigen::AngleAxisd dr(cur.truth.R * prev->truth.R.transpose());
        const solver::Vec3 w = dr.angle() * dr.axis() / dt;
        const double wp = 0.5 * (cur.w_pos + prev->w_pos), wr = 0.5 * (cur.w_rot + prev->w_rot);
        const solver::Vec3 ep = 0.5 * (cur.e_pos + prev->e_pos),
                           er = 0.5 * (cur.e_rot + prev->e_rot);
        offset_num += -(wp * ep.dot(v) + wr * er.dot(w));
        offset_den += wp * v.squaredNorm() + wr * w.squaredNorm();
      }
      prev = cur;
    } else {
      prev.reset();
    }
    if (f.t_s >= t.settle_s) {
      if (est) {
        s.add(Metric::kDynamicPositionError, pos_err);
        s.add(Metric::kDynamicAttitudeError, att_err);
      }
      if (led) s.add(Metric::kLatency, latency_ms);
    }
    const solver::PoseReport rep = solver::report_pose(up.T_world_body);
    auto num = [&](double v) { return csv_number(est ? v : kNaN); };
    // The LED by its name in the rig (the LED file's `led` column), so the
    // file's first columns are `ypsrig track` observations.
    csv << csv_number(f.t_s) << ","
        << (!led                  ? std::string("nan")
            : *led < names.size() ? names[*led]
                                  : std::to_string(*led));
    for (std::size_t u = 0; u < units; ++u)
      csv << ","
          << csv_number(shot && u < shot->peaks.size() &&
                                shot->peaks[u].status == solver::PeakStatus::kOk
                            ? shot->peaks[u].u_px
                            : kNaN);
    csv << "," << num(rep.xyz_mm.x()) << "," << num(rep.xyz_mm.y()) << "," << num(rep.xyz_mm.z())
        << "," << num(rep.q.w()) << "," << num(rep.q.x()) << "," << num(rep.q.y()) << ","
        << num(rep.q.z()) << "," << num(rep.yaw_deg) << "," << num(rep.pitch_deg) << ","
        << num(rep.roll_deg) << "," << num(up.sigma_position_mm.x()) << ","
        << num(up.sigma_position_mm.y()) << "," << num(up.sigma_position_mm.z()) << ","
        << solver::to_string(up.status) << "," << csv_number(T_true.t.x()) << ","
        << csv_number(T_true.t.y()) << "," << csv_number(T_true.t.z()) << "," << csv_number(pos_err)
        << "," << csv_number(att_err) << "," << csv_number(led ? latency_ms : kNaN) << "\n";
  }
  s.add(Metric::kTrackRejected, double(rejected));
  if (offset_den > 0) s.add(Metric::kTimestampOffset, offset_num / offset_den * 1e3);
  auto end = drivers::wait_until_settled(dev_.stage, dev_.clock, opt_.settle_timeout, kSettlePoll,
                                         [&ctx] { return ctx.interruption(); });
  if (!end) return fail(with_step(end.error(), ctx.step.name));
  csv.close();
  if (!csv)
    return fail(
        Error{ErrorCode::kIo, "cannot write " + csv_path.string(), false, "", ctx.step.name});

  const solver::TrackerSummary& sum = tracker->summary();
  const auto pos = s.by_metric.find(Metric::kDynamicPositionError);
  const auto lat = s.by_metric.find(Metric::kLatency);
  if (auto j = ctx.log(
          LogLevel::kInfo,
          fmt::format(
              "track: {} flashes in {:.2f} s ({} updates, {} gated flashes, {} gated "
              "readings, {} coasted, {} lost, {} bad input); after {:g} s: position "
              "error RMS {:.3f} mm, latency p95 {:.2f} ms, timestamp offset {:.3f} ms; flashes in "
              "{}",
              flashes, path.duration_s(), sum.updates, sum.gated_flashes, sum.gated_readings,
              sum.coasted_flashes, sum.lost, sum.bad_input, t.settle_s,
              pos == s.by_metric.end() ? kNaN : pos->second.value(procedure::Statistic::kRms),
              lat == s.by_metric.end() ? kNaN : lat->second.value(procedure::Statistic::kP95),
              offset_den > 0 ? offset_num / offset_den * 1e3 : kNaN, csv_path.string()));
      !j)
    return fail(j.error());
  if (ctx.journal)
    if (auto r = ctx.journal->add_attachment(
            ctx.run, journal::file_attachment(csv_name, csv_path.string(), "text/csv"));
        !r)
      return fail(r.error());
  return s.values(t.measurements);
}

}  // namespace ypsrig::rig::engine
