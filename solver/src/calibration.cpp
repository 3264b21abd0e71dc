#include "ypsrig/solver/calibration.hpp"

#include "ceres_options.hpp"
#include "sfmt.hpp"
#include "ypsrig/solver/reconstruction.hpp"
#include "ypsrig/solver/uncertainty.hpp"

#include <ceres/ceres.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace ypsrig::solver {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

using detail::sfmt;

// Projections y(params, p) of each kind, templated for Jets.
struct Lcoef4Projection {
  static constexpr int kParams = 4;
  double f_mm = 38.0;
  template <typename T>
  void operator()(const T* L, const T* p, T* y) const {
    *y = (L[0] * p[0] + L[1] * p[1] + L[2] * p[2] + L[3]) / (T(1) - p[2] / T(f_mm));
  }
};

struct Dlt7Projection {
  static constexpr int kParams = 7;
  template <typename T>
  void operator()(const T* L, const T* p, T* y) const {
    *y = (L[0] * p[0] + L[1] * p[1] + L[2] * p[2] + L[3]) /
         (L[4] * p[0] + L[5] * p[1] + L[6] * p[2] + T(1));
  }
};

struct PhysicalProjection {
  static constexpr int kParams = kPhysicalParamCount;
  template <typename T>
  void operator()(const T* a, const T* p, T* y) const {
    T depth;
    physical_project(a, p, y, &depth);
  }
};

template <class Proj>
struct ImageResidual {
  Proj proj;
  Vec3 p;
  double y_mm;
  double inv_sigma;
  template <typename T>
  bool operator()(const T* params, T* r) const {
    const T pp[3] = {T(p.x()), T(p.y()), T(p.z())};
    T y;
    proj(params, pp, &y);
    r[0] = (T(y_mm) - y) * T(inv_sigma);
    return true;
  }
};

// dy/dparams at p, and y.
template <class Proj>
Eigen::RowVectorXd gradient(const Proj& proj, const double* params, const Vec3& p, double* y_out) {
  constexpr int N = Proj::kParams;
  using J = ceres::Jet<double, N>;
  J a[N];
  for (int i = 0; i < N; ++i) a[i] = J(params[i], i);
  const J pp[3] = {J(p.x()), J(p.y()), J(p.z())};
  J y;
  proj(a, pp, &y);
  if (y_out) *y_out = y.a;
  Eigen::RowVectorXd g(N);
  for (int i = 0; i < N; ++i) g(i) = y.v(i);
  return g;
}

struct Observation {
  Vec3 p;
  double y_mm;
};

Result<std::vector<Observation>> observations_of(const std::vector<CalibrationPoint>& points,
                                                 std::size_t unit, int n_params) {
  std::vector<Observation> obs;
  for (const auto& pt : points)
    if (unit < pt.y_mm.size() && pt.y_mm[unit] && std::isfinite(*pt.y_mm[unit]))
      obs.push_back({pt.p_body_mm, *pt.y_mm[unit]});
  if (static_cast<int>(obs.size()) < n_params)
    return fail(ErrorCode::kInvalidArgument,
                sfmt("unit %zu has %zu readings; the model needs at least %d", unit + 1, obs.size(),
                     n_params));
  return obs;
}

// Covariance, identifiability and residual RMS from the Jacobian dy/dparams
// (rows = observations) and the residuals (mm).
struct Analysis {
  Eigen::MatrixXd covariance;
  Eigen::MatrixXd null_space;
  std::vector<bool> undetermined;
  double rms_mm = 0;
};

