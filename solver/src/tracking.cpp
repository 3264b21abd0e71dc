#include "ypsrig/solver/tracking.hpp"
#include "readings.hpp"

#include <Eigen/Dense>
#include <boost/math/distributions/chi_squared.hpp>
#include <cmath>
#include <sstream>

namespace ypsrig::solver {

namespace {

constexpr int kITheta = track_state::kAttitude, kIPos = track_state::kPosition,
              kIVel = track_state::kVelocity, kIOmega = track_state::kAngularVelocity,
              kIAcc = track_state::kAcceleration;

using ObsMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor,
                             kMaxTrackedUnits, kMaxTrackedUnits>;
using ObsVec = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kMaxTrackedUnits, 1>;
using GainMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, kMaxStateDim,
                              kMaxTrackedUnits>;
using JacMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor,
                             kMaxTrackedUnits, kMaxStateDim>;

// Right Jacobian of SO(3): Exp(phi + d) ≈ Exp(phi) Exp(J_r(phi) d).
Mat3 right_jacobian(const Vec3& phi) {
  const double a = phi.norm();
  const Mat3 K = cross_matrix(phi);
  if (a < 1e-8) return Mat3::Identity() - 0.5 * K;
  return Mat3::Identity() - (1 - std::cos(a)) / (a * a) * K +
         (a - std::sin(a)) / (a * a * a) * K * K;
}

Quat exp_quat(const Vec3& phi) {
  const double a = phi.norm();
  if (a < 1e-300) return Quat::Identity();
  return Quat(Eigen::AngleAxisd(a, phi / a));
}

bool finite_state(const TrackState& x) {
  return x.q_world_body.coeffs().allFinite() && x.t_world_mm.allFinite() &&
         x.v_world_mm_s.allFinite() && x.w_body_rad_s.allFinite() && x.a_world_mm_s2.allFinite();
}

std::string str(double v) {
  std::ostringstream o;
  o.precision(17);
  o << v;
  return o.str();
}

using detail::seen;

}  // namespace

const char* to_string(MotionModel m) {
  switch (m) {
    case MotionModel::kConstantVelocity:
      return "constant_velocity";
    case MotionModel::kConstantAcceleration:
      return "constant_acceleration";
  }
  return "?";
}

const char* to_string(TrackStatus s) {
  switch (s) {
    case TrackStatus::kAcquiring:
      return "acquiring";
    case TrackStatus::kInit:
      return "init";
    case TrackStatus::kTracking:
      return "tracking";
    case TrackStatus::kPartlyGated:
      return "partly_gated";
    case TrackStatus::kGated:
      return "gated";
    case TrackStatus::kCoasting:
      return "coasting";
    case TrackStatus::kLost:
      return "lost";
    case TrackStatus::kBadInput:
      return "bad_input";
  }
  return "?";
}

bool has_estimate(TrackStatus s) {
  return s == TrackStatus::kInit || s == TrackStatus::kTracking || s == TrackStatus::kPartlyGated ||
         s == TrackStatus::kGated || s == TrackStatus::kCoasting;
}

int state_dim(MotionModel m) {
  return m == MotionModel::kConstantAcceleration ? kCaStateDim : kCvStateDim;
}

TrackState propagate(const TrackState& x, double dt, MotionModel m) {
  TrackState y = x;
  const bool ca = m == MotionModel::kConstantAcceleration;
  y.t_world_mm += x.v_world_mm_s * dt + (ca ? Vec3(0.5 * dt * dt * x.a_world_mm_s2) : Vec3::Zero());
  if (ca) y.v_world_mm_s += x.a_world_mm_s2 * dt;
  y.q_world_body = (x.q_world_body * exp_quat(x.w_body_rad_s * dt)).normalized();
  return y;
}

StateMat transition_jacobian(const TrackState& x, double dt, MotionModel m) {
  const int n = state_dim(m);
  StateMat F = StateMat::Identity(n, n);
  const Vec3 phi = x.w_body_rad_s * dt;
  // R' = R Exp(dtheta) Exp((w + dw) dt) = R Exp(phi) Exp(Exp(phi)^T dtheta + J_r(phi) dw dt).
  F.block<3, 3>(kITheta, kITheta) = rotation_from_vector(phi).transpose();
  F.block<3, 3>(kITheta, kIOmega) = right_jacobian(phi) * dt;
  F.block<3, 3>(kIPos, kIVel) = Mat3::Identity() * dt;
  if (m == MotionModel::kConstantAcceleration) {
    F.block<3, 3>(kIPos, kIAcc) = Mat3::Identity() * (0.5 * dt * dt);
    F.block<3, 3>(kIVel, kIAcc) = Mat3::Identity() * dt;
  }
  return F;
}

TrackState retract(const TrackState& x, const StateVec& d, MotionModel m) {
  TrackState y = x;
  y.q_world_body = (x.q_world_body * exp_quat(d.segment<3>(kITheta))).normalized();
  y.t_world_mm += d.segment<3>(kIPos);
  y.v_world_mm_s += d.segment<3>(kIVel);
  y.w_body_rad_s += d.segment<3>(kIOmega);
  if (m == MotionModel::kConstantAcceleration) y.a_world_mm_s2 += d.segment<3>(kIAcc);
  return y;
}

std::optional<ReadingPrediction> predict_reading(const UnitModel& unit, const Rigid& T,
                                                 const Vec3& led_world_mm) {
  const Vec3 p = T.R.transpose() * (led_world_mm - T.t);
  Vec3 dy_dp;
  const auto y = unit.project_mm(p, &dy_dp);
  if (!y) return std::nullopt;
  ReadingPrediction r;
  r.y_mm = *y;
  // p = Exp(-dtheta) R^T (A - t): dp/ddtheta = [p]x, dp/dt = -R^T, dp/dA = R^T.
  const Vec3 world_gradient = T.R * dy_dp;
  r.jacobian.segment<3>(0) = dy_dp.cross(p).transpose();
  r.jacobian.segment<3>(3) = -world_gradient.transpose();
  r.jacobian.segment<3>(6) = world_gradient.transpose();
  return r;
}

bool TrackerOptions::IsValid(std::string* error) const {
  auto bad = [&](const std::string& what) {
    if (error) *error = what;
    return false;
  };
  auto positive = [](double v) { return std::isfinite(v) && v > 0; };
  auto non_negative = [](double v) { return std::isfinite(v) && v >= 0; };
  if (!positive(sigma_y_mm)) return bad("sigma_y_mm must be a finite number > 0");
  if (!non_negative(q_accel_mm2_s3)) return bad("q_accel_mm2_s3 must be finite and >= 0");
  if (!non_negative(q_jerk_mm2_s5)) return bad("q_jerk_mm2_s5 must be finite and >= 0");
  if (!non_negative(q_angular_rad2_s3)) return bad("q_angular_rad2_s3 must be finite and >= 0");
  if (init_flashes < 2 || init_flashes > 1000) return bad("init_flashes must be in [2, 1000]");
  if (!positive(init_sigma_position_mm) || !positive(init_sigma_attitude_rad) ||
      !positive(init_sigma_velocity_mm_s) || !positive(init_sigma_angular_rad_s) ||
      !positive(init_sigma_accel_mm_s2))
    return bad("every init_sigma_* must be a finite number > 0");
  if (!(gate_probability > 0 && gate_probability < 1))
    return bad("gate_probability must be in (0, 1)");
  if (max_consecutive_rejected < 1) return bad("max_consecutive_rejected must be >= 1");
  if (!positive(max_gap_s)) return bad("max_gap_s must be a finite number > 0");
  if (!positive(max_position_sigma_mm)) return bad("max_position_sigma_mm must be finite and > 0");
  if (refine_leds && !positive(led_sigma_mm))
    return bad("led_sigma_mm must be a finite number > 0 with refine_leds");
  return true;
}

Result<ScaatTracker> ScaatTracker::create(Sensor sensor, std::vector<Vec3> leds,
                                          const TrackerOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return fail(ErrorCode::kInvalidArgument, "tracker options: " + why);
  if (sensor.size() < 3 || sensor.size() > static_cast<std::size_t>(kMaxTrackedUnits))
    return fail(ErrorCode::kInvalidArgument, "tracker: a sensor needs 3.." +
                                                 std::to_string(kMaxTrackedUnits) + " units, got " +
                                                 std::to_string(sensor.size()));
  if (leds.empty()) return fail(ErrorCode::kInvalidArgument, "tracker: no LEDs");
  for (std::size_t k = 0; k < leds.size(); ++k)
    if (!leds[k].allFinite())
      return fail(ErrorCode::kInvalidArgument,
                  "tracker: LED " + std::to_string(k) + " has a non-finite position");
  return ScaatTracker(std::move(sensor), std::move(leds), options);
}

ScaatTracker::ScaatTracker(Sensor sensor, std::vector<Vec3> leds, const TrackerOptions& options)
    : sensor_(std::move(sensor)), leds_(std::move(leds)), options_(options) {
  n_ = state_dim(options_.motion);
  const double s2 = options_.led_sigma_mm * options_.led_sigma_mm;
  led_cov_.assign(leds_.size(), Mat3::Identity() * s2);
  for (int dof = 1; dof <= kMaxTrackedUnits; ++dof)
    gate_[dof] = boost::math::quantile(boost::math::chi_squared(dof), options_.gate_probability);
  P_ = StateMat::Zero(n_, n_);
}

Vec3 ScaatTracker::led_sigma_mm(std::size_t led) const {
  if (!options_.refine_leds) return Vec3::Zero();
  return led_cov_.at(led).diagonal().cwiseSqrt();
}

namespace {

// M = F M for the transition_jacobian's F, by blocks (F is identity but for
// four 3x3 blocks): the dense product costs 10x more on the hot path.
void left_multiply_transition(StateMat& M, const Mat3& R_phi_t, const Mat3& J_dt, double dt,
                              bool ca) {
  Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::ColMajor, 3, kMaxStateDim> theta =
      R_phi_t * M.middleRows<3>(kITheta) + J_dt * M.middleRows<3>(kIOmega);
  M.middleRows<3>(kITheta) = theta;
  M.middleRows<3>(kIPos) += dt * M.middleRows<3>(kIVel);
  if (ca) {
    M.middleRows<3>(kIPos) += (0.5 * dt * dt) * M.middleRows<3>(kIAcc);
    M.middleRows<3>(kIVel) += dt * M.middleRows<3>(kIAcc);
  }
}

}  // namespace

void ScaatTracker::predict(double dt) {
  if (dt <= 0) return;
  const bool ca = options_.motion == MotionModel::kConstantAcceleration;
  const Vec3 phi = x_.w_body_rad_s * dt;
  const Mat3 R_phi_t = rotation_from_vector(phi).transpose();
  const Mat3 J_dt = right_jacobian(phi) * dt;
  x_ = propagate(x_, dt, options_.motion);
  // P = F (F P)^T = F P F^T (P symmetric).
  StateMat A = P_;
  left_multiply_transition(A, R_phi_t, J_dt, dt, ca);
  P_ = A.transpose();
  left_multiply_transition(P_, R_phi_t, J_dt, dt, ca);
  // Integrated white noise on the highest derivative (tracking.hpp).
  auto cv_block = [&](int a, int b, double q) {
    P_.block<3, 3>(a, a).diagonal().array() += q * dt * dt * dt / 3;
    P_.block<3, 3>(a, b).diagonal().array() += q * dt * dt / 2;
    P_.block<3, 3>(b, a).diagonal().array() += q * dt * dt / 2;
    P_.block<3, 3>(b, b).diagonal().array() += q * dt;
  };
  cv_block(kITheta, kIOmega, options_.q_angular_rad2_s3);
  if (!ca) {
    cv_block(kIPos, kIVel, options_.q_accel_mm2_s3);
  } else {
    const double q = options_.q_jerk_mm2_s5;
    const double d2 = dt * dt, d3 = d2 * dt, d4 = d3 * dt, d5 = d4 * dt;
    const int idx[3] = {kIPos, kIVel, kIAcc};
    const double c[3][3] = {
        {d5 / 20, d4 / 8, d3 / 6}, {d4 / 8, d3 / 3, d2 / 2}, {d3 / 6, d2 / 2, dt}};
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) P_.block<3, 3>(idx[i], idx[j]).diagonal().array() += q * c[i][j];
  }
}

