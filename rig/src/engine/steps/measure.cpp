// measure: steps 5 and 6 of the measurement path at every pose of the plan
// (measurement_path.hpp): each LED reconstructed, the pose solved, both
// compared with the ground truth; repeatability over the repeats.
#include <fmt/format.h>
#include <Eigen/Geometry>
#include <cmath>

#include "../executor_support.hpp"
#include "ypsrig/solver/reconstruction.hpp"

namespace ypsrig::rig::engine {

using namespace detail;
using procedure::Metric;

namespace {

solver::LengthUncertainty in_degrees(solver::LengthUncertainty u) {
  const double k = 180.0 / M_PI;
  u.standard *= k;
  u.expanded *= k;
  for (auto& b : u.budget) b.standard *= k;
  return u;
}

}  // namespace

Result<std::vector<double>> HardwareExecutor::measure(StepContext& ctx,
                                                      const procedure::MeasureStep& m) {
  // Soft limits and visibility were checked before the run; the plan expands
  // the same way here (it is deterministic).
  const auto plan = procedure::expand(m.poses, envelope(), 0);
  for (const auto& p : plan)
    for (const auto& r : registered_)
      if (p.target == r)
        return fail(
            Error{ErrorCode::kInvalidArgument,
                  "a pose of the registration or calibration set cannot evaluate accuracy (" +
                      p.where.str() + ")",
                  false, "", ctx.step.name});
  Samples s;
  auto at_pose = [&](Acquired& a, PoseVisit& v) -> Result<void> {
    const solver::Rigid& T_true = a.T_model;
    auto& rec = a.record;
    // 5. Reconstruct each LED; 6. compare with the ground truth.
    const auto reference = reference_contributions(model_, a.actual);
    solver::PoseOptions po;
    for (std::size_t k = 0; k < a.obs.size(); ++k) {
      if (!a.complete[k]) continue;
      const auto rc = solver::reconstruct(model_.sensor, a.obs[k].y_mm);
      if (rc.status != solver::ReconstructionStatus::kOk) continue;
      const solver::Vec3 truth_body = T_true.R.transpose() * (a.obs[k].p_world_mm - T_true.t);
      const solver::Vec3 d = rc.p_body - truth_body;
      s.add(Metric::kPointError, d.norm(),
            point_uncertainty(model_, reference, T_true, a.obs[k], rc.p_body, a.leds[k],
                              po.sigma_y_mm));
      s.add(Metric::kPointErrorX, std::abs(d.x()));
      s.add(Metric::kPointErrorY, std::abs(d.y()));
      s.add(Metric::kPointErrorZ, std::abs(d.z()));
      if (m.repeat >= 2) s.led_points[{v.plan_index, int(a.leds[k])}].add(rc.p_body);
    }
    s.add(Metric::kLedsSeen, a.seen);
    // 5. The pose, directly from the image readings; the stage's nominal
    // pose is the starting point (a real rig knows it too).
    po.initial_T_world_body = T_true;
    const auto pose = solver::solve_pose_direct(model_.sensor, a.obs, po);
    rec.status = solver::to_string(pose.status);
    if (pose.status != solver::PoseStatus::kOk)
      if (auto j = ctx.log(LogLevel::kWarning, fmt::format("pose {}: not solved ({}; {} LEDs seen)",
                                                           v.index, rec.status, a.seen));
          !j)
        return fail(j.error());
    if (pose.status == solver::PoseStatus::kOk) {
      rec.solved = pose_values(pose.T_world_body);
      s.add(Metric::kValidPoses, 1);
      const auto u = pose_uncertainty(model_, reference, pose, a.obs, a.leds, po.sigma_y_mm);
      rec.position_uncertainty_mm = u.position_mm.expanded;
      rec.attitude_uncertainty_rad = u.attitude_rad.expanded;
      v.position_error_mm = (pose.T_world_body.t - T_true.t).norm();
      v.attitude_error_deg =
          Eigen::AngleAxisd(pose.T_world_body.R.transpose() * T_true.R).angle() * 180.0 / M_PI;
      s.add(Metric::kPositionError, *v.position_error_mm, u.position_mm);
      s.add(Metric::kAttitudeError, *v.attitude_error_deg, in_degrees(u.attitude_rad));
      s.add(Metric::kImageRms, pose.rms_px);
      if (m.repeat >= 2) {
        s.positions[v.plan_index].add(pose.T_world_body.t);
        auto& e = s.errors[v.plan_index];
        e.position.add(pose.T_world_body.t - T_true.t);
        e.attitude.add(solver::rotation_vector(T_true.R.transpose() * pose.T_world_body.R));
        const solver::Mat6 noise = image_noise_covariance(model_, pose, po.sigma_y_mm);
        e.attitude_noise += noise.topLeftCorner<3, 3>().trace();
        e.position_noise += noise.bottomRightCorner<3, 3>().trace();
      }
    }
    return {};
  };
  if (auto r = visit_poses(ctx, plan, m.poses.as_written, m.repeat, m.keep_raw_lines, at_pose); !r)
    return fail(r.error());
  s.finish_repeatability();
  ctx.uncertainties = s.uncertainties(m.measurements);
  return s.values(m.measurements);
}

}  // namespace ypsrig::rig::engine