Analysis analyse(const Eigen::MatrixXd& J, const Eigen::VectorXd& residual_mm, double sigma_mm,
                 double rank_tol) {
  const auto n = J.rows(), p = J.cols();
  Analysis a;
  a.rms_mm = std::sqrt(residual_mm.squaredNorm() / static_cast<double>(n));
  const double s_post =
      n > p ? std::sqrt(residual_mm.squaredNorm() / static_cast<double>(n - p)) : 0.0;
  const double s = std::max(sigma_mm, s_post);
  Eigen::VectorXd scale(p);
  for (Eigen::Index j = 0; j < p; ++j) scale(j) = J.col(j).norm() > 0 ? J.col(j).norm() : 1.0;
  const Eigen::MatrixXd Js = J * scale.cwiseInverse().asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(Js.transpose() * Js);
  const double lmax = eig.eigenvalues().maxCoeff();
  Eigen::MatrixXd cov_s = Eigen::MatrixXd::Zero(p, p);
  std::vector<Eigen::VectorXd> nulls;
  a.undetermined.assign(static_cast<std::size_t>(p), false);
  for (Eigen::Index k = 0; k < p; ++k) {
    const double l = eig.eigenvalues()(k);
    const Eigen::VectorXd v = eig.eigenvectors().col(k);
    if (l > rank_tol * lmax) {
      cov_s += v * v.transpose() / l;
    } else {
      nulls.push_back(v);
      for (Eigen::Index j = 0; j < p; ++j)
        if (std::abs(v(j)) > 0.1) a.undetermined[static_cast<std::size_t>(j)] = true;
    }
  }
  a.covariance =
      s * s * scale.cwiseInverse().asDiagonal() * cov_s * scale.cwiseInverse().asDiagonal();
  // Null directions in internal units, normalised in scaled coordinates.
  a.null_space.resize(p, static_cast<Eigen::Index>(nulls.size()));
  for (std::size_t k = 0; k < nulls.size(); ++k)
    a.null_space.col(static_cast<Eigen::Index>(k)) = nulls[k].cwiseQuotient(scale);
  return a;
}

template <class Proj>
Analysis analyse_fit(const Proj& proj, const double* params, const std::vector<Observation>& obs,
                     double sigma_mm, double rank_tol) {
  Eigen::MatrixXd J(static_cast<Eigen::Index>(obs.size()), Proj::kParams);
  Eigen::VectorXd r(J.rows());
  for (std::size_t k = 0; k < obs.size(); ++k) {
    double y = 0;
    J.row(static_cast<Eigen::Index>(k)) = gradient(proj, params, obs[k].p, &y);
    r(static_cast<Eigen::Index>(k)) = obs[k].y_mm - y;
  }
  return analyse(J, r, sigma_mm, rank_tol);
}

struct ParamInfo {
  const char* name;
  const char* unit;
  bool angle;  // stored in rad, reported in deg
};

UnitCalibration make_result(UnitModel model, const Analysis& a, const double* params,
                            const std::vector<ParamInfo>& info, const CcdGeometry& ccd, int used) {
  UnitCalibration u{std::move(model), a.rms_mm / ccd.pitch_mm, {}, used, {}, a.covariance,
                    a.null_space};
  for (std::size_t j = 0; j < info.size(); ++j) {
    const auto jj = static_cast<Eigen::Index>(j);
    double value = params[j], sigma = a.undetermined[j] ? kInf : std::sqrt(a.covariance(jj, jj));
    if (info[j].angle) {
      value = rad2deg(value);
      sigma = rad2deg(sigma);
    }
    u.parameters.push_back({info[j].name, value, sigma, info[j].unit});
    if (a.undetermined[j]) u.not_identifiable.emplace_back(info[j].name);
  }
  return u;
}

double sigma_mm_of(const Sensor& s, const CalibrationOptions& o) {
  return o.sigma_px * s.ccd.pitch_mm;
}

double nominal_f_mm(const UnitModel& m) {
  if (m.physical()) return m.physical()->f_mm;
  if (m.lcoef4()) return m.lcoef4()->f_mm;
  return -1.0 / m.linear().L[6];
}

const std::vector<ParamInfo> kDlt7Info = {
    {"L1", "1", false},    {"L2", "1", false},    {"L3", "1", false},   {"L4", "mm", false},
    {"L5", "1/mm", false}, {"L6", "1/mm", false}, {"L7", "1/mm", false}};
const std::vector<ParamInfo> kLcoef4Info = {
    {"L1", "1", false}, {"L2", "1", false}, {"L3", "1", false}, {"L4", "mm", false}};
const std::vector<ParamInfo> kPhysicalInfo = {
    {"theta_deg", "deg", true}, {"c_mm", "mm", false},          {"f_mm", "mm", false},
    {"h_mm", "mm", false},      {"y0_mm", "mm", false},         {"alpha_deg", "deg", true},
    {"beta_deg", "deg", true},  {"k3_per_mm2", "1/mm^2", false}};

// Linear least squares with column scaling and a rank-truncated SVD, so an
// undetermined combination gets the minimum-norm value instead of garbage.
Eigen::VectorXd solve_scaled(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, double rank_tol) {
  Eigen::VectorXd scale(A.cols());
  for (Eigen::Index j = 0; j < A.cols(); ++j)
    scale(j) = A.col(j).norm() > 0 ? A.col(j).norm() : 1.0;
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A * scale.cwiseInverse().asDiagonal(),
                                        Eigen::ComputeThinU | Eigen::ComputeThinV);
  svd.setThreshold(std::sqrt(rank_tol));
  return svd.solve(b).cwiseQuotient(scale);
}