void ScaatTracker::correct(const Flash& flash, TrackUpdate& u, bool gate) {
  correct_readings(flash, u, gate);
  summary_.gated_readings += u.readings_gated;
  if (u.readings_used > 0) ++summary_.updates;
  if (u.status == TrackStatus::kGated) ++summary_.gated_flashes;
  if (u.status == TrackStatus::kCoasting) ++summary_.coasted_flashes;
}

void ScaatTracker::correct_readings(const Flash& flash, TrackUpdate& u, bool gate) {
  const bool aug = options_.refine_leds;
  const int na = n_ + (aug ? kLedDim : 0);
  const Vec3& A = leds_[flash.led];
  const double var = options_.sigma_y_mm * options_.sigma_y_mm;

  JacMat H(kMaxTrackedUnits, na);
  ObsVec r(kMaxTrackedUnits);
  const Rigid T = x_.T_world_body();
  int m = 0, unpredictable = 0;
  for (std::size_t i = 0; i < sensor_.size(); ++i) {
    if (!seen(flash.y_mm[i])) continue;
    const auto pred = predict_reading(sensor_.units[i], T, A);
    if (!pred) {
      ++unpredictable;  // seen where the estimate puts the LED behind the lens
      continue;
    }
    H.row(m).setZero();
    H.row(m).head<6>() = pred->jacobian.head<6>();
    if (aug) H.row(m).segment<3>(n_) = pred->jacobian.tail<3>();
    r(m) = *flash.y_mm[i] - pred->y_mm;
    ++m;
  }
  u.readings_gated = unpredictable;
  if (m == 0) {
    u.status = unpredictable > 0 ? TrackStatus::kGated : TrackStatus::kCoasting;
    return;
  }
  H.conservativeResize(m, na);
  r.conservativeResize(m);

  StateMat Pa = StateMat::Zero(na, na);
  Pa.topLeftCorner(n_, n_) = P_;
  if (aug) Pa.bottomRightCorner<3, 3>() = led_cov_[flash.led];

  // Only the first six columns (and the LED's) of H are non-zero.
  // Only the pose columns (and the LED's) of H are non-zero.
  auto gain_input = [&](const JacMat& Hm) {
    GainMat G = Pa.leftCols<6>() * Hm.leftCols<6>().transpose();
    if (aug) G.noalias() += Pa.rightCols<3>() * Hm.rightCols<3>().transpose();
    return G;
  };
  auto innovation_cov = [&](const JacMat& Hm, const GainMat& G) {
    ObsMat Sm = Hm.leftCols<6>() * G.topRows<6>();
    if (aug) Sm.noalias() += Hm.rightCols<3>() * G.bottomRows<3>();
    Sm.diagonal().array() += var;
    return Sm;
  };
  GainMat PHt = gain_input(H);
  ObsMat S = innovation_cov(H, PHt);

  auto mahalanobis = [&](const ObsMat& Sm, const ObsVec& rm) {
    return rm.dot(Sm.ldlt().solve(rm));
  };
  double d2 = mahalanobis(S, r);
  if (gate && !(d2 <= gate_[m])) {
    // The joint test failed: keep the readings that pass on their own, if the rest agrees.
    int keep[kMaxTrackedUnits];
    int mk = 0;
    for (int k = 0; k < m; ++k)
      if (r(k) * r(k) <= gate_[1] * S(k, k)) keep[mk++] = k;
    bool accepted = mk > 0 && mk < m;
    if (accepted) {
      JacMat Hk(mk, na);
      ObsVec rk(mk);
      for (int k = 0; k < mk; ++k) {
        Hk.row(k) = H.row(keep[k]);
        rk(k) = r(keep[k]);
      }
      const GainMat PHtk = gain_input(Hk);
      const ObsMat Sk = innovation_cov(Hk, PHtk);
      const double d2k = mahalanobis(Sk, rk);
      accepted = d2k <= gate_[mk];
      if (accepted) {
        u.readings_gated += m - mk;
        H = Hk;
        PHt = PHtk;
        r = rk;
        S = Sk;
        d2 = d2k;
        m = mk;
      }
    }
    if (!accepted) {
      u.readings_gated += m;
      u.mahalanobis_sq = d2;
      u.status = TrackStatus::kGated;
      return;
    }
  }
  const GainMat K = PHt * S.ldlt().solve(ObsMat::Identity(m, m));
  const StateVec dx = K * r;
  // P - K S K^T = P - K (P H^T)^T, symmetrised; its round-off is far below the
  // LEDs' 1e-4 relative image noise (the Joseph form costs three n^3 products).
  StateMat Pn = Pa;
  Pn.noalias() -= K * PHt.transpose();

  x_ = retract(x_, dx.head(n_), options_.motion);
  P_ = 0.5 * (Pn.topLeftCorner(n_, n_) + Pn.topLeftCorner(n_, n_).transpose());
  if (aug) {
    leds_[flash.led] += dx.segment<3>(n_);
    const Mat3 L = Pn.bottomRightCorner<3, 3>();
    led_cov_[flash.led] = 0.5 * (L + L.transpose());
  }
  u.readings_used = m;
  u.mahalanobis_sq = d2;
  u.status = u.readings_gated > 0 ? TrackStatus::kPartlyGated : TrackStatus::kTracking;
}

