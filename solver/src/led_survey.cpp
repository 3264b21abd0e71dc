#include "ypsrig/solver/led_survey.hpp"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <array>
#include <cmath>
#include <memory>

#include "ceres_options.hpp"
#include "rigid_ceres.hpp"
#include "readings.hpp"
#include "sfmt.hpp"

namespace ypsrig::solver {

namespace {

using detail::seen;
using detail::sfmt;

using detail::exp_about;
using detail::M3;
using detail::V3;

// A unit's projection in templated form: the physical model's frame is
// computed once in double (only the point carries derivatives); the other
// kinds are their exact dlt7.
struct Projector {
  bool physical = false;
  UnitFrame frame{};
  double f = 0, y0 = 0, k3 = 0;
  std::array<double, 7> L{};

  static Projector of(const UnitModel& m) {
    Projector p;
    if (m.physical()) {
      p.physical = true;
      p.frame = unit_frame(*m.physical());
      p.f = m.physical()->f_mm;
      p.y0 = m.physical()->y0_mm;
      p.k3 = m.physical()->k3_per_mm2;
    } else {
      p.L = m.linear().L;
    }
    return p;
  }

  // false when the point is behind the lens.
  template <class T>
  bool operator()(const V3<T>& p, T* y) const {
    if (physical) {
      const V3<T> d = p - frame.C.cast<T>();
      const T den = frame.e_z.cast<T>().dot(d);
      if (!(den > T(0))) return false;
      const T u = -T(f) * frame.e_y.cast<T>().dot(d) / den;
      *y = T(y0) + u + T(k3) * u * u * u;
      return true;
    }
    const T num = T(L[0]) * p[0] + T(L[1]) * p[1] + T(L[2]) * p[2] + T(L[3]);
    const T den = T(L[4]) * p[0] + T(L[5]) * p[1] + T(L[6]) * p[2] + T(1);
    if (!(den < T(0))) return false;
    *y = num / den;
    return true;
  }
};

// (measured - predicted) / sigma of the readings of one LED at one pose (one
// per unit that saw it: the body point is shared); P the LED (world, mm), Y
// and X in exponential coordinates about their anchors.
struct ReadingResidual {
  struct Reading {
    Projector unit;
    double y_mm;
  };
  std::vector<Reading> readings;
  Rigid K, Y0, X0;
  double inv_sigma_mm;

  template <class T>
  bool operator()(const T* P, const T* y, const T* x, T* r) const {
    M3<T> Rx, Ry;
    V3<T> tx, ty;
    exp_about(X0, x, Rx, tx);
    exp_about(Y0, y, Ry, ty);
    const M3<T> RK = K.R.cast<T>();
    const M3<T> R_wb = Ry * RK * Rx;
    const V3<T> t_wb = Ry * (RK * tx + K.t.cast<T>()) + ty;
    const V3<T> p_body = R_wb.transpose() * (V3<T>(P[0], P[1], P[2]) - t_wb);
    for (std::size_t k = 0; k < readings.size(); ++k) {
      T predicted;
      if (!readings[k].unit(p_body, &predicted)) return false;
      r[k] = (T(readings[k].y_mm) - predicted) * T(inv_sigma_mm);
    }
    return true;
  }
};
using ReadingCost = ceres::AutoDiffCostFunction<ReadingResidual, ceres::DYNAMIC, 3, 6, 6>;

// The cost of LED j's readings at pose p about (Y0, X0); nullptr when none.
ReadingCost* reading_cost(const std::vector<Projector>& units, const LedSurveyPose& p,
                          std::size_t j, const Rigid& Y0, const Rigid& X0, double inv_sigma_mm) {
  auto* f = new ReadingResidual{{}, p.T_base_flange, Y0, X0, inv_sigma_mm};
  for (std::size_t u = 0; u < p.y_mm[j].size(); ++u)
    if (seen(p.y_mm[j][u])) f->readings.push_back({units[u], *p.y_mm[j][u]});
  if (f->readings.empty()) {
    delete f;
    return nullptr;
  }
  const int n = static_cast<int>(f->readings.size());
  return new ReadingCost(f, n);
}

// [Log(R0^T R) / sigma_rad, (t - t0) / sigma_mm] with R, t about `anchor`
// (the prior's nominal while solving, the solution for the covariance).
struct RigidPriorResidual {
  Rigid anchor;
  RigidPrior prior;

