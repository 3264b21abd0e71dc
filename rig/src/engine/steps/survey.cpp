// survey: the ceiling LEDs re-surveyed with the golden sensor from its
// readings at known stage poses (solver/led_survey.hpp), jointly with Y and
// (solve_mount) X, for the rest of the run (measurement_path.hpp).
#include <algorithm>
#include <cmath>
#include <filesystem>

#include <fmt/format.h>

#include "../executor_support.hpp"
#include "ypsrig/rig/config/csv.hpp"
#include "ypsrig/solver/led_survey.hpp"

namespace ypsrig::rig::engine {

using namespace detail;
using procedure::Metric;

namespace {

// The survey's standard uncertainty of LED `j` (mm, per axis).
double prior_sigma_mm(const RigModel& m, std::size_t j) {
  if (j < m.led_survey_mm.size() && m.led_survey_mm[j] > 0) return m.led_survey_mm[j];
  if (m.uncertainty.led_survey_mm > 0) return m.uncertainty.led_survey_mm;
  return kSurveyDefaultSigmaMm;
}

}  // namespace

Result<std::vector<double>> HardwareExecutor::survey(StepContext& ctx,
                                                     const procedure::SurveyStep& v) {
  const auto plan = procedure::expand(v.poses, envelope(), 0);
  const std::size_t n = model_.leds_world_mm.size();
  const std::size_t units = model_.sensor.size();
  std::vector<solver::LedSurveyPose> poses;
  auto at_pose = [&](Acquired& a, PoseVisit&) -> Result<void> {
    a.record.status = "survey";
    solver::LedSurveyPose p;
    p.T_base_flange = model_.kinematics.T_base_flange(a.actual);
    p.y_mm.resize(n);
    for (std::size_t k = 0; k < a.obs.size(); ++k) {
      auto y = a.obs[k].y_mm;
      y.resize(units);
      p.y_mm.at(a.leds[k]) = std::move(y);
    }
    poses.push_back(std::move(p));
    return {};
  };
  if (auto r = visit_poses(ctx, plan, v.poses.as_written, 1, false, at_pose); !r)
    return fail(r.error());

  solver::LedSurveyPrior prior;
  prior.leds_world_mm = model_.leds_world_mm;
  for (std::size_t j = 0; j < n; ++j)
    prior.leds_sigma_mm.push_back(solver::Vec3::Constant(prior_sigma_mm(model_, j)));
  prior.T_world_base = {model_.T_world_base, kSurveyBaseSigmaRad, kSurveyBaseSigmaMm};
  prior.T_flange_body = {model_.T_flange_body, kSurveyMountSigmaRad, kSurveyMountSigmaMm};
  solver::LedSurveyOptions options;
  options.solve_mount = v.solve_mount;
  auto fit = solver::resurvey_leds(model_.sensor, poses, prior, options);
  if (!fit) return fail(with_step(fit.error(), ctx.step.name));
  const auto& sum = fit->summary;
  // LEDs out of the plan's view keep their survey (the step's policy, not the
  // solver's: a rig's outer LEDs may be out of reach); everything else that
  // makes the fit unusable ends the step.
  const bool partial = !sum.usable && sum.termination == solver::LedSurveyTermination::kConverged &&
                       sum.leds_kept_prior > 0 && sum.leds_resurveyed > 0 &&
                       sum.rms_px <= options.max_rms_ratio * options.sigma_px &&
                       fit->covariance.allFinite();
  if (!sum.usable && !partial)
    return fail(Error{
        sum.termination == solver::LedSurveyTermination::kConverged ? ErrorCode::kIllConditioned
                                                                    : ErrorCode::kNotConverged,
        fmt::format("the LED re-survey is not usable ({}; reading rms {:.3f} px, at most "
                    "{:.3f} px; {} LEDs re-surveyed): {}",
                    solver::to_string(sum.termination), sum.rms_px,
                    options.max_rms_ratio * options.sigma_px, sum.leds_resurveyed, sum.message),
        false, "", ctx.step.name});

  const auto& names = dev_.leds.led_names();
  auto name_of = [&](std::size_t j) {
    return j < names.size() ? names[j] : fmt::format("led{}", j);
  };
  if (partial) {
    std::string kept;
    for (std::size_t j = 0; j < n; ++j)
      if (!fit->leds[j].resurveyed)
        kept += (kept.empty() ? "" : ", ") + name_of(j) +
                fmt::format(" ({} poses)", fit->leds[j].poses_seen);
    if (auto j = ctx.log(LogLevel::kWarning,
                         fmt::format("{} LEDs seen from fewer than {} poses keep their survey: {}",
                                     sum.leds_kept_prior, options.min_poses_per_led, kept));
        !j)
      return fail(j.error());
  }

  Samples s;
  s.add(Metric::kSurveyRms, sum.rms_px);
  s.add(Metric::kLedsResurveyed, sum.leds_resurveyed);
  double max_shift = 0;
  for (std::size_t j = 0; j < n; ++j) {
    const double shift = (fit->leds[j].p_world_mm - model_.leds_world_mm[j]).norm();
    s.add(Metric::kLedShift, shift);
    max_shift = std::max(max_shift, shift);
  }
  // One u_mm per LED (the rig file's), its largest axis, relative to the other
  // LEDs: what a run that registers Y is left with (led_shape_sigma_mm).
  const std::vector<double> sigma = solver::led_shape_sigma_mm(*fit);

  if (!v.output.empty()) {
    namespace fs = std::filesystem;
    const fs::path path =
        opt_.output_dir.empty() ? fs::path(v.output) : fs::path(opt_.output_dir) / v.output;
    try {
      AtomicOutput out(path.string());
      auto& os = out.stream();
      os << "led,X,Y,Z,u_mm\n";
      for (std::size_t j = 0; j < n; ++j) {
        const auto& p = fit->leds[j].p_world_mm;
        os << name_of(j) << ',' << csv_number(p.x()) << ',' << csv_number(p.y()) << ','
           << csv_number(p.z()) << ',' << csv_number(sigma[j]) << '\n';
      }
      out.commit();
    } catch (const std::exception& e) {
      return fail(Error{ErrorCode::kIo, std::string("cannot write the LED file: ") + e.what(),
                        false, "", ctx.step.name});
    }
    if (auto j = ctx.log(LogLevel::kInfo, "re-surveyed LEDs written to " + path.string()); !j)
      return fail(j.error());
  }

  for (std::size_t j = 0; j < n; ++j) model_.leds_world_mm[j] = fit->leds[j].p_world_mm;
  model_.led_survey_mm = sigma;
  model_.T_world_base = fit->T_world_base;
  model_.T_flange_body = fit->T_flange_body;
  // [X; Y] from the full covariance's [..., Y, X] (the LEDs' correlations with
  // them are dropped: the pose uncertainty takes the LEDs per LED).
  Eigen::Matrix<double, 12, 12> xy;
  const auto o = static_cast<Eigen::Index>(3 * n);
  const auto& C = fit->covariance;
  xy.block<6, 6>(0, 0) = C.block<6, 6>(o + 6, o + 6);
  xy.block<6, 6>(6, 6) = C.block<6, 6>(o, o);
  xy.block<6, 6>(0, 6) = C.block<6, 6>(o + 6, o);
  xy.block<6, 6>(6, 0) = C.block<6, 6>(o, o + 6);
  model_.registration_covariance = xy;
  for (const auto& p : plan) registered_.push_back(p.target);
  // What the following poses are measured with, from here on (rms: the fit's
  // is in pixels, not the mm of a placement's).
  if (ctx.journal)
    if (auto j = ctx.journal->add_placement(
            ctx.run, journal::placement_record("survey", ctx.step.name, ctx.attempt,
                                               fit->T_flange_body, fit->T_world_base, kNaN));
        !j)
      return fail(j.error());
  if (auto j = ctx.log(LogLevel::kInfo,
                       fmt::format("re-surveyed {} of {} LEDs from {} poses ({} readings): rms "
                                   "{:.4f} px, max shift {:.3f} mm, chi2/dof {:.2f}",
                                   sum.leds_resurveyed, n, sum.poses, sum.readings, sum.rms_px,
                                   max_shift, sum.chi2_per_dof));
      !j)
    return fail(j.error());
  return s.values(v.measurements);
}

}  // namespace ypsrig::rig::engine
