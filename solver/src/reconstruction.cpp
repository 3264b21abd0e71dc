#include "ypsrig/solver/reconstruction.hpp"

#include <Eigen/Dense>
#include <cmath>

namespace ypsrig::solver {

const char* to_string(ReconstructionStatus s) {
  switch (s) {
    case ReconstructionStatus::kOk: return "ok";
    case ReconstructionStatus::kMissingReading: return "missing_reading";
    case ReconstructionStatus::kIllConditioned: return "ill_conditioned";
    case ReconstructionStatus::kBehind: return "behind";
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

Reconstruction reconstruct(const Sensor& sensor, const std::vector<std::optional<double>>& readings,
                           const ReconstructionOptions& opt) {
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