  template <class T>
  bool operator()(const T* p, T* r) const {
    M3<T> R;
    V3<T> t;
    exp_about(anchor, p, R, t);
    const M3<T> E = prior.nominal.R.transpose().cast<T>() * R;
    ceres::RotationMatrixToAngleAxis(E.data(), r);
    for (int k = 0; k < 3; ++k) {
      r[k] /= T(prior.sigma_rad);
      r[k + 3] = (t[k] - T(prior.nominal.t[k])) / T(prior.sigma_mm);
    }
    return true;
  }
};
using RigidPriorCost = ceres::AutoDiffCostFunction<RigidPriorResidual, 6, 6>;

struct LedPriorResidual {
  Vec3 p0, sigma;
  template <class T>
  bool operator()(const T* P, T* r) const {
    for (int k = 0; k < 3; ++k) r[k] = (P[k] - T(p0[k])) / T(sigma[k]);
    return true;
  }
};

LedSurveyTermination survey_termination(ceres::TerminationType t) {
  switch (t) {
    case ceres::CONVERGENCE:
    case ceres::USER_SUCCESS:
      return LedSurveyTermination::kConverged;
    case ceres::NO_CONVERGENCE:
      return LedSurveyTermination::kNoConvergence;
    case ceres::FAILURE:
    case ceres::USER_FAILURE:
      break;
  }
  return LedSurveyTermination::kFailure;
}

std::string str(const Vec3& v) {
  return sfmt("(%g, %g, %g)", v.x(), v.y(), v.z());
}

bool positive(double v) {
  return v > 0 && std::isfinite(v);
}

// "" or what is wrong with the transform named `field`.
std::string invalid_rigid(const std::string& field, const Rigid& T) {
  if (!T.R.allFinite() || !T.t.allFinite()) return field + " is not finite";
  const double e = (T.R.transpose() * T.R - Mat3::Identity()).norm();
  if (!(e < 1e-6) || !(T.R.determinant() > 0))
    return sfmt("%s.R is not a rotation (|R^T R - I| = %g, det %g)", field.c_str(), e,
                T.R.determinant());
  return "";
}

std::string invalid_prior(const std::string& field, const RigidPrior& p) {
  if (std::string e = invalid_rigid(field + ".nominal", p.nominal); !e.empty()) return e;
  if (!positive(p.sigma_rad))
    return sfmt("%s.sigma_rad is %g, expected > 0", field.c_str(), p.sigma_rad);
  if (!positive(p.sigma_mm))
    return sfmt("%s.sigma_mm is %g, expected > 0", field.c_str(), p.sigma_mm);
  return "";
}

std::string invalid_input(const Sensor& s, const std::vector<LedSurveyPose>& poses,
                          const LedSurveyPrior& prior, const LedSurveyOptions& o) {
  if (std::string e = o.invalid(); !e.empty()) return "options." + e;
  if (s.size() == 0) return "golden has no units";
  if (!positive(s.ccd.pitch_mm)) return sfmt("golden.ccd.pitch_mm is %g", s.ccd.pitch_mm);
  const std::size_t n = prior.leds_world_mm.size();
  if (n == 0) return "prior.leds_world_mm is empty";
  if (prior.leds_sigma_mm.size() != n)
    return sfmt("prior.leds_sigma_mm has %zu entries for %zu LEDs", prior.leds_sigma_mm.size(), n);
  for (std::size_t j = 0; j < n; ++j) {
    if (!prior.leds_world_mm[j].allFinite())
      return sfmt("prior.leds_world_mm[%zu] is %s", j, str(prior.leds_world_mm[j]).c_str());
    const Vec3& sg = prior.leds_sigma_mm[j];
    if (!positive(sg.x()) || !positive(sg.y()) || !positive(sg.z()))
      return sfmt("prior.leds_sigma_mm[%zu] is %s, expected > 0 per axis", j, str(sg).c_str());
  }
  if (std::string e = invalid_prior("prior.T_world_base", prior.T_world_base); !e.empty()) return e;
  if (std::string e = invalid_prior("prior.T_flange_body", prior.T_flange_body); !e.empty())
    return e;
  if (poses.empty()) return "poses is empty";
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const auto& p = poses[i];
    if (std::string e = invalid_rigid(sfmt("poses[%zu].T_base_flange", i), p.T_base_flange);
        !e.empty())
      return e;
    if (p.y_mm.size() != n)
      return sfmt("poses[%zu].y_mm has %zu LEDs, the prior %zu", i, p.y_mm.size(), n);
    for (std::size_t j = 0; j < n; ++j) {
      const auto& y = p.y_mm[j];
      if (!y.empty() && y.size() != s.size())
        return sfmt("poses[%zu].y_mm[%zu] has %zu readings for %zu units (or 0: not lit)", i, j,
                    y.size(), s.size());
      for (std::size_t u = 0; u < y.size(); ++u)
        if (y[u] && std::isinf(*y[u]))
          return sfmt("poses[%zu].y_mm[%zu][%zu] is %g (NaN marks not seen)", i, j, u, *y[u]);
    }
  }
  return "";
}

// The information matrix of the whitened residuals at the solution `r`, in
// right perturbations of Y and X about it (the header's parameterisation;
// the X block only when it is solved), and each LED's sum of squared
// whitened reading residuals.
struct Information {
  Eigen::MatrixXd H;
  std::vector<double> ss;
  std::optional<std::size_t> behind;  // an LED behind a lens: no information
};

Information information_at(const std::vector<Projector>& units,
                           const std::vector<LedSurveyPose>& poses, const LedSurveyPrior& prior,
                           const LedSurveyResult& r, double inv_sigma_mm, bool solve_mount) {
  const std::size_t n = r.leds.size();
  const Eigen::Index iy = 3 * Eigen::Index(n), ix = iy + 6;
  const Eigen::Index m = solve_mount ? ix + 6 : ix, w = m - iy;  // w: Y and X columns
  Information info{Eigen::MatrixXd::Zero(m, m), std::vector<double>(n, 0.0), std::nullopt};
  Eigen::MatrixXd& H = info.H;
  const std::array<double, 6> zero{};
  for (std::size_t j = 0; j < n; ++j) {
    const Eigen::Index ip = 3 * Eigen::Index(j);
    H.block<3, 3>(ip, ip).diagonal() = prior.leds_sigma_mm[j].cwiseAbs2().cwiseInverse();
    if (!r.leds[j].resurveyed) continue;
    const double* params[3] = {r.leds[j].p_world_mm.data(), zero.data(), zero.data()};
    for (const auto& p : poses) {
      const std::unique_ptr<ReadingCost> cost(
          reading_cost(units, p, j, r.T_world_base, r.T_flange_body, inv_sigma_mm));
      if (!cost) continue;
      const int k = cost->num_residuals();
      Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> jp(k, 3);
      Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor> jy(k, 6), jx(k, 6);
      Eigen::VectorXd res(k);
      double* jac[3] = {jp.data(), jy.data(), jx.data()};
      if (!cost->Evaluate(params, res.data(), jac)) {
        info.behind = j;
        return info;
      }
      info.ss[j] += res.squaredNorm();
      Eigen::MatrixXd row(k, 3 + w);  // [P_j, Y, (X)]
      row << jp, jy, jx.leftCols(m - ix);
      const Eigen::MatrixXd Hb = row.transpose() * row;
      H.block<3, 3>(ip, ip) += Hb.topLeftCorner<3, 3>();
      H.block(ip, iy, 3, w) += Hb.topRightCorner(3, w);
      H.block(iy, ip, w, 3) += Hb.bottomLeftCorner(w, 3);
      H.block(iy, iy, w, w) += Hb.bottomRightCorner(w, w);
    }
  }
  auto add_prior = [&](Eigen::Index at, const Rigid& anchor, const RigidPrior& pr) {
    const RigidPriorCost cost(new RigidPriorResidual{anchor, pr});
    Eigen::Matrix<double, 6, 6, Eigen::RowMajor> Jp;
    Eigen::Matrix<double, 6, 1> res;
    const double* params[1] = {zero.data()};
    double* jac[1] = {Jp.data()};
    cost.Evaluate(params, res.data(), jac);
    H.block<6, 6>(at, at) += Jp.transpose() * Jp;
  };
  add_prior(iy, r.T_world_base, prior.T_world_base);
  if (solve_mount) add_prior(ix, r.T_flange_body, prior.T_flange_body);
  return info;
}

std::string kept_prior_message(const std::vector<LedSurveyLed>& leds, int min_poses) {
  std::string names;
  int kept = 0;
  for (std::size_t j = 0; j < leds.size(); ++j) {
    if (leds[j].resurveyed) continue;
    names += sfmt("%s%zu (%d poses, %d readings)", kept > 0 ? ", " : "", j, leds[j].poses_seen,
                  leds[j].readings);
    ++kept;
  }
  return sfmt(
             "%d LEDs kept their prior (seen from fewer than %d poses or by fewer than 3 "
             "readings): ",
             kept, min_poses) +
         names;
}

}  // namespace

