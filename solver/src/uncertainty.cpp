#include "ypsrig/solver/uncertainty.hpp"

#include "ypsrig/solver/calibration.hpp"
#include "readings.hpp"
#include "ypsrig/solver/reconstruction.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <optional>

namespace ypsrig::solver {

namespace {

using Vec6 = Eigen::Matrix<double, 6, 1>;

Vec6 pose_difference(const Rigid& T0, const Rigid& T) {
  Vec6 d;
  d.head<3>() = rotation_vector(T0.R.transpose() * T.R);
  d.tail<3>() = T.t - T0.t;
  return d;
}

double normal_cdf(double z) {
  return 0.5 * std::erfc(-z / std::sqrt(2.0));
}

// z with normal_cdf(z) = p, by bisection (p in (0, 1)); 1e-12 is far below
// any uncertainty it scales.
double normal_quantile(double p) {
  double lo = -40, hi = 40;
  for (int i = 0; i < 200 && hi - lo > 1e-12; ++i) {
    const double mid = 0.5 * (lo + hi);
    (normal_cdf(mid) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

LengthUncertainty block_uncertainty(const std::vector<PoseErrorContribution>& sources,
                                    Eigen::Index block) {
  std::vector<VectorErrorContribution> v;
  for (const auto& s : sources)
    v.push_back({s.source, s.covariance.block<3, 3>(block, block), s.systematic});
  return length_uncertainty(v);
}

}  // namespace

LengthUncertainty length_uncertainty(const std::vector<VectorErrorContribution>& sources) {
  Mat3 total = Mat3::Zero();
  for (const auto& s : sources) total += s.covariance;
  LengthUncertainty out;
  out.expanded = coverage_radius(total);
  out.standard = out.expanded / kCoverageFactor;
  const double trace = total.trace();
  for (const auto& s : sources) {
    const double share = trace > 0 ? s.covariance.trace() / trace : 0;
    out.budget.push_back({s.source, out.standard * std::sqrt(std::max(share, 0.0)), s.systematic});
  }
  return out;
}

Mat6 propagate_pose_covariance(const std::function<Rigid(const Eigen::VectorXd&)>& T_of_p,
                               const Eigen::VectorXd& p0, const Eigen::MatrixXd& cov_p,
                               const Eigen::VectorXd& step) {
  const Rigid T0 = T_of_p(p0);
  Eigen::MatrixXd J(6, p0.size());
  for (Eigen::Index i = 0; i < p0.size(); ++i) {
    Eigen::VectorXd plus = p0, minus = p0;
    plus[i] += step[i];
    minus[i] -= step[i];
    J.col(i) =
        (pose_difference(T0, T_of_p(plus)) - pose_difference(T0, T_of_p(minus))) / (2 * step[i]);
  }
  return J * cov_p * J.transpose();
}

namespace {
// The direct solve's whitened Jacobian at T_world_body and its (J^T J)^-1:
// dx = -Hinv J^T dr for a whitened residual change dr. nullopt when singular.
struct SolveSensitivity {
  Eigen::MatrixXd J;
  Mat6 Hinv;
};
std::optional<SolveSensitivity> solve_sensitivity(const Sensor& sensor, const Rigid& T_world_body,
                                                  const std::vector<LedObservation>& leds,
                                                  double sigma_y_mm) {
  SolveSensitivity s{pose_jacobian(sensor, T_world_body, leds, sigma_y_mm), Mat6::Zero()};
  Eigen::FullPivLU<Mat6> lu(Mat6(s.J.transpose() * s.J));
  if (!lu.isInvertible()) return std::nullopt;
  s.Hinv = lu.inverse();
  return s;
}

// Unit i's parameter covariance, or nullptr when it has none.
const Eigen::MatrixXd* unit_cov(const std::vector<Eigen::MatrixXd>& c, std::size_t i) {
  return i < c.size() && c[i].size() > 0 ? &c[i] : nullptr;
}

}  // namespace

Mat6 led_survey_pose_covariance(const Sensor& sensor, const Rigid& T_world_body,
                                const std::vector<LedObservation>& leds,
                                const std::vector<double>& sigma_led_mm, double sigma_y_mm) {
  const auto sens = solve_sensitivity(sensor, T_world_body, leds, sigma_y_mm);
  if (!sens) return Mat6::Zero();
  const auto& [J, Hinv] = *sens;
  // Rows of J are the seen readings, LED by LED, unit by unit (pose_jacobian's
  // order). d y_pred / d A_k = (R g)^T = -(the translation columns of J).
  Mat6 cov = Mat6::Zero();
  Eigen::Index row = 0;
  for (std::size_t k = 0; k < leds.size(); ++k) {
    Eigen::Index n = 0;
    for (std::size_t i = 0; i < leds[k].y_mm.size() && i < sensor.size(); ++i)
      if (leds[k].y_mm[i] && std::isfinite(*leds[k].y_mm[i])) ++n;
    if (n == 0) continue;
    const Eigen::MatrixXd B = -J.block(row, 3, n, 3);
    const Eigen::Matrix<double, 6, 3> M = -Hinv * J.middleRows(row, n).transpose() * B;
    const double s = k < sigma_led_mm.size() ? sigma_led_mm[k] : 0.0;
    cov += s * s * M * M.transpose();
    row += n;
  }
  return cov;
}

Mat6 calibration_pose_covariance(const Sensor& sensor, const Rigid& T_world_body,
                                 const std::vector<LedObservation>& leds,
                                 const std::vector<Eigen::MatrixXd>& unit_covariance,
                                 double sigma_y_mm) {
  const auto sens = solve_sensitivity(sensor, T_world_body, leds, sigma_y_mm);
  if (!sens) return Mat6::Zero();
  const auto& [J, Hinv] = *sens;
  // M_i = H^-1 J^T D_i, accumulated row by row (pose_jacobian's order: LED by
  // LED, the seen units of each).
  std::vector<Eigen::MatrixXd> M(sensor.size());
  for (std::size_t i = 0; i < sensor.size(); ++i)
    if (const auto* c = unit_cov(unit_covariance, i)) M[i] = Eigen::MatrixXd::Zero(6, c->rows());
  Eigen::Index row = 0;
  for (const auto& led : leds) {
    const Vec3 p = T_world_body.R.transpose() * (led.p_world_mm - T_world_body.t);
    for (std::size_t i = 0; i < led.y_mm.size() && i < sensor.size(); ++i) {
      if (!detail::seen(led.y_mm[i])) continue;
      if (M[i].size() > 0 && J.row(row).squaredNorm() > 0)  // a zero row: behind the lens
        M[i] += Hinv * J.row(row).transpose() *
                (parameter_gradient(sensor.units[i], p) / sigma_y_mm);
      ++row;
    }
  }
  Mat6 cov = Mat6::Zero();
  for (std::size_t i = 0; i < sensor.size(); ++i)
    if (M[i].size() > 0) cov += M[i] * unit_covariance[i] * M[i].transpose();
  return cov;
}

Mat3 calibration_point_covariance(const Sensor& sensor, const Vec3& p_body,
                                  const std::vector<Eigen::MatrixXd>& unit_covariance) {
  const Eigen::MatrixXd A = image_jacobian(sensor, p_body);
  const Mat3 info = A.transpose() * A;
  Eigen::FullPivLU<Mat3> lu(info);
  if (!lu.isInvertible()) return Mat3::Zero();
  const Eigen::MatrixXd P = lu.inverse() * A.transpose();  // dp_body / dy
  Mat3 cov = Mat3::Zero();
  for (std::size_t i = 0; i < sensor.size(); ++i) {
    const auto* c = unit_cov(unit_covariance, i);
    const auto col = static_cast<Eigen::Index>(i);
    if (!c || A.row(col).squaredNorm() == 0) continue;  // no term, or not seen
    const Eigen::RowVectorXd g = parameter_gradient(sensor.units[i], p_body);
    cov += P.col(col) * (g * *c * g.transpose())(0, 0) * P.col(col).transpose();
  }
  return cov;
}

double coverage_radius(const Mat3& cov, double p) {
  const Eigen::SelfAdjointEigenSolver<Mat3> es(0.5 * (cov + cov.transpose()),
                                               Eigen::EigenvaluesOnly);
  double s1 = 0, s2 = 0;
  for (Eigen::Index i = 0; i < 3; ++i) {
    const double l = std::max(es.eigenvalues()[i], 0.0);
    s1 += l;
    s2 += l * l;
  }
  if (!(s1 > 0)) return 0;
  // sum l_i z_i^2 ~ c · chi2(nu) with the same mean and variance.
  const double c = s2 / s1, nu = s1 * s1 / s2;
  const double a = 2.0 / (9.0 * nu);
  const double cube = 1.0 - a + normal_quantile(p) * std::sqrt(a);
  return std::sqrt(c * nu * cube * cube * cube);
}

PoseErrorUncertainty pose_error_uncertainty(const std::vector<PoseErrorContribution>& sources) {
  return {block_uncertainty(sources, 3), block_uncertainty(sources, 0)};
}

void StatisticUncertainty::add(double value, const LengthUncertainty& u) {
  if (!std::isfinite(value)) return;
  ++n_;
  sum_v2_ += value * value;
  for (const auto& line : u.budget) {
    auto it = std::find_if(sources_.begin(), sources_.end(),
                           [&](const Source& s) { return s.name == line.source; });
    if (it == sources_.end()) {
      sources_.push_back({line.source, line.systematic});
      it = sources_.end() - 1;
    }
    it->sum_u += line.standard;
    it->sum_u2 += line.standard * line.standard;
    it->sum_vu += value * line.standard;
    it->sum_v2u2 += value * value * line.standard * line.standard;
  }
  if (value > max_v_) {
    max_v_ = value;
    at_max_ = u;
  }
  if (value < min_v_) {
    min_v_ = value;
    at_min_ = u;
  }
}

std::optional<LengthUncertainty> StatisticUncertainty::of(const std::string& stat) const {
  if (n_ == 0) return std::nullopt;
  LengthUncertainty out;
  if (stat == "max" || stat == "min") {
    out = stat == "max" ? at_max_ : at_min_;
    out.expanded = out.standard * kCoverageFactor;  // the budget's k = 2 convention
    return out;
  }
  const double n = double(n_);
  const double rms = std::sqrt(sum_v2_ / n);
  double sq = 0;
  for (const auto& s : sources_) {
    double u = 0;
    if (stat == "mean")
      u = s.systematic ? s.sum_u / n : std::sqrt(s.sum_u2) / n;
    else if (stat == "rms")
      u = rms > 0 ? (s.systematic ? s.sum_vu : std::sqrt(s.sum_v2u2)) / (n * rms) : 0;
    else if (stat == "p95")
      u = std::sqrt(s.sum_u2 / n);
    else
      return std::nullopt;
    out.budget.push_back({s.name, u, s.systematic});
    sq += u * u;
  }
  out.standard = std::sqrt(sq);
  out.expanded = kCoverageFactor * out.standard;
  return out;
}

const char* to_string(DecisionRule r) {
  return r == DecisionRule::kGuarded ? "guarded" : "simple";
}

const char* to_string(Decision d) {
  switch (d) {
    case Decision::kAccept:
      return "accept";
    case Decision::kReject:
      return "reject";
    case Decision::kInconclusive:
      return "inconclusive";
  }
  return "?";
}

DecisionResult decide(DecisionRule rule, double guard_band, const Tolerance& tol, double value,
                      double standard, double expanded) {
  DecisionResult out;
  const double w = rule == DecisionRule::kGuarded ? guard_band * expanded : 0.0;
  if (tol.lower) out.acceptance.lower = *tol.lower + w;
  if (tol.upper) out.acceptance.upper = *tol.upper - w;
  if (std::isnan(value)) {
    out.pfa = 1;
    return out;
  }
  const bool below = tol.lower && value < *tol.lower;
  const bool above = tol.upper && value > *tol.upper;
  if (standard > 0) {
    out.pfa = (tol.lower ? normal_cdf((*tol.lower - value) / standard) : 0.0) +
              (tol.upper ? normal_cdf((value - *tol.upper) / standard) : 0.0);
  } else {
    out.pfa = below || above ? 1.0 : 0.0;
  }
  const bool accepted = (!out.acceptance.lower || value >= *out.acceptance.lower) &&
                        (!out.acceptance.upper || value <= *out.acceptance.upper);
  const bool rejected =
      (tol.lower && value < *tol.lower - w) || (tol.upper && value > *tol.upper + w);
  if (accepted && !rejected)
    out.decision = Decision::kAccept;
  else if (rejected || w == 0)
    out.decision = Decision::kReject;
  else
    out.decision = Decision::kInconclusive;
  return out;
}

}  // namespace ypsrig::solver
