#include "ypsrig/solver/registration.hpp"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <memory>

#include "ceres_options.hpp"
#include "rigid_ceres.hpp"
#include "sfmt.hpp"

namespace ypsrig::solver {

namespace {

using detail::sfmt;

using detail::exp_about;
using detail::M3;
using detail::V3;

// r = [L · Log(R_E), t_E], E = S^-1 · Y · K · X, with X and Y in exponential
// coordinates about X0, Y0.
struct PoseResidual {
  Rigid K, S, X0, Y0;
  double lever_mm;

  template <class T>
  bool operator()(const T* x, const T* y, T* r) const {
    M3<T> Rx, Ry;
    V3<T> tx, ty;
    exp_about(X0, x, Rx, tx);
    exp_about(Y0, y, Ry, ty);
    const M3<T> RK = K.R.cast<T>(), RSt = S.R.transpose().cast<T>();
    const M3<T> R_world = Ry * RK * Rx;
    const V3<T> t_world = Ry * (RK * tx + K.t.cast<T>()) + ty;
    const M3<T> RE = RSt * R_world;
    const V3<T> tE = RSt * (t_world - S.t.cast<T>());
    ceres::RotationMatrixToAngleAxis(RE.data(), r);
    for (int k = 0; k < 3; ++k) {
      r[k] *= T(lever_mm);
      r[k + 3] = tE[k];
    }
    return true;
  }
};

// sqrt(w) · [L · omega, dt]: exactly w (L^2 |Log(R0^T R)|^2 + |t - t0|^2) in
// these coordinates.
struct PriorResidual {
  double sqrt_weight, lever_mm;
  template <class T>
  bool operator()(const T* p, T* r) const {
    for (int k = 0; k < 6; ++k) r[k] = T(sqrt_weight * (k < 3 ? lever_mm : 1.0)) * p[k];
    return true;
  }
};

using PoseCost = ceres::AutoDiffCostFunction<PoseResidual, 6, 6, 6>;

RegistrationTermination from_ceres(ceres::TerminationType t) {
  switch (t) {
    case ceres::CONVERGENCE:
    case ceres::USER_SUCCESS:
      return RegistrationTermination::kConverged;
    case ceres::NO_CONVERGENCE:
      return RegistrationTermination::kNoConvergence;
    case ceres::FAILURE:
    case ceres::USER_FAILURE:
      break;
  }
  return RegistrationTermination::kFailure;
}

bool finite(const Rigid& T) {
  return T.R.allFinite() && T.t.allFinite();
}

// The residuals' Jacobian at X, Y in right perturbations (exponential
// coordinates about the solution itself, evaluated at zero) and the residuals.
void jacobian_at(const std::vector<Rigid>& K, const std::vector<Rigid>& S, const Rigid& X,
                 const Rigid& Y, double lever_mm, Eigen::MatrixXd& J, Eigen::VectorXd& r) {
  const auto n = static_cast<Eigen::Index>(S.size());
  J.resize(6 * n, 12);
  r.resize(6 * n);
  const std::array<double, 6> zero{};
  const double* params[2] = {zero.data(), zero.data()};
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const PoseCost cost(new PoseResidual{K[k], S[k], X, Y, lever_mm});
    Eigen::Matrix<double, 6, 6, Eigen::RowMajor> Jx, Jy;
    double* jac[2] = {Jx.data(), Jy.data()};
    Eigen::Matrix<double, 6, 1> ri;
    cost.Evaluate(params, ri.data(), jac);
    J.block<6, 6>(6 * i, 0) = Jx;
    J.block<6, 6>(6 * i, 6) = Jy;
    r.segment<6>(6 * i) = ri;
  }
}

}  // namespace

std::string RegistrationOptions::invalid() const {
  if (!(lever_mm > 0) || !std::isfinite(lever_mm))
    return sfmt("lever_mm is %g, expected a positive length in mm", lever_mm);
  if (!(prior_weight > 0) || !std::isfinite(prior_weight))
    return sfmt("prior_weight is %g, expected a positive weight", prior_weight);
  if (max_iterations < 1) return sfmt("max_iterations is %d, expected >= 1", max_iterations);
  if (!(unobservable_tolerance > 0 && unobservable_tolerance < 1))
    return sfmt("unobservable_tolerance is %g, expected in (0, 1)", unobservable_tolerance);
  if (max_unobservable < 0 || max_unobservable > 12)
    return sfmt("max_unobservable is %d, expected in [0, 12]", max_unobservable);
  return "";
}

const char* to_string(RegistrationTermination t) {
  switch (t) {
    case RegistrationTermination::kConverged:
      return "converged";
    case RegistrationTermination::kNoConvergence:
      return "no convergence";
    case RegistrationTermination::kFailure:
      return "failure";
    case RegistrationTermination::kInvalidInput:
      return "invalid input";
  }
  return "?";
}

