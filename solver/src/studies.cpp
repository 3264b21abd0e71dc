#include "ypsrig/solver/studies.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <random>

namespace ypsrig::solver {

std::vector<HeightStudyPoint> reconstruction_error_vs_height(const Sensor& sensor,
                                                             const HeightStudyOptions& opt) {
  std::vector<HeightStudyPoint> out;
  std::mt19937_64 rng(opt.seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  const double sigma_eff =
      std::sqrt(opt.noise_sigma_mm * opt.noise_sigma_mm + opt.rounding_mm * opt.rounding_mm / 12);
  ReconstructionOptions ro;
  ro.sigma_y_mm = sigma_eff > 0 ? sigma_eff : 1.0;
  for (int k = 0; k < opt.samples; ++k) {
    HeightStudyPoint pt;
    pt.z_mm = opt.samples > 1
                  ? opt.z_from_mm + (opt.z_to_mm - opt.z_from_mm) * k / (opt.samples - 1)
                  : opt.z_from_mm;
    const Vec3 p(opt.led_x_mm, opt.led_y_mm, pt.z_mm);
    pt.visible_on_all = sensor.visible_on_all(p);
    std::vector<std::optional<double>> exact;
    Eigen::Matrix3Xd J(3, static_cast<Eigen::Index>(sensor.size()));
    for (std::size_t i = 0; i < sensor.size(); ++i) {
      Vec3 g = Vec3::Zero();
      exact.push_back(sensor.units[i].project_mm(p, &g));
      J.col(static_cast<Eigen::Index>(i)) = g;
    }
    const Mat3 info = J * J.transpose();
    if (sigma_eff > 0 && Eigen::FullPivLU<Mat3>(info).isInvertible())
      pt.predicted_std_mm = (sigma_eff * sigma_eff * info.inverse()).diagonal().cwiseSqrt();
    Vec3 sq = Vec3::Zero();
    int ok = 0;
    for (int t = 0; t < opt.trials; ++t) {
      auto readings = exact;
      for (auto& y : readings) {
        if (!y) continue;
        double v = *y + (opt.noise_sigma_mm > 0 ? opt.noise_sigma_mm * noise(rng) : 0.0);
        if (opt.rounding_mm > 0) v = std::round(v / opt.rounding_mm) * opt.rounding_mm;
        y = v;
      }
      const Reconstruction r = reconstruct(sensor, readings, ro);
      if (t == 0) pt.status = r.status;
      if (r.status != ReconstructionStatus::kOk) continue;
      const Vec3 e = r.p_body - p;
      if (ok == 0) pt.error_mm = e;
      sq += e.cwiseAbs2();
      ++ok;
    }
    if (ok > 0) pt.rms_error_mm = (sq / ok).cwiseSqrt();
    out.push_back(pt);
  }
  return out;
}

AttitudeStudy attitude_error_influence(const AttitudeStudyOptions& opt) {
  AttitudeStudy s;
  const EulerZyx& e0 = opt.true_attitude;
  const Mat3 R_true = rotation_from_euler(e0);
  const Vec3& B = opt.led_body_mm;
  const double sigma = std::sqrt(opt.variance_rad2);
  std::mt19937_64 rng(opt.seed);
  // A standard normal scaled by hand: std::normal_distribution requires a
  // positive deviation and a study may have zero variance.
  std::normal_distribution<double> z(0.0, 1.0);
  auto draw = [&] { return opt.mean_rad + sigma * z(rng); };
  Vec3 sq = Vec3::Zero();
  double sum_norm = 0;
  for (int k = 0; k < opt.trials; ++k) {
    AttitudeStudyTrial t;
    t.attitude_error = {draw(), draw(), draw()};
    const EulerZyx e{e0.yaw_rad + t.attitude_error.yaw_rad,
                     e0.pitch_rad + t.attitude_error.pitch_rad,
                     e0.roll_rad + t.attitude_error.roll_rad};
    // A = R_true B; t_hat = A - R_hat B.
    t.position_error_mm = (R_true - rotation_from_euler(e)) * B;
    const double n = t.position_error_mm.norm();
    sq += t.position_error_mm.cwiseAbs2();
    sum_norm += n;
    s.max_norm_mm = std::max(s.max_norm_mm, n);
    s.trials.push_back(t);
  }
  if (opt.trials > 0) {
    s.rms_error_mm = (sq / opt.trials).cwiseSqrt();
    s.rms_norm_mm = std::sqrt(sq.sum() / opt.trials);
    s.mean_norm_mm = sum_norm / opt.trials;
  }
  // d(R(e) B)/de by central differences (smooth; h small against 1 rad).
  Mat3 J;
  const double h = 1e-6;
  for (int c = 0; c < 3; ++c) {
    EulerZyx p = e0, m = e0;
    double* pp[3] = {&p.yaw_rad, &p.pitch_rad, &p.roll_rad};
    double* mm[3] = {&m.yaw_rad, &m.pitch_rad, &m.roll_rad};
    *pp[c] += h;
    *mm[c] -= h;
    J.col(c) = (rotation_from_euler(p) - rotation_from_euler(m)) * B / (2 * h);
  }
  const Vec3 mu = Vec3::Constant(opt.mean_rad);
  s.predicted_rms_norm_mm =
      std::sqrt((J * mu).squaredNorm() + opt.variance_rad2 * (J.transpose() * J).trace());
  return s;
}

}  // namespace ypsrig::solver
