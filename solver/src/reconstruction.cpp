#include "ypsrig/solver/reconstruction.hpp"

#include <Eigen/Dense>
#include <array>
#include <cmath>
#include <limits>

namespace ypsrig::solver {

const char* to_string(ReconstructionStatus s) {
  switch (s) {
    case ReconstructionStatus::kOk:
      return "ok";
    case ReconstructionStatus::kMissingReading:
      return "missing_reading";
    case ReconstructionStatus::kIllConditioned:
      return "ill_conditioned";
    case ReconstructionStatus::kBehind:
      return "behind";
  }
  return "?";
}

Eigen::MatrixXd image_jacobian(const Sensor& sensor, const Vec3& p_body) {
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(sensor.size()), 3);
  for (std::size_t i = 0; i < sensor.size(); ++i) {
    Vec3 g;
    if (sensor.units[i].project_mm(p_body, &g)) J.row(static_cast<Eigen::Index>(i)) = g.transpose();
  }
  return J;
}

std::optional<Mat3> point_crb(const Sensor& sensor, const Vec3& p_body, double sigma_y_mm) {
  const Eigen::MatrixXd J = image_jacobian(sensor, p_body);
  const Mat3 info = J.transpose() * J;
  Eigen::FullPivLU<Mat3> lu(info);
  if (!lu.isInvertible()) return std::nullopt;
  return Mat3(sigma_y_mm * sigma_y_mm * lu.inverse());
}

namespace {

// 2-norm condition number sqrt(lambda_max / lambda_min) of the Gram matrix
// G = J^T J, with Ginv = J^-1 J^-T. The closed-form eigenvalues of G have an
// absolute error ~eps lambda_max, fine for lambda_min unless G is poorly
// conditioned; then lambda_min = 1 / lambda_max(Ginv), which is accurate.
double gram_condition(const Mat3& G, const Mat3& Ginv) {
  Eigen::SelfAdjointEigenSolver<Mat3> es;
  es.computeDirect(G, Eigen::EigenvaluesOnly);
  const double lmax = es.eigenvalues()(2), lmin = es.eigenvalues()(0);
  if (lmin > 1e-8 * lmax) return std::sqrt(lmax / lmin);
  es.computeDirect(Ginv, Eigen::EigenvaluesOnly);
  return std::sqrt(lmax * es.eigenvalues()(2));
}

// Three units, all read: the exact 3x3 solve with fixed-size types and no heap
// use (the hot path of pose solving). Same results as the general path.
Reconstruction reconstruct_three(const Sensor& sensor, const std::array<double, 3>& y_meas,
                                 const ReconstructionOptions& opt) {
  Reconstruction r;
  r.units_used = 3;
  Mat3 A;
  Vec3 b;
  std::array<double, 3> y_lin{};
  for (int k = 0; k < 3; ++k) {
    const UnitModel& m = sensor.units[static_cast<std::size_t>(k)];
    const double y = m.undistort_mm(y_meas[static_cast<std::size_t>(k)]);
    y_lin[static_cast<std::size_t>(k)] = y;
    const auto& L = m.linear().L;
    A.row(k) << L[0] - y * L[4], L[1] - y * L[5], L[2] - y * L[6];
    b(k) = y - L[3];
  }
  const Vec3 p = A.inverse() * b;
  r.p_body = p;
  // Jacobian of the measured readings: the plane model's gradient through the
  // distortion's slope (d measured / d undistorted = 1 / undistort_slope).
  Mat3 J;
  double sq = 0;
  bool behind = false;
  for (int k = 0; k < 3; ++k) {
    const UnitModel& m = sensor.units[static_cast<std::size_t>(k)];
    const auto& L = m.linear().L;
    const Vec3 dn(L[0], L[1], L[2]), dd(L[4], L[5], L[6]);
    const double num = dn.dot(p) + L[3], den = dd.dot(p) + 1.0;
    // Behind a lens; reported after the conditioning, which explains garbage first.
    behind = behind || !(den < 0);
    const double w = 1.0 / m.undistort_slope(y_meas[static_cast<std::size_t>(k)]);
    J.row(k) = (w * (dn * den - dd * num) / (den * den)).transpose();
    const double e = w * (y_lin[static_cast<std::size_t>(k)] - num / den);
    sq += e * e;
  }
  r.rms_residual_mm = std::sqrt(sq / 3.0);
  // The covariance needs J^-1 anyway; a singular J shows up as non-finite.
  const Mat3 Jinv = J.inverse();
  if (!Jinv.allFinite()) {
    r.condition = std::numeric_limits<double>::infinity();
    r.status = ReconstructionStatus::kIllConditioned;
    return r;
  }
  const Mat3 G = J.transpose() * J, Ginv = Jinv * Jinv.transpose();
  r.condition = gram_condition(G, Ginv);
  if (!(r.condition < opt.max_condition)) {
    r.status = ReconstructionStatus::kIllConditioned;
    return r;
  }
  if (behind) {
    r.status = ReconstructionStatus::kBehind;
    return r;
  }
  r.covariance = opt.sigma_y_mm * opt.sigma_y_mm * Ginv;
  r.status = ReconstructionStatus::kOk;
  return r;
}

}  // namespace