std::string LedSurveyOptions::invalid() const {
  if (!positive(sigma_px)) return sfmt("sigma_px is %g, expected > 0 (pixels)", sigma_px);
  if (min_poses_per_led < 1)
    return sfmt("min_poses_per_led is %d, expected >= 1", min_poses_per_led);
  if (max_iterations < 1) return sfmt("max_iterations is %d, expected >= 1", max_iterations);
  if (!positive(max_rms_ratio)) return sfmt("max_rms_ratio is %g, expected > 0", max_rms_ratio);
  return "";
}

const char* to_string(LedSurveyTermination t) {
  switch (t) {
    case LedSurveyTermination::kConverged:
      return "converged";
    case LedSurveyTermination::kNoConvergence:
      return "no convergence";
    case LedSurveyTermination::kFailure:
      return "failure";
  }
  return "?";
}

Result<LedSurveyResult> resurvey_leds(const Sensor& s, const std::vector<LedSurveyPose>& poses,
                                      const LedSurveyPrior& prior, const LedSurveyOptions& o) {
  if (std::string e = invalid_input(s, poses, prior, o); !e.empty())
    return fail(ErrorCode::kInvalidArgument, "resurvey_leds: " + e);

  const std::size_t n = prior.leds_world_mm.size();
  const double inv_sigma_mm = 1.0 / (o.sigma_px * s.ccd.pitch_mm);
  std::vector<Projector> units;
  for (const auto& m : s.units) units.push_back(Projector::of(m));

  LedSurveyResult out;
  LedSurveySummary& sum = out.summary;
  sum.poses = static_cast<int>(poses.size());
  out.leds.resize(n);
  for (std::size_t j = 0; j < n; ++j) {
    LedSurveyLed& led = out.leds[j];
    led.p_world_mm = prior.leds_world_mm[j];
    led.covariance = prior.leds_sigma_mm[j].cwiseAbs2().asDiagonal();
    for (const auto& p : poses) {
      int k = 0;
      for (const auto& y : p.y_mm[j]) k += seen(y) ? 1 : 0;
      led.readings += k;
      led.poses_seen += k > 0 ? 1 : 0;
    }
    led.resurveyed = led.poses_seen >= o.min_poses_per_led && led.readings >= 3;
    if (led.resurveyed) {
      ++sum.leds_resurveyed;
      sum.readings += led.readings;
    }
  }
  sum.leds_kept_prior = static_cast<int>(n) - sum.leds_resurveyed;

  // Parameters: LEDs absolute (mm), Y and X about their priors' nominals.
  std::vector<std::array<double, 3>> P(n);
  for (std::size_t j = 0; j < n; ++j)
    for (int k = 0; k < 3; ++k) P[j][static_cast<std::size_t>(k)] = prior.leds_world_mm[j][k];
  std::array<double, 6> y{}, x{};
  const Rigid& Y0 = prior.T_world_base.nominal;
  const Rigid& X0 = prior.T_flange_body.nominal;

  ceres::Problem problem;
  for (std::size_t j = 0; j < n; ++j) {
    if (!out.leds[j].resurveyed) continue;
    for (const auto& p : poses)
      if (ReadingCost* c = reading_cost(units, p, j, Y0, X0, inv_sigma_mm))
        problem.AddResidualBlock(c, nullptr, P[j].data(), y.data(), x.data());
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<LedPriorResidual, 3, 3>(
            new LedPriorResidual{prior.leds_world_mm[j], prior.leds_sigma_mm[j]}),
        nullptr, P[j].data());
  }
  problem.AddResidualBlock(new RigidPriorCost(new RigidPriorResidual{Y0, prior.T_world_base}),
                           nullptr, y.data());
  if (problem.HasParameterBlock(x.data())) {
    problem.AddResidualBlock(new RigidPriorCost(new RigidPriorResidual{X0, prior.T_flange_body}),
                             nullptr, x.data());
    if (!o.solve_mount) problem.SetParameterBlockConstant(x.data());
  }
  // The shared tolerances, with the LEDs eliminated first (Schur complement:
  // each LED couples only to Y and X), which keeps a step linear in the
  // number of readings instead of dense QR's (3n + 12)^2 per reading.
  ceres::Solver::Options so = detail::dense_fit_options(o.max_iterations);
  if (sum.leds_resurveyed > 0) {
    so.linear_solver_type = ceres::DENSE_SCHUR;
    auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
    for (std::size_t j = 0; j < n; ++j)
      if (out.leds[j].resurveyed) ordering->AddElementToGroup(P[j].data(), 0);
    ordering->AddElementToGroup(y.data(), 1);
    ordering->AddElementToGroup(x.data(), 1);
    so.linear_solver_ordering = ordering;
  }
  ceres::Solver::Summary cs;
  ceres::Solve(so, &problem, &cs);
  sum.termination = survey_termination(cs.termination_type);
  sum.iterations = cs.num_successful_steps + cs.num_unsuccessful_steps;
  sum.initial_cost = cs.initial_cost;
  sum.final_cost = cs.final_cost;
  sum.message = cs.message;

  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  exp_about(Y0, y.data(), R, t);
  out.T_world_base = {R, t};
  exp_about(X0, x.data(), R, t);
  out.T_flange_body = {R, t};
  for (std::size_t j = 0; j < n; ++j)
    if (out.leds[j].resurveyed) out.leds[j].p_world_mm = Vec3(P[j][0], P[j][1], P[j][2]);
  out.covariance =
      Eigen::MatrixXd::Constant(3 * Eigen::Index(n) + 12, 3 * Eigen::Index(n) + 12, std::nan(""));
  if (sum.termination == LedSurveyTermination::kFailure) {
    sum.message = "the fit failed: " + cs.message;
    return out;
  }

  const Eigen::Index iy = 3 * Eigen::Index(n), ix = iy + 6;
  const Eigen::Index m = o.solve_mount ? ix + 6 : ix;
  const Information info = information_at(units, poses, prior, out, inv_sigma_mm, o.solve_mount);
  if (info.behind) {
    sum.termination = LedSurveyTermination::kFailure;
    sum.message = sfmt("LED %zu falls behind a unit's lens at the solution", *info.behind);
    return out;
  }
  double ss_all = 0;
  for (std::size_t j = 0; j < n; ++j) {
    if (!out.leds[j].resurveyed) continue;
    out.leds[j].rms_px = std::sqrt(info.ss[j] / out.leds[j].readings) * o.sigma_px;
    ss_all += info.ss[j];
  }
  sum.rms_px = sum.readings > 0 ? std::sqrt(ss_all / sum.readings) * o.sigma_px : 0.0;
  sum.chi2_per_dof = 2.0 * cs.final_cost / std::max(sum.readings, 1);

  const Eigen::LLT<Eigen::MatrixXd> llt(info.H);
  out.covariance.setZero();
  if (llt.info() == Eigen::Success)
    out.covariance.topLeftCorner(m, m) = llt.solve(Eigen::MatrixXd::Identity(m, m));
  else
    out.covariance.topLeftCorner(m, m).setConstant(std::nan(""));
  for (std::size_t j = 0; j < n; ++j)
    out.leds[j].covariance = out.covariance.block<3, 3>(3 * Eigen::Index(j), 3 * Eigen::Index(j));
  out.base_covariance = out.covariance.block<6, 6>(iy, iy);
  out.mount_covariance = out.covariance.block<6, 6>(ix, ix);

  if (sum.termination != LedSurveyTermination::kConverged) {
    sum.message = "the fit did not converge: " + cs.message;
  } else if (!out.covariance.allFinite()) {
    sum.message = "the information matrix is singular: the covariance is not finite";
  } else if (sum.leds_kept_prior > 0) {
    sum.message = kept_prior_message(out.leds, o.min_poses_per_led);
  } else if (!(sum.rms_px <= o.max_rms_ratio * o.sigma_px)) {
    sum.message = sfmt(
        "the reading RMS is %.3f px, above %g x sigma_px = %.3f px: the model "
        "does not describe the readings",
        sum.rms_px, o.max_rms_ratio, o.max_rms_ratio * o.sigma_px);
  } else {
    sum.usable = true;
  }
  return out;
}