void ScaatTracker::fill_estimate(TrackUpdate& u) const {
  u.T_world_body = x_.T_world_body();
  u.pose_covariance = P_.topLeftCorner<6, 6>();
  u.sigma_position_mm = P_.block<3, 3>(kIPos, kIPos).diagonal().cwiseMax(0.0).cwiseSqrt();
}

TrackUpdate ScaatTracker::lose(TrackUpdate u, std::string why) {
  tracking_ = false;
  window_.clear();
  rejected_in_row_ = 0;
  ++summary_.lost;
  u.status = TrackStatus::kLost;
  u.message = std::move(why);
  return u;
}

TrackUpdate ScaatTracker::acquire(const Flash& flash) {
  TrackUpdate u;
  u.t_s = flash.t_s;
  window_.push_back(flash);
  u.status = TrackStatus::kAcquiring;
  if (window_.size() < static_cast<std::size_t>(options_.init_flashes)) return u;

  std::vector<LedObservation> obs;
  obs.reserve(window_.size());
  for (const Flash& f : window_) obs.push_back({leds_[f.led], f.y_mm});
  PoseOptions po;
  po.sigma_y_mm = options_.sigma_y_mm;
  const PoseResult pose = solve_pose_direct(sensor_, obs, po);
  if (pose.status != PoseStatus::kOk) {
    ++summary_.init_failures;
    u.message = std::string("static solve over the window: ") + to_string(pose.status);
    window_.erase(window_.begin());
    return u;
  }
  x_ = TrackState{};
  x_.q_world_body = Quat(pose.T_world_body.R).normalized();
  x_.t_world_mm = pose.T_world_body.t;
  P_ = StateMat::Zero(n_, n_);
  P_.topLeftCorner<6, 6>() = pose.covariance;
  auto add_var = [&](int at, double sigma) {
    P_.block<3, 3>(at, at).diagonal().array() += sigma * sigma;
  };
  add_var(kITheta, options_.init_sigma_attitude_rad);
  add_var(kIPos, options_.init_sigma_position_mm);
  add_var(kIVel, options_.init_sigma_velocity_mm_s);
  add_var(kIOmega, options_.init_sigma_angular_rad_s);
  if (options_.motion == MotionModel::kConstantAcceleration)
    add_var(kIAcc, options_.init_sigma_accel_mm_s2);
  tracking_ = true;
  rejected_in_row_ = 0;
  t_last_ = window_.front().t_s;
  for (const Flash& f : window_) {
    predict(f.t_s - t_last_);
    t_last_ = f.t_s;
    TrackUpdate step;
    // Ungated: the static solve of these very readings is the starting point,
    // biased by the window's motion; the gate starts with the next flash.
    correct(f, step, false);
    u.readings_used += step.readings_used;
    u.readings_gated += step.readings_gated;
    u.mahalanobis_sq = step.mahalanobis_sq;
  }
  window_.clear();
  u.status = TrackStatus::kInit;
  fill_estimate(u);
  return u;
}

