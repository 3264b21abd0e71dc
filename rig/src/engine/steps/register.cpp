// register: X (mount) and Y (base) from the solved sensor poses of the plan
// (solver/registration.hpp), for the rest of the run.
#include <fmt/format.h>

#include "../executor_support.hpp"
#include "ypsrig/rig/journal/run_models.hpp"
#include "ypsrig/solver/registration.hpp"

namespace ypsrig::rig::engine {

using namespace detail;
using procedure::Metric;

Result<std::vector<double>> HardwareExecutor::register_xy(StepContext& ctx,
                                                          const procedure::RegisterStep& r) {
  const auto plan = procedure::expand(r.poses, envelope(), 0);
  std::vector<solver::Rigid> K, S;
  Samples s;
  auto at_pose = [&](Acquired& a, PoseVisit&) -> Result<void> {
    auto& rec = a.record;
    solver::PoseOptions po;
    po.initial_T_world_body = a.T_model;
    const auto pose = solver::solve_pose_direct(model_.sensor, a.obs, po);
    rec.status = solver::to_string(pose.status);
    if (pose.status == solver::PoseStatus::kOk) {
      rec.solved = pose_values(pose.T_world_body);
      K.push_back(model_.kinematics.T_base_flange(a.actual));
      S.push_back(pose.T_world_body);
      s.add(Metric::kValidPoses, 1);
    }
    return {};
  };
  if (auto v = visit_poses(ctx, plan, r.poses.as_written, 1, false, at_pose); !v)
    return fail(v.error());
  if (S.size() < 3)
    return fail(Error{ErrorCode::kIllConditioned,
                      fmt::format("registration needs >= 3 solved poses, got {}", S.size()), false,
                      "", ctx.step.name});
  const double span_deg = solver::rad2deg(solver::rotation_span_rad(K));
  if (span_deg < r.min_rotation_deg)
    return fail(Error{ErrorCode::kInvalidArgument,
                      fmt::format("the registration poses span {:.1f} deg of rotation, "
                                  "min_rotation_deg is {:g}",
                                  span_deg, r.min_rotation_deg),
                      false, "", ctx.step.name});

  const auto fit = solver::register_mount_base(K, S, model_.T_flange_body, model_.T_world_base);
  if (!fit.summary.usable)
    return fail(Error{fit.summary.termination == solver::RegistrationTermination::kConverged
                          ? ErrorCode::kIllConditioned
                          : ErrorCode::kNotConverged,
                      fmt::format("the X/Y registration is not usable ({}): {}",
                                  solver::to_string(fit.summary.termination), fit.summary.message),
                      false, "", ctx.step.name});
  const solver::Rigid& X = fit.T_flange_body;
  const solver::Rigid& Y = fit.T_world_base;
  const double rms = fit.summary.rms_position_mm;
  s.add(Metric::kRegistrationRms, rms);
  model_.T_flange_body = X;
  model_.T_world_base = Y;
  model_.registration_covariance = fit.covariance;
  for (const auto& p : plan) registered_.push_back(p.target);
  // What the following poses are measured with, from here on.
  if (ctx.journal) {
    if (auto j = ctx.journal->add_placement(
            ctx.run, journal::placement_record("register", ctx.step.name, ctx.attempt, X, Y, rms));
        !j)
      return fail(j.error());
    if (auto j =
            ctx.log(LogLevel::kInfo, fmt::format("registered X and Y from {} poses: rms {:.4f} mm, "
                                                 "mount t = [{:.3f}, {:.3f}, {:.3f}] mm",
                                                 S.size(), rms, X.t.x(), X.t.y(), X.t.z()));
        !j)
      return fail(j.error());
  }
  return s.values(r.measurements);
}

}  // namespace ypsrig::rig::engine
