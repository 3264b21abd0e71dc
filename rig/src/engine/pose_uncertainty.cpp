// The uncertainty budget of one measured pose (RigModel::pose_uncertainty).
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "ypsrig/rig/engine/measurement_path.hpp"
#include "ypsrig/solver/reconstruction.hpp"

namespace ypsrig::rig::engine {

namespace {

using Vec = Eigen::VectorXd;

solver::Rigid exp_right(const solver::Rigid& T, const Eigen::Ref<const Vec>& d) {
  return {T.R * solver::rotation_from_vector(d.head<3>()), T.t + d.segment<3>(3)};
}

// Finite-difference steps: far above rounding (1e-16 of ~1e3 mm), far below
// the nonlinearity of the chain at the declared uncertainties.
constexpr double kStepMm = 1e-4;
constexpr double kStepRad = 1e-7;
// Readings needed before the residuals replace the assumed image noise: 6
// pose parameters plus 6 degrees of freedom (a variance estimate within ~60 %).
constexpr double kMinReadingsForScale = 12;

}  // namespace

double led_survey_sigma_mm(const RigModel& m, std::size_t led) {
  return led < m.led_survey_mm.size() ? m.led_survey_mm[led] : m.uncertainty.led_survey_mm;
}

std::vector<solver::PoseErrorContribution> reference_contributions(const RigModel& m,
                                                                   const drivers::StagePose& q) {
  std::vector<solver::PoseErrorContribution> c;
  // Stage: each axis' reported position and a small unmodelled flange
  // rotation: T = Y · K(q + dq) · Exp(dtheta) · X.
  {
    Vec p0 = Vec::Zero(9), sd = Vec::Zero(9), step(9);
    for (drivers::AxisKind a : drivers::kAllAxes) {
      const int i = drivers::index_of(a);
      sd[i] = m.uncertainty.stage_axis[a];
      step[i] = drivers::is_prismatic(a) ? kStepMm : kStepRad;
    }
    for (int i = 6; i < 9; ++i) {
      sd[i] = m.uncertainty.stage_angular_rad;
      step[i] = kStepRad;
    }
    auto T_of = [&](const Vec& p) {
      drivers::StagePose qp = q;
      for (drivers::AxisKind a : drivers::kAllAxes) qp[a] = q[a] + p[drivers::index_of(a)];
      const solver::Rigid K = m.kinematics.T_base_flange(qp);
      const solver::Rigid K_rot{K.R * solver::rotation_from_vector(p.tail<3>()), K.t};
      return m.T_world_base * K_rot * m.T_flange_body;
    };
    const Eigen::MatrixXd cov = sd.array().square().matrix().asDiagonal();
    c.push_back({"stage", solver::propagate_pose_covariance(T_of, p0, cov, step), false});
  }
  if (m.registration_covariance) {
    auto T_of = [&](const Vec& p) {
      return exp_right(m.T_world_base, p.tail<6>()) * m.kinematics.T_base_flange(q) *
             exp_right(m.T_flange_body, p.head<6>());
    };
    Vec step(12);
    step << kStepRad, kStepRad, kStepRad, kStepMm, kStepMm, kStepMm, kStepRad, kStepRad, kStepRad,
        kStepMm, kStepMm, kStepMm;
    c.push_back(
        {"registration",
         solver::propagate_pose_covariance(T_of, Vec::Zero(12), *m.registration_covariance, step),
         true});
  }
  for (const auto& x : m.uncertainty.extra) {
    solver::Mat6 cov = solver::Mat6::Zero();
    const double a2 = x.attitude_rad * x.attitude_rad, p2 = x.position_mm * x.position_mm;
    cov.diagonal() << a2, a2, a2, p2, p2, p2;
    c.push_back({x.source, cov, true});
  }
  return c;
}

// Image noise (Type A): the solve's covariance at the assumed sigma, rescaled
// to the scatter the residuals show, s^2 = n rms^2 / (n - 6) (a quieter line,
// a noisier one, or a model that fits worse); the assumed sigma when there
// are too few readings for an estimate.
solver::Mat6 image_noise_covariance(const RigModel& m, const solver::PoseResult& pose,
                                    double sigma_y_mm) {
  const double sigma_px = sigma_y_mm / m.sensor.ccd.pitch_mm;
  const double n = pose.n_readings;
  const double s2 = n > kMinReadingsForScale ? n * pose.rms_px * pose.rms_px / (n - 6) : 0.0;
  const double factor = std::isfinite(s2) && s2 > 0 ? s2 / (sigma_px * sigma_px) : 1.0;
  return pose.covariance * factor;
}

solver::PoseErrorUncertainty pose_uncertainty(
    const RigModel& m, const std::vector<solver::PoseErrorContribution>& reference,
    const solver::PoseResult& pose, const std::vector<solver::LedObservation>& obs,
    const std::vector<std::size_t>& leds, double sigma_y_mm) {
  std::vector<solver::PoseErrorContribution> c;
  c.push_back({"image_noise", image_noise_covariance(m, pose, sigma_y_mm), false});
  c.insert(c.end(), reference.begin(), reference.end());
  std::vector<double> sigma_led;
  for (std::size_t k : leds) sigma_led.push_back(led_survey_sigma_mm(m, k));
  c.push_back(
      {"led_survey",
       solver::led_survey_pose_covariance(m.sensor, pose.T_world_body, obs, sigma_led, sigma_y_mm),
       true});
  if (!m.calibration_covariance.empty())
    c.push_back({"calibration",
                 solver::calibration_pose_covariance(m.sensor, pose.T_world_body, obs,
                                                     m.calibration_covariance, sigma_y_mm),
                 true});
  return solver::pose_error_uncertainty(c);
}

solver::LengthUncertainty point_uncertainty(
    const RigModel& m, const std::vector<solver::PoseErrorContribution>& reference,
    const solver::Rigid& T_ref, const solver::LedObservation& obs, const solver::Vec3& p_body,
    std::size_t led, double sigma_y_mm) {
  std::vector<solver::VectorErrorContribution> c;
  // Image noise through the reconstruction, by central differences.
  {
    solver::Mat3 cov = solver::Mat3::Zero();
    constexpr double kStepY = 1e-6;  // mm on the CCD: 1/8000 px
    for (std::size_t i = 0; i < obs.y_mm.size(); ++i) {
      if (!obs.y_mm[i]) continue;
      auto plus = obs.y_mm, minus = obs.y_mm;
      *plus[i] += kStepY;
      *minus[i] -= kStepY;
      const auto a = solver::reconstruct(m.sensor, plus), b = solver::reconstruct(m.sensor, minus);
      if (a.status != solver::ReconstructionStatus::kOk ||
          b.status != solver::ReconstructionStatus::kOk)
        continue;
      const solver::Vec3 d = (a.p_body - b.p_body) / (2 * kStepY) * sigma_y_mm;
      cov += d * d.transpose();
    }
    c.push_back({"image_noise", cov, false});
  }
  // The reference: truth_body = Exp(-omega) R^T (A - t - dt), so
  // d/domega = [p]x and d/ddt = -R^T.
  const solver::Vec3 p = T_ref.R.transpose() * (obs.p_world_mm - T_ref.t);
  Eigen::Matrix<double, 3, 6> G;
  G.leftCols<3>() << 0, -p.z(), p.y(), p.z(), 0, -p.x(), -p.y(), p.x(), 0;
  G.rightCols<3>() = -T_ref.R.transpose();
  for (const auto& r : reference)
    c.push_back({r.source, G * r.covariance * G.transpose(), r.systematic});
  const double s = led_survey_sigma_mm(m, led);
  c.push_back({"led_survey", solver::Mat3::Identity() * s * s, true});
  if (!m.calibration_covariance.empty())
    c.push_back(
        {"calibration",
         solver::calibration_point_covariance(m.sensor, p_body, m.calibration_covariance), true});
  return solver::length_uncertainty(c);
}

}  // namespace ypsrig::rig::engine