template <class Proj>
Result<void> refine(const Proj& proj, double* params, const std::vector<Observation>& obs,
                    double sigma_mm, const CalibrationOptions& o) {
  ceres::Problem problem;
  for (const auto& ob : obs) {
    auto* cost = new ceres::AutoDiffCostFunction<ImageResidual<Proj>, 1, Proj::kParams>(
        new ImageResidual<Proj>{proj, ob.p, ob.y_mm, 1.0 / sigma_mm});
    ceres::LossFunction* loss =
        o.huber_px > 0 ? new ceres::HuberLoss(o.huber_px / o.sigma_px) : nullptr;
    problem.AddResidualBlock(cost, loss, params);
  }
  const ceres::Solver::Options so = detail::dense_fit_options(o.max_iterations);
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  if (!summary.IsSolutionUsable())
    return fail(ErrorCode::kNotConverged, "calibration fit failed: " + summary.message);
  return {};
}

}  // namespace

const char* to_string(DesignVerdict v) {
  switch (v) {
    case DesignVerdict::kOk:
      return "ok";
    case DesignVerdict::kWarning:
      return "warning";
    case DesignVerdict::kInsufficient:
      return "insufficient";
  }
  return "?";
}

Result<UnitCalibration> calibrate_lcoef4(const Sensor& nominal, std::size_t unit,
                                         const std::vector<CalibrationPoint>& points,
                                         const CalibrationOptions& o) {
  auto obs = observations_of(points, unit, 4);
  if (!obs) return fail(obs.error());
  const Lcoef4Projection proj{nominal_f_mm(nominal.units.at(unit))};
  // y = [X Y Z 1] L / (1 - Z/f): linear in L, so this is the image-residual fit.
  const auto n = static_cast<Eigen::Index>(obs->size());
  Eigen::MatrixXd A(n, 4);
  Eigen::VectorXd b(n);
  for (Eigen::Index k = 0; k < n; ++k) {
    const Vec3& p = (*obs)[static_cast<std::size_t>(k)].p;
    A.row(k) << p.x(), p.y(), p.z(), 1.0;
    A.row(k) /= 1.0 - p.z() / proj.f_mm;
    b(k) = (*obs)[static_cast<std::size_t>(k)].y_mm;
  }
  const Eigen::VectorXd L = solve_scaled(A, b, o.rank_tolerance);
  const Lcoef4 m{{L(0), L(1), L(2), L(3)}, proj.f_mm};
  const Analysis a = analyse_fit(proj, m.L.data(), *obs, sigma_mm_of(nominal, o), o.rank_tolerance);
  UnitCalibration u = make_result(UnitModel::from_lcoef4(m), a, m.L.data(), kLcoef4Info,
                                  nominal.ccd, static_cast<int>(n));
  u.parameters.push_back({"f_mm", proj.f_mm, 0.0, "mm"});  // known, not fitted
  return u;
}

Result<UnitCalibration> calibrate_dlt7(const Sensor& nominal, std::size_t unit,
                                       const std::vector<CalibrationPoint>& points,
                                       const CalibrationOptions& o) {
  auto obs = observations_of(points, unit, 7);
  if (!obs) return fail(obs.error());
  // Linear DLT: y = [X Y Z 1] L1..4 - y [X Y Z] L5..7.
  const auto n = static_cast<Eigen::Index>(obs->size());
  Eigen::MatrixXd A(n, 7);
  Eigen::VectorXd b(n);
  for (Eigen::Index k = 0; k < n; ++k) {
    const auto& ob = (*obs)[static_cast<std::size_t>(k)];
    const Vec3& p = ob.p;
    A.row(k) << p.x(), p.y(), p.z(), 1.0, -ob.y_mm * p.x(), -ob.y_mm * p.y(), -ob.y_mm * p.z();
    b(k) = ob.y_mm;
  }
  const Eigen::VectorXd L0 = solve_scaled(A, b, o.rank_tolerance);
  Dlt7 m;
  for (int j = 0; j < 7; ++j) m.L[static_cast<std::size_t>(j)] = L0(j);
  const Dlt7Projection proj;
  const double sigma_mm = sigma_mm_of(nominal, o);
  if (auto r = refine(proj, m.L.data(), *obs, sigma_mm, o); !r) return fail(r.error());
  const Analysis a = analyse_fit(proj, m.L.data(), *obs, sigma_mm, o.rank_tolerance);
  return make_result(UnitModel::from_dlt7(m), a, m.L.data(), kDlt7Info, nominal.ccd,
                     static_cast<int>(n));
}