double rotation_span_rad(const std::vector<Rigid>& poses) {
  double span = 0;
  for (std::size_t i = 0; i < poses.size(); ++i)
    for (std::size_t j = i + 1; j < poses.size(); ++j)
      span = std::max(span, Eigen::AngleAxisd(poses[i].R.transpose() * poses[j].R).angle());
  return span;
}

RegistrationResult register_mount_base(const std::vector<Rigid>& K, const std::vector<Rigid>& S,
                                       const Rigid& X0, const Rigid& Y0,
                                       const RegistrationOptions& o) {
  RegistrationResult out;
  out.T_flange_body = X0;
  out.T_world_base = Y0;
  RegistrationSummary& sum = out.summary;
  sum.poses = static_cast<int>(S.size());
  auto invalid = [&](std::string why) {
    sum.termination = RegistrationTermination::kInvalidInput;
    sum.message = std::move(why);
    return out;
  };
  if (const std::string e = o.invalid(); !e.empty()) return invalid("invalid options: " + e);
  if (K.size() != S.size())
    return invalid(sfmt("%zu flange poses for %zu sensor poses", K.size(), S.size()));
  if (S.size() < 3) return invalid(sfmt("needs >= 3 poses, got %zu", S.size()));
  if (!finite(X0) || !finite(Y0)) return invalid("the initial X or Y is not finite");
  for (std::size_t i = 0; i < S.size(); ++i)
    if (!finite(K[i]) || !finite(S[i])) return invalid(sfmt("pose %zu is not finite", i));
  sum.rotation_span_rad = rotation_span_rad(K);

  std::array<double, 6> x{}, y{};
  ceres::Problem problem;
  for (std::size_t i = 0; i < S.size(); ++i)
    problem.AddResidualBlock(new PoseCost(new PoseResidual{K[i], S[i], X0, Y0, o.lever_mm}),
                             nullptr, x.data(), y.data());
  for (double* p : {x.data(), y.data()})
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PriorResidual, 6, 6>(
                                 new PriorResidual{std::sqrt(o.prior_weight), o.lever_mm}),
                             nullptr, p);
  const ceres::Solver::Options so = detail::dense_fit_options(o.max_iterations);
  ceres::Solver::Summary cs;
  ceres::Solve(so, &problem, &cs);
  sum.termination = from_ceres(cs.termination_type);
  sum.iterations = cs.num_successful_steps + cs.num_unsuccessful_steps;
  sum.initial_cost = cs.initial_cost;
  sum.final_cost = cs.final_cost;
  sum.message = cs.message;
  if (sum.termination == RegistrationTermination::kFailure) return out;

  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  exp_about(X0, x.data(), R, t);
  out.T_flange_body = {R, t};
  exp_about(Y0, y.data(), R, t);
  out.T_world_base = {R, t};

  Eigen::MatrixXd J;
  Eigen::VectorXd r;
  jacobian_at(K, S, out.T_flange_body, out.T_world_base, o.lever_mm, J, r);
  const auto n = static_cast<Eigen::Index>(S.size());
  double ss_t = 0, ss_r = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    ss_r += r.segment<3>(6 * i).squaredNorm() / (o.lever_mm * o.lever_mm);
    ss_t += r.segment<3>(6 * i + 3).squaredNorm();
  }
  sum.rms_position_mm = std::sqrt(ss_t / double(n));
  sum.rms_rotation_rad = std::sqrt(ss_r / double(n));

  // Information of the data alone, rotation scaled to mm at the lever arm so
  // both kinds of direction compare.
  const Mat12 H = J.transpose() * J;
  Eigen::Matrix<double, 12, 1> scale;
  for (int k = 0; k < 12; ++k) scale[k] = (k % 6) < 3 ? 1.0 / o.lever_mm : 1.0;
  const Mat12 Hs = scale.asDiagonal() * H * scale.asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Mat12> eig(Hs, Eigen::EigenvaluesOnly);
  const double top = eig.eigenvalues().maxCoeff();
  sum.unobservable = 0;
  for (int k = 0; k < 12; ++k)
    if (!(eig.eigenvalues()[k] > o.unobservable_tolerance * top)) ++sum.unobservable;

  Mat12 P = Mat12::Zero();
  for (int k = 0; k < 12; ++k)
    P(k, k) = o.prior_weight * ((k % 6) < 3 ? o.lever_mm * o.lever_mm : 1.0);
  const double dof = std::max<double>(double(6 * n - 12), 1.0);
  out.covariance = (r.squaredNorm() / dof) * (H + P).inverse();

  if (sum.termination != RegistrationTermination::kConverged) {
    sum.message = "the fit did not converge: " + cs.message;
  } else if (sum.unobservable > o.max_unobservable) {
    sum.message = sfmt(
        "the poses leave %d directions of X and Y unobservable (at most %d allowed; rotation "
        "span %.2f deg)",
        sum.unobservable, o.max_unobservable, rad2deg(sum.rotation_span_rad));
  } else {
    sum.usable = out.covariance.allFinite();
    if (!sum.usable) sum.message = "the covariance is not finite";
  }
  return out;
}

}  // namespace ypsrig::solver