TrackUpdate ScaatTracker::update(const Flash& flash) {
  ++summary_.flashes;
  TrackUpdate u;
  u.t_s = flash.t_s;
  auto bad = [&](std::string why) {
    ++summary_.bad_input;
    u.status = TrackStatus::kBadInput;
    u.message = std::move(why);
    if (tracking_) fill_estimate(u);
    return u;
  };
  if (!std::isfinite(flash.t_s)) return bad("time " + str(flash.t_s) + " s is not finite");
  if (have_time_ && flash.t_s < t_last_)
    return bad("time " + str(flash.t_s) + " s is before the previous flash's " + str(t_last_) +
               " s");
  if (flash.led >= leds_.size())
    return bad("LED index " + std::to_string(flash.led) + " not below " +
               std::to_string(leds_.size()));
  if (flash.y_mm.size() != sensor_.size())
    return bad(std::to_string(flash.y_mm.size()) + " readings for a sensor of " +
               std::to_string(sensor_.size()) + " units");
  const double half = sensor_.ccd.half_length_mm();
  for (std::size_t i = 0; i < flash.y_mm.size(); ++i)
    if (seen(flash.y_mm[i]) && std::abs(*flash.y_mm[i]) > half)
      return bad("reading of unit " + std::to_string(i + 1) + " (" + str(*flash.y_mm[i]) +
                 " mm) off the CCD (|y| <= " + str(half) + ")");

  const double dt = have_time_ ? flash.t_s - t_last_ : 0.0;
  have_time_ = true;
  if (tracking_ && dt > options_.max_gap_s) {
    TrackUpdate lost = lose(u, "gap of " + str(dt) + " s since the previous flash (max_gap_s " +
                                   str(options_.max_gap_s) + ")");
    window_.push_back(flash);  // the first flash of the next window
    t_last_ = flash.t_s;
    return lost;
  }
  t_last_ = flash.t_s;
  if (!tracking_) return acquire(flash);

  predict(dt);
  correct(flash, u, true);
  // A partly gated flash counts too: one reading of three is no way to stay on track.
  rejected_in_row_ = u.status == TrackStatus::kTracking ? 0 : rejected_in_row_ + 1;
  if (!finite_state(x_) || !P_.allFinite()) return lose(u, "the estimate became non-finite");
  const double worst_sigma = std::sqrt(P_.block<3, 3>(kIPos, kIPos).diagonal().maxCoeff());
  if (!(worst_sigma <= options_.max_position_sigma_mm))
    return lose(u, "position sigma " + str(worst_sigma) + " mm above max_position_sigma_mm " +
                       str(options_.max_position_sigma_mm));
  if (rejected_in_row_ >= options_.max_consecutive_rejected)
    return lose(u, std::to_string(rejected_in_row_) +
                       " flashes in a row with rejected or no readings (max_consecutive_rejected)");
  fill_estimate(u);
  return u;
}

}  // namespace ypsrig::solver