Reconstruction reconstruct(const Sensor& sensor, const std::vector<std::optional<double>>& readings,
                           const ReconstructionOptions& opt) {
  if (sensor.size() == 3 && readings.size() == 3) {
    std::array<double, 3> y{};
    bool all = true;
    for (std::size_t i = 0; i < 3; ++i) {
      all = all && readings[i] && std::isfinite(*readings[i]);
      if (all) y[i] = *readings[i];
    }
    if (all) return reconstruct_three(sensor, y, opt);
  }
  Reconstruction r;
  std::vector<std::size_t> used;
  for (std::size_t i = 0; i < readings.size() && i < sensor.size(); ++i)
    if (readings[i] && std::isfinite(*readings[i])) used.push_back(i);
  r.units_used = static_cast<int>(used.size());
  if (used.size() < 3) return r;

  const auto n = static_cast<Eigen::Index>(used.size());
  Eigen::MatrixXd A(n, 3);
  Eigen::VectorXd b(n);
  std::vector<double> y_lin(used.size());
  for (Eigen::Index k = 0; k < n; ++k) {
    const UnitModel& m = sensor.units[used[k]];
    const double y = m.undistort_mm(*readings[used[k]]);
    y_lin[k] = y;
    const auto& L = m.linear().L;
    A.row(k) << L[0] - y * L[4], L[1] - y * L[5], L[2] - y * L[6];
    b(k) = y - L[3];
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd_a(A, Eigen::ComputeThinU | Eigen::ComputeThinV);
  Vec3 p = svd_a.solve(b);

  // Gauss-Newton on the image residuals of the linear model (exact for 3 units,
  // ML for more). Work in undistorted readings; noise maps through the slope.
  Eigen::MatrixXd J(n, 3);
  Eigen::VectorXd w(n), res(n);
  for (int it = 0; it < (n > 3 ? opt.refine_iterations : 1); ++it) {
    for (Eigen::Index k = 0; k < n; ++k) {
      const UnitModel& m = sensor.units[used[k]];
      const UnitModel lin = UnitModel::from_dlt7(m.linear());
      Vec3 g;
      const auto yp = lin.project_mm(p, &g);
      if (!yp) {
        r.status = ReconstructionStatus::kBehind;
        r.p_body = p;
        return r;
      }
      // Weight converts undistorted-reading residuals to measured-reading units.
      w(k) = 1.0 / m.undistort_slope(*readings[used[k]]);
      J.row(k) = w(k) * g.transpose();
      res(k) = w(k) * (y_lin[k] - *yp);
    }
    if (n == 3) break;
    const Vec3 step = J.colPivHouseholderQr().solve(res);
    p += step;
    if (step.norm() < 1e-12) break;
  }

  // Final Jacobian and residuals at the solution.
  for (Eigen::Index k = 0; k < n; ++k) {
    const UnitModel& m = sensor.units[used[k]];
    Vec3 g;
    const auto yp = m.project_mm(p, &g);
    if (!yp) {
      r.status = ReconstructionStatus::kBehind;
      r.p_body = p;
      return r;
    }
    J.row(k) = g.transpose();
    res(k) = *readings[used[k]] - *yp;
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(J);
  const auto sv = svd.singularValues();
  r.condition = sv(0) / sv(sv.size() - 1);
  r.p_body = p;
  r.rms_residual_mm = std::sqrt(res.squaredNorm() / static_cast<double>(n));
  if (!(r.condition < opt.max_condition)) {
    r.status = ReconstructionStatus::kIllConditioned;
    return r;
  }
  r.covariance = opt.sigma_y_mm * opt.sigma_y_mm * (J.transpose() * J).inverse();
  r.status = ReconstructionStatus::kOk;
  return r;
}

}  // namespace ypsrig::solver