std::vector<double> led_shape_sigma_mm(const LedSurveyResult& r) {
  const auto largest = [](const Mat3& c) { return std::sqrt(std::max(0.0, c.diagonal().maxCoeff())); };
  std::vector<double> sigma;
  std::vector<std::size_t> fitted;
  for (std::size_t j = 0; j < r.leds.size(); ++j) {
    sigma.push_back(largest(r.leds[j].covariance));
    if (r.leds[j].resurveyed) fitted.push_back(j);
  }
  const auto n = static_cast<Eigen::Index>(fitted.size());
  if (n < 3 || r.covariance.rows() < 3 * static_cast<Eigen::Index>(r.leds.size())) return sigma;
  Vec3 centroid = Vec3::Zero();
  for (std::size_t j : fitted) centroid += r.leds[j].p_world_mm / double(n);
  Eigen::MatrixXd C(3 * n, 3 * n), G(3 * n, 6);
  for (Eigen::Index a = 0; a < n; ++a) {
    const auto ja = static_cast<Eigen::Index>(fitted[static_cast<std::size_t>(a)]);
    for (Eigen::Index b = 0; b < n; ++b) {
      const auto jb = static_cast<Eigen::Index>(fitted[static_cast<std::size_t>(b)]);
      C.block<3, 3>(3 * a, 3 * b) = r.covariance.block<3, 3>(3 * ja, 3 * jb);
    }
    const Vec3 d = r.leds[static_cast<std::size_t>(ja)].p_world_mm - centroid;
    G.block<3, 3>(3 * a, 0) = Mat3::Identity();  // translation
    G.block<3, 3>(3 * a, 3) = -cross_matrix(d);  // rotation: omega x d
  }
  const Eigen::MatrixXd P = Eigen::MatrixXd::Identity(3 * n, 3 * n) -
                            G * (G.transpose() * G).ldlt().solve(G.transpose());
  const Eigen::MatrixXd S = P * C * P.transpose();
  for (Eigen::Index a = 0; a < n; ++a)
    sigma[fitted[static_cast<std::size_t>(a)]] = largest(S.block<3, 3>(3 * a, 3 * a));
  return sigma;
}

}  // namespace ypsrig::solver
