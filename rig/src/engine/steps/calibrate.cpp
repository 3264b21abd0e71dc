// calibrate: every unit's reading of every LED at every pose is a
// calibration point (body coordinates from the stage); X and Y jointly when
// the plan has rotation diversity (measurement_path.hpp).
#include <filesystem>

#include "../executor_support.hpp"
#include "ypsrig/foundation/utc.hpp"
#include "ypsrig/rig/config/calibration_file.hpp"
#include "ypsrig/rig/config/csv.hpp"
#include "ypsrig/rig/journal/run_models.hpp"
#include "ypsrig/solver/registration.hpp"

#include <fmt/format.h>

namespace ypsrig::rig::engine {

using namespace detail;
using procedure::Metric;

namespace {

solver::UnitModelKind to_kind(procedure::CalibrationModel m) {
  switch (m) {
    case procedure::CalibrationModel::kDlt7:
      return solver::UnitModelKind::kDlt7;
    case procedure::CalibrationModel::kLcoef4:
      return solver::UnitModelKind::kLcoef4;
    case procedure::CalibrationModel::kPhysical:
      break;
  }
  return solver::UnitModelKind::kPhysical;
}

}  // namespace

Result<std::vector<double>> HardwareExecutor::calibrate(StepContext& ctx,
                                                        const procedure::CalibrateStep& c) {
  const auto plan = procedure::expand(c.poses, envelope(), 0);
  struct PoseData {
    solver::Rigid K;  // T_base_flange(q_actual)
    std::vector<solver::LedObservation> obs;
  };
  std::vector<PoseData> data;
  auto at_pose = [&](Acquired& a, PoseVisit&) -> Result<void> {
    a.record.status = "calibration";
    data.push_back({model_.kinematics.T_base_flange(a.actual), std::move(a.obs)});
    return {};
  };
  if (auto v = visit_poses(ctx, plan, c.poses.as_written, 1, false, at_pose); !v)
    return fail(v.error());
  std::vector<solver::Rigid> flange;
  for (const auto& d : data) flange.push_back(d.K);
  const double diversity = solver::rotation_span_rad(flange);
  const bool joint = data.size() >= 3 && diversity * 180.0 / M_PI >= kJointMinRotationDeg;

  const solver::Sensor& start =
      model_.nominal_sensor.units.empty() ? model_.sensor : model_.nominal_sensor;
  const solver::Rigid X0 = model_.T_flange_body, Y0 = model_.T_world_base;
  solver::Rigid X = X0, Y = Y0;
  std::optional<solver::SensorCalibration> cal;
  std::optional<solver::Mat12> joint_covariance;
  int iterations = 0;
  for (int it = 0; it < (joint ? kJointIterations : 1); ++it) {
    if (auto e = ctx.interruption()) return fail(*e);
    std::vector<solver::CalibrationPoint> points;
    for (const auto& d : data) {
      const solver::Rigid T = Y * d.K * X;  // T_world_body
      for (const auto& o : d.obs)
        points.push_back({T.R.transpose() * (o.p_world_mm - T.t), o.y_mm});
    }
    auto r = solver::calibrate_sensor(start, points, to_kind(c.model));
    if (!r) return fail(with_step(r.error(), ctx.step.name));
    cal = std::move(*r);
    ++iterations;
    if (!joint || it + 1 == kJointIterations) break;
    // X/Y with the calibrated sensor, from the same readings.
    std::vector<solver::Rigid> K, S;
    for (const auto& d : data) {
      solver::PoseOptions po;
      po.initial_T_world_body = Y * d.K * X;
      const auto pose = solver::solve_pose_direct(cal->sensor, d.obs, po);
      if (pose.status != solver::PoseStatus::kOk) continue;
      K.push_back(d.K);
      S.push_back(pose.T_world_body);
    }
    if (S.size() < 3) break;
    const auto fit = solver::register_mount_base(K, S, X0, Y0);
    if (!fit.summary.usable) {
      if (auto j = ctx.log(LogLevel::kWarning,
                           "joint X/Y estimate stopped: the fit is not usable (" +
                               std::string(solver::to_string(fit.summary.termination)) +
                               "): " + fit.summary.message);
          !j)
        return fail(j.error());
      break;
    }
    X = fit.T_flange_body;
    Y = fit.T_world_base;
    joint_covariance = fit.covariance;
  }

  Samples s;
  double worst = 0;
  for (const auto& u : cal->units) worst = std::max(worst, u.rms_px);
  s.add(Metric::kCalibrationRms, worst);
  for (std::size_t i = 0; i < data.size(); ++i) s.add(Metric::kValidPoses, 1);

  CalibrationOutcome outcome{ctx.step.name, *cal, X, Y, joint, iterations, ""};
  if (!c.output.empty()) {
    namespace fs = std::filesystem;
    const fs::path path = fs::path(c.output).is_absolute() || opt_.output_dir.empty()
                              ? fs::path(c.output)
                              : fs::path(opt_.output_dir) / c.output;
    try {
      const auto file = make_calibration_file(
          *cal,
          opt_.source.empty() ? "step " + ctx.step.name : opt_.source + " step " + ctx.step.name,
          "", ypsrig::utc_now());
      AtomicOutput out(path.string());
      write_calibration_file(out.stream(), file);
      out.commit();
    } catch (const std::exception& e) {
      return fail(Error{ErrorCode::kIo,
                        std::string("cannot write the calibration file: ") + e.what(), false, "",
                        ctx.step.name});
    }
    outcome.written = path.string();
  }
  model_.sensor = cal->sensor;
  model_.calibration_covariance.clear();
  for (const auto& u : cal->units) model_.calibration_covariance.push_back(u.covariance);
  model_.T_flange_body = X;
  model_.T_world_base = Y;
  model_.registration_covariance = joint_covariance;
  for (const auto& p : plan) registered_.push_back(p.target);
  // The calibrated sensor (and X/Y) measure every pose from here on.
  if (ctx.journal) {
    auto rec = journal::calibrate_step_record(*cal, ctx.step.name, ctx.attempt, joint,
                                              outcome.written, ypsrig::utc_now());
    if (auto j = ctx.journal->add_sensor_model(ctx.run, rec); !j) return fail(j.error());
    if (auto j = ctx.journal->add_placement(
            ctx.run,
            journal::placement_record("calibrate", ctx.step.name, ctx.attempt, X, Y, kNaN));
        !j)
      return fail(j.error());
    if (auto j = ctx.log(cal->design.verdict == solver::DesignVerdict::kOk ? LogLevel::kInfo
                                                                           : LogLevel::kWarning,
                         fmt::format("calibrated {} from {} points (worst unit rms {:.4f} px, "
                                     "design {}{}){}",
                                     solver::to_string(cal->kind), cal->points, worst,
                                     solver::to_string(cal->design.verdict),
                                     cal->design.message.empty() ? "" : ": " + cal->design.message,
                                     joint ? "; X and Y estimated jointly" : ""));
        !j)
      return fail(j.error());
  }
  calibration_ = std::move(outcome);
  return s.values(c.measurements);
}

}  // namespace ypsrig::rig::engine
