#include "ypsrig/solver/pose.hpp"
#include "readings.hpp"

#include <Eigen/Dense>
#include <cmath>

#include "ypsrig/solver/reconstruction.hpp"

namespace ypsrig::solver {

const char* to_string(PoseStatus s) {
  switch (s) {
    case PoseStatus::kOk:
      return "ok";
    case PoseStatus::kTooFewLeds:
      return "too_few_leds";
    case PoseStatus::kCollinear:
      return "collinear";
    case PoseStatus::kIllConditioned:
      return "ill_conditioned";
    case PoseStatus::kNotConverged:
      return "not_converged";
  }
  return "?";
}

namespace {

using Vec6 = Eigen::Matrix<double, 6, 1>;

using detail::seen;

// Normal equations of the whitened image residuals at (R, t); no heap use.
struct Normal {
  Mat6 H = Mat6::Zero();
  Vec6 g = Vec6::Zero();  // J^T r, r = (measured - predicted) / sigma
  double cost = 0;        // sum r^2, prior included
  double image_sq_mm = 0;
  int readings = 0;
  bool ok = true;  // false when a reading's LED falls behind its lens
};

Normal evaluate(const Sensor& sensor, const std::vector<LedObservation>& leds, const Mat3& R,
                const Vec3& t, double sigma, const std::optional<AttitudePrior>& prior) {
  Normal n;
  const Mat3 Rt = R.transpose();
  const double w = 1.0 / sigma;
  for (const auto& led : leds) {
    const Vec3 p = Rt * (led.p_world_mm - t);
    for (std::size_t i = 0; i < led.y_mm.size() && i < sensor.size(); ++i) {
      if (!seen(led.y_mm[i])) continue;
      Vec3 dy_dp;
      const auto y = sensor.units[i].project_mm(p, &dy_dp);
      if (!y) {
        n.ok = false;
        return n;
      }
      Vec6 row;
      // p = Exp(-omega) R^T (A - t): dp/domega = [p]x, dp/dt = -R^T.
      row.head<3>() = dy_dp.cross(p) * w;
      row.tail<3>() = -(R * dy_dp) * w;
      const double e = *led.y_mm[i] - *y;
      n.H.selfadjointView<Eigen::Lower>().rankUpdate(row);
      n.g += row * (e * w);
      n.cost += e * e * w * w;
      n.image_sq_mm += e * e;
      ++n.readings;
    }
  }
  n.H = n.H.selfadjointView<Eigen::Lower>();
  if (prior) {
    // First-order: d Log(R_prior^T R Exp(omega)) / d omega ~ I near the prior.
    const Vec3 e_rad = rotation_vector(prior->R_world_body.transpose() * R);
    const double wp = 1.0 / prior->sigma_rad;
    n.H.topLeftCorner<3, 3>().diagonal().array() += wp * wp;
    n.g.head<3>() -= e_rad * (wp * wp);
    n.cost += e_rad.squaredNorm() * wp * wp;
  }
  return n;
}

double rms_px_of(const Sensor& sensor, const Normal& n) {
  if (n.readings == 0) return std::nan("");
  return std::sqrt(n.image_sq_mm / n.readings) / sensor.ccd.pitch_mm;
}

int count_leds(const std::vector<LedObservation>& leds, int* readings) {
  int n = 0;
  *readings = 0;
  for (const auto& led : leds) {
    int k = 0;
    for (const auto& y : led.y_mm) k += seen(y) ? 1 : 0;
    *readings += k;
    n += k > 0 ? 1 : 0;
  }
  return n;
}

// Rotation taking the body pair (b1, b2) onto the world pair (w1, w2): b1
// exactly, b2 into the plane of (w1, w2). nullopt when a pair is parallel.
std::optional<Mat3> triad(const Vec3& b1, const Vec3& b2, const Vec3& w1, const Vec3& w2,
                          double min_sine) {
  const Vec3 bc = b1.cross(b2), wc = w1.cross(w2);
  if (bc.norm() < min_sine * b1.norm() * b2.norm() || wc.norm() < min_sine * w1.norm() * w2.norm())
    return std::nullopt;
  Mat3 B, W;
  B.col(0) = b1.normalized();
  B.col(1) = bc.normalized();
  B.col(2) = B.col(0).cross(B.col(1));
  W.col(0) = w1.normalized();
  W.col(1) = wc.normalized();
  W.col(2) = W.col(0).cross(W.col(1));
  return Mat3(W * B.transpose());
}

struct Reconstructed {
  std::vector<Vec3> B, A;
  std::vector<std::size_t> index;  // into leds
};

Reconstructed reconstruct_all(const Sensor& sensor, const std::vector<LedObservation>& leds,
                              double sigma) {
  Reconstructed r;
  ReconstructionOptions ro;
  ro.sigma_y_mm = sigma;
  for (std::size_t k = 0; k < leds.size(); ++k) {
    const auto rec = reconstruct(sensor, leds[k].y_mm, ro);
    if (rec.status != ReconstructionStatus::kOk) continue;
    r.B.push_back(rec.p_body);
    r.A.push_back(leds[k].p_world_mm);
    r.index.push_back(k);
  }
  return r;
}

// Evaluates a closed-form pose against the image readings of the LEDs it used.
PoseResult finish_closed_form(const Sensor& sensor, const std::vector<LedObservation>& leds,
                              const Reconstructed& rec, const Rigid& T, const PoseOptions& opt) {
  std::vector<LedObservation> used;
  for (std::size_t k : rec.index) used.push_back(leds[k]);
  const Normal n = evaluate(sensor, used, T.R, T.t, opt.sigma_y_mm, std::nullopt);
  PoseResult r;
  r.status = PoseStatus::kOk;
  r.T_world_body = T;
  r.n_leds = static_cast<int>(used.size());
  r.n_readings = n.readings;
  r.rms_px = rms_px_of(sensor, n);
  return r;
}

double rms_distance(const std::vector<LedObservation>& leds, const Vec3& t) {
  double s = 0;
  for (const auto& led : leds) s += (led.p_world_mm - t).squaredNorm();
  return leds.empty() ? 1.0 : std::sqrt(s / static_cast<double>(leds.size()));
}

// Condition of H with the rotation block scaled to mm at distance d_mm.
double scaled_condition(const Mat6& H, double d_mm) {
  Vec6 s;
  s << Vec3::Constant(1.0 / d_mm), Vec3::Ones();
  const Mat6 Hs = s.asDiagonal() * H * s.asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Mat6> es(Hs, Eigen::EigenvaluesOnly);
  const Vec6 ev = es.eigenvalues();
  if (!(ev(0) > 0)) return std::numeric_limits<double>::infinity();
  return std::sqrt(ev(5) / ev(0));
}

}  // namespace

PoseReport report_pose(const Rigid& T_world_body) {
  PoseReport r;
  r.xyz_mm = T_world_body.t;
  r.q = canonical_quaternion(T_world_body.R);
  const EulerZyx e = euler_from_rotation(T_world_body.R);
  r.yaw_deg = rad2deg(e.yaw_rad);
  r.pitch_deg = rad2deg(e.pitch_rad);
  r.roll_deg = rad2deg(e.roll_rad);
  return r;
}

std::optional<Rigid> fit_rigid(const std::vector<Vec3>& B, const std::vector<Vec3>& A,
                               double collinear_ratio) {
  if (B.size() < 3 || A.size() != B.size()) return std::nullopt;
  Vec3 cb = Vec3::Zero(), ca = Vec3::Zero();
  for (std::size_t k = 0; k < B.size(); ++k) {
    cb += B[k];
    ca += A[k];
  }
  cb /= static_cast<double>(B.size());
  ca /= static_cast<double>(B.size());
  Mat3 H = Mat3::Zero(), S = Mat3::Zero();
  for (std::size_t k = 0; k < B.size(); ++k) {
    const Vec3 b = B[k] - cb;
    H += b * (A[k] - ca).transpose();
    S += b * b.transpose();
  }
  // Spread of the points: singular values are sqrt of the scatter's eigenvalues.
  const Eigen::SelfAdjointEigenSolver<Mat3> es(S, Eigen::EigenvaluesOnly);
  const Vec3 ev = es.eigenvalues();  // ascending
  if (!(ev(2) > 0) || !(std::sqrt(std::max(ev(1), 0.0) / ev(2)) >= collinear_ratio))
    return std::nullopt;
  const Eigen::JacobiSVD<Mat3> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Mat3 U = svd.matrixU(), V = svd.matrixV();
  Vec3 d = Vec3::Ones();
  d(2) = (V * U.transpose()).determinant() < 0 ? -1.0 : 1.0;
  Rigid T;
  T.R = V * d.asDiagonal() * U.transpose();
  T.t = ca - T.R * cb;
  return T;
}

PoseResult solve_pose_horn(const Sensor& sensor, const std::vector<LedObservation>& leds,
                           const PoseOptions& opt) {
  const Reconstructed rec = reconstruct_all(sensor, leds, opt.sigma_y_mm);
  PoseResult r;
  r.n_leds = static_cast<int>(rec.B.size());
  if (rec.B.size() < 3) return r;
  const auto T = fit_rigid(rec.B, rec.A, opt.collinear_ratio);
  if (!T) {
    r.status = PoseStatus::kCollinear;
    return r;
  }
  return finish_closed_form(sensor, leds, rec, *T, opt);
}

PoseResult solve_pose_paper(const Sensor& sensor, const std::vector<LedObservation>& leds,
                            const PoseOptions& opt) {
  Reconstructed rec = reconstruct_all(sensor, leds, opt.sigma_y_mm);
  PoseResult r;
  r.n_leds = static_cast<int>(rec.B.size());
  if (rec.B.size() < 3) return r;
  // The paper uses three LEDs: P_0 the anchor, n_1 = P_1 - P_0, n_2 = P_2 - P_0.
  rec.B.resize(3);
  rec.A.resize(3);
  rec.index.resize(3);
  const auto R = triad(rec.B[1] - rec.B[0], rec.B[2] - rec.B[0], rec.A[1] - rec.A[0],
                       rec.A[2] - rec.A[0], opt.collinear_ratio);
  if (!R) {
    r.status = PoseStatus::kCollinear;
    return r;
  }
  return finish_closed_form(sensor, leds, rec, Rigid{*R, rec.A[0] - *R * rec.B[0]}, opt);
}

PoseResult solve_pose_direct(const Sensor& sensor, const std::vector<LedObservation>& leds,
                             const PoseOptions& opt) {
  PoseResult r;
  r.n_leds = count_leds(leds, &r.n_readings);
  if (r.n_leds < 2 || r.n_readings < 6) return r;

  Rigid T;
  if (opt.initial_T_world_body) {
    T = *opt.initial_T_world_body;
  } else {
    const Reconstructed rec = reconstruct_all(sensor, leds, opt.sigma_y_mm);
    std::optional<Rigid> guess;
    if (rec.B.size() >= 3) guess = fit_rigid(rec.B, rec.A, opt.collinear_ratio);
    if (!guess && rec.B.size() >= 2) {
      // Two LEDs fix all but the rotation about their baseline: take the body
      // Z axis as close as possible to the prior's (or world up).
      const Vec3 up_world =
          opt.attitude_prior ? Vec3(opt.attitude_prior->R_world_body.col(2)) : Vec3::UnitZ();
      const auto R = triad(rec.B[1] - rec.B[0], Vec3::UnitZ(), rec.A[1] - rec.A[0], up_world, 1e-6);
      if (R) guess = Rigid{*R, 0.5 * (rec.A[0] + rec.A[1] - *R * (rec.B[0] + rec.B[1]))};
    }
    if (!guess) return r;  // kTooFewLeds: no LED pair reconstructs
    T = *guess;
  }

  Normal cur = evaluate(sensor, leds, T.R, T.t, opt.sigma_y_mm, opt.attitude_prior);
  if (!cur.ok) {
    r.T_world_body = T;
    r.status = PoseStatus::kNotConverged;
    return r;
  }
  const double d_mm = rms_distance(leds, T.t);
  double lambda = 0;  // pure Gauss–Newton until a step fails
  bool converged = false;
  int it = 0;
  for (; it < opt.max_iterations && !converged; ++it) {
    Mat6 A = cur.H;
    A.diagonal() *= 1.0 + lambda;
    const Vec6 step = A.ldlt().solve(cur.g);
    if (!step.allFinite()) break;
    const double size = step.head<3>().norm() + step.tail<3>().norm() / 1000.0;
    const Mat3 R_new = T.R * rotation_from_vector(step.head<3>());
    const Vec3 t_new = T.t + step.tail<3>();
    const Normal trial = evaluate(sensor, leds, R_new, t_new, opt.sigma_y_mm, opt.attitude_prior);
    if (trial.ok && trial.cost <= cur.cost) {
      T.R = R_new;
      T.t = t_new;
      cur = trial;
      lambda = lambda > 0 ? std::max(lambda / 10.0, 1e-9) : 0.0;
      converged = size < opt.step_tolerance;
    } else {
      // At the round-off floor a tiny step may not lower the cost: that is convergence.
      converged = size < 1e3 * opt.step_tolerance;
      lambda = lambda > 0 ? lambda * 10.0 : 1e-4;
      if (lambda > 1e8) break;
    }
  }
  // Re-orthonormalise the accumulated rotation.
  T.R = Quat(T.R).normalized().toRotationMatrix();
  r.T_world_body = T;
  r.iterations = it;
  r.rms_px = rms_px_of(sensor, cur);
  r.condition = scaled_condition(cur.H, d_mm);
  if (!(r.condition < opt.max_condition)) {
    r.status = PoseStatus::kIllConditioned;
    return r;
  }
  r.covariance = cur.H.ldlt().solve(Mat6::Identity());
  r.status = converged ? PoseStatus::kOk : PoseStatus::kNotConverged;
  return r;
}

std::optional<Mat6> pose_crb(const Sensor& sensor, const Rigid& T_world_body,
                             const std::vector<Vec3>& leds_world, double sigma_y_mm) {
  std::vector<LedObservation> obs;
  const Rigid T_body_world = T_world_body.inverse();
  for (const Vec3& a : leds_world) {
    LedObservation o{a, {}};
    const Vec3 p = T_body_world.apply(a);
    for (std::size_t i = 0; i < sensor.size(); ++i) o.y_mm.push_back(sensor.reading_mm(i, p));
    obs.push_back(std::move(o));
  }
  const Normal n = evaluate(sensor, obs, T_world_body.R, T_world_body.t, sigma_y_mm, std::nullopt);
  Eigen::FullPivLU<Mat6> lu(n.H);
  if (!n.ok || n.readings < 6 || !lu.isInvertible()) return std::nullopt;
  return Mat6(lu.inverse());
}

Eigen::MatrixXd pose_jacobian(const Sensor& sensor, const Rigid& T_world_body,
                              const std::vector<LedObservation>& leds, double sigma_y_mm) {
  int rows = 0;
  count_leds(leds, &rows);
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(rows, 6);
  const Mat3& R = T_world_body.R;
  Eigen::Index k = 0;
  for (const auto& led : leds) {
    const Vec3 p = R.transpose() * (led.p_world_mm - T_world_body.t);
    for (std::size_t i = 0; i < led.y_mm.size() && i < sensor.size(); ++i) {
      if (!seen(led.y_mm[i])) continue;
      Vec3 g;
      if (sensor.units[i].project_mm(p, &g)) {
        J.block<1, 3>(k, 0) = g.cross(p).transpose() / sigma_y_mm;
        J.block<1, 3>(k, 3) = -(R * g).transpose() / sigma_y_mm;
      }
      ++k;
    }
  }
  return J;
}

}  // namespace ypsrig::solver