Result<UnitCalibration> calibrate_physical(const Sensor& nominal, std::size_t unit,
                                           const std::vector<CalibrationPoint>& points,
                                           const CalibrationOptions& o) {
  const UnitModel& nom = nominal.units.at(unit);
  if (!nom.physical())
    return fail(ErrorCode::kInvalidArgument,
                sfmt("physical calibration of unit %zu needs a physical nominal unit to start from",
                     unit + 1));
  auto obs = observations_of(points, unit, kPhysicalParamCount);
  if (!obs) return fail(obs.error());
  auto params = to_array(*nom.physical());
  const PhysicalProjection proj;
  const double sigma_mm = sigma_mm_of(nominal, o);
  if (auto r = refine(proj, params.data(), *obs, sigma_mm, o); !r) return fail(r.error());
  const Analysis a = analyse_fit(proj, params.data(), *obs, sigma_mm, o.rank_tolerance);
  return make_result(UnitModel::from_physical(physical_from_array(params)), a, params.data(),
                     kPhysicalInfo, nominal.ccd, static_cast<int>(obs->size()));
}

Eigen::RowVectorXd parameter_gradient(const UnitModel& m, const Vec3& p) {
  switch (m.kind()) {
    case UnitModelKind::kPhysical: {
      const auto a = to_array(*m.physical());
      return gradient(PhysicalProjection{}, a.data(), p, nullptr);
    }
    case UnitModelKind::kLcoef4:
      return gradient(Lcoef4Projection{m.lcoef4()->f_mm}, m.lcoef4()->L.data(), p, nullptr);
    case UnitModelKind::kDlt7:
      return gradient(Dlt7Projection{}, m.linear().L.data(), p, nullptr);
  }
  return {};
}

DesignCheck check_design(const Sensor& sensor, const std::vector<UnitCalibration>& units,
                         const std::vector<CalibrationPoint>& points, const CalibrationOptions& o) {
  DesignCheck d;
  std::vector<std::string> findings;
  for (std::size_t i = 0; i < units.size(); ++i) {
    if (units[i].not_identifiable.empty()) continue;
    std::string names;
    for (const auto& nm : units[i].not_identifiable) names += (names.empty() ? "" : ", ") + nm;
    findings.push_back(sfmt("unit %zu: the points cannot determine %s (a combination is free)",
                            i + 1, names.c_str()));
  }
  for (std::size_t i = 0; i < units.size(); ++i)
    if (units[i].rms_px > o.max_rms_ratio * o.sigma_px)
      findings.push_back(sfmt(
          "unit %zu: residual RMS %.3g px is %.3gx the image noise (%.3g px); the %s model does "
          "not describe the unit",
          i + 1, units[i].rms_px, units[i].rms_px / o.sigma_px, o.sigma_px,
          to_string(units[i].model.kind())));
  double zmin = kInf, zmax = -kInf, zsum = 0;
  int nz = 0;
  for (const auto& pt : points) {
    if (!(pt.p_body_mm.z() > 0)) continue;
    zmin = std::min(zmin, pt.p_body_mm.z());
    zmax = std::max(zmax, pt.p_body_mm.z());
    zsum += pt.p_body_mm.z();
    ++nz;
  }
  d.height_span_mm = nz > 0 ? zmax - zmin : 0.0;
  const double sigma_mm = sigma_mm_of(sensor, o);
  std::vector<Eigen::MatrixXd> covariances;
  for (const auto& u : units) covariances.push_back(u.covariance);
  if (nz > 0) {
    const double zmean = zsum / nz;
    for (double factor : o.probe_height_factors) {
      DesignProbe probe{factor * zmean, 0, 0, 0};
      double cal_sq = 0, noise_sq = 0;
      bool undetermined = false;
      for (const auto& pt : points) {
        if (!(pt.p_body_mm.z() > 0)) continue;
        const Vec3 q = pt.p_body_mm * (probe.height_mm / pt.p_body_mm.z());
        if (!sensor.visible_on_all(q)) continue;
        const Eigen::MatrixXd A = image_jacobian(sensor, q);
        const Mat3 info = A.transpose() * A;
        Eigen::FullPivLU<Mat3> lu(info);
        if (!lu.isInvertible()) continue;
        // A free direction that moves a unit's prediction leaves it undetermined.
        for (std::size_t i = 0; i < units.size(); ++i) {
          const Eigen::RowVectorXd g = parameter_gradient(units[i].model, q);
          const auto& ns = units[i].null_space;
          for (Eigen::Index k = 0; k < ns.cols(); ++k) {
            const Eigen::VectorXd v = ns.col(k);
            if (std::abs(g.dot(v)) > 1e-6 * g.cwiseAbs().dot(v.cwiseAbs())) undetermined = true;
          }
        }
        cal_sq += calibration_point_covariance(sensor, q, covariances).trace();
        noise_sq += sigma_mm * sigma_mm * lu.inverse().trace();
        ++probe.points;
      }
      if (probe.points == 0) continue;
      probe.calibration_std_mm = undetermined ? kInf : std::sqrt(cal_sq / probe.points);
      probe.noise_std_mm = std::sqrt(noise_sq / probe.points);
      d.worst_ratio = std::max(d.worst_ratio, probe.calibration_std_mm / probe.noise_std_mm);
      d.probes.push_back(probe);
    }
  }
  if (d.worst_ratio > o.max_extrapolation_ratio) {
    std::string where;
    for (const auto& p : d.probes)
      where += sfmt("%sZ=%.0f: %s mm (noise alone %.3g mm)", where.empty() ? "" : ", ", p.height_mm,
                    std::isfinite(p.calibration_std_mm) ? sfmt("%.3g", p.calibration_std_mm).c_str()
                                                        : "unbounded",
                    p.noise_std_mm);
    findings.push_back(sfmt("calibration points span %.0f mm in height; predicted reconstruction "
                            "std from the calibration "
                            "uncertainty reaches %s that of the image noise: ",
                            d.height_span_mm,
                            std::isfinite(d.worst_ratio) ? sfmt("%.3gx", d.worst_ratio).c_str()
                                                         : "an unbounded multiple of") +
                       where);
  }
  if (d.probes.empty())
    findings.push_back("no probe point is visible on every unit; the design is unchecked");
  for (const auto& f : findings) d.message += (d.message.empty() ? "" : "\n") + f;
  const bool free_params = std::any_of(units.begin(), units.end(), [](const UnitCalibration& u) {
    return !u.not_identifiable.empty();
  });
  d.verdict = free_params        ? DesignVerdict::kInsufficient
              : findings.empty() ? DesignVerdict::kOk
                                 : DesignVerdict::kWarning;
  return d;
}

Result<SensorCalibration> calibrate_sensor(const Sensor& nominal,
                                           const std::vector<CalibrationPoint>& points,
                                           UnitModelKind kind, const CalibrationOptions& o) {
  if (nominal.size() < 3)
    return fail(ErrorCode::kInvalidArgument,
                sfmt("a sensor needs >= 3 units, got %zu", nominal.size()));
  if (!(o.sigma_px > 0))
    return fail(ErrorCode::kInvalidArgument, sfmt("sigma_px must be > 0, got %g", o.sigma_px));
  for (std::size_t k = 0; k < points.size(); ++k)
    if (points[k].y_mm.size() != nominal.size() || !points[k].p_body_mm.allFinite())
      return fail(
          ErrorCode::kInvalidArgument,
          sfmt("calibration point %zu has %zu readings for %zu units (or non-finite coordinates)",
               k + 1, points[k].y_mm.size(), nominal.size()));
  SensorCalibration cal{Sensor{nominal.name, nominal.ccd, {}}, kind, {}, {}, o.sigma_px,
                        static_cast<int>(points.size())};
  for (std::size_t i = 0; i < nominal.size(); ++i) {
    Result<UnitCalibration> u =
        kind == UnitModelKind::kLcoef4 ? calibrate_lcoef4(nominal, i, points, o)
        : kind == UnitModelKind::kDlt7 ? calibrate_dlt7(nominal, i, points, o)
                                       : calibrate_physical(nominal, i, points, o);
    if (!u) return fail(u.error());
    cal.sensor.units.push_back(u->model);
    cal.units.push_back(std::move(*u));
  }
  cal.design = check_design(cal.sensor, cal.units, points, o);
  return cal;
}

}  // namespace ypsrig::solver
