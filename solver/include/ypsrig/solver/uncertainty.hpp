// Measurement uncertainty of pose errors (GUM, first order) and the
// statistics that reduce them (README "Uncertainty and decision rules").
//
// The measurand of one pose is the error of the sensor's answer against the
// true pose: position error e_t = t_solved - t_true (world, mm) and attitude
// error e_w = Log(R_true^T R_solved) (body, rad). The rig measures it against
// its reference T_ref = Y · K(q) · X, so every error of the reference (stage,
// mount X, base Y) and of what the solve is given (image noise, the LED
// survey, the calibration) is an error of the measured value. Each source
// contributes a 6x6 covariance in the pose parameterisation of pose.hpp,
// x = [omega body rad, dt world mm]; sources are independent and add.
//
// Expanded uncertainty of a LENGTH (|e_t| mm, |e_w| rad): U is the radius
// that holds 95 % of the error vector's distribution N(0, Sigma) (3-D:
// ~2.8 sigma for an isotropic Sigma; 1-D: 1.96 sigma), from the eigenvalues of
// Sigma (Satterthwaite's scaled chi-square, Wilson–Hilferty quantile). The
// standard uncertainty is u = U / k with k = 2, so records state k = 2 and
// 95 %; a source's budget line is u scaled by its share of trace(Sigma), so
// the budget lines combine in quadrature to u exactly.
//
// Pure functions and value types; thread-safe.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ypsrig/solver/pose.hpp"

namespace ypsrig::solver {

inline constexpr double kCoverageFactor = 2.0;
inline constexpr double kCoverageProbability = 0.95;

// One source's covariance of the pose error.
struct PoseErrorContribution {
  std::string source{};  // "image_noise", "stage", "registration", "led_survey", ...
  Mat6 covariance = Mat6::Zero();
  // True when the source has the same error at every pose of a run (the
  // registration, the LED survey, the calibration, a temperature offset);
  // false when it is drawn anew per pose (image noise, stage positioning).
  bool systematic = false;
};

struct BudgetLine {
  std::string source{};
  double standard = 0;  // in the length's unit
  bool systematic = false;
};

struct LengthUncertainty {
  double standard = 0;  // U / k
  double expanded = 0;  // U, 95 % coverage radius
  double coverage_factor = kCoverageFactor;
  std::vector<BudgetLine> budget{};
};

// One source's covariance of a 3-D error vector (e.g. a reconstructed LED's
// point error in the body frame, mm).
struct VectorErrorContribution {
  std::string source{};
  Mat3 covariance = Mat3::Zero();
  bool systematic = false;
};

// The length's uncertainty from 3-D contributions (see the header comment).
LengthUncertainty length_uncertainty(const std::vector<VectorErrorContribution>& sources);

struct PoseErrorUncertainty {
  LengthUncertainty position_mm{};   // of |t_solved - t_ref|
  LengthUncertainty attitude_rad{};  // of the angle of R_ref^T R_solved
};

// First-order propagation: the covariance of T(p) about T(p0), in the pose
// parameterisation, for parameters p with covariance cov_p; J by central
// differences with step[i] for parameter i (> 0, in p's units).
Mat6 propagate_pose_covariance(const std::function<Rigid(const Eigen::VectorXd&)>& T_of_p,
                               const Eigen::VectorXd& p0, const Eigen::MatrixXd& cov_p,
                               const Eigen::VectorXd& step);

// The covariance of the direct pose solution (solve_pose_direct) caused by
// errors of the LEDs' surveyed world positions, i.i.d. sigma_led_mm per axis
// and LED (sigma_led_mm[k] for leds[k]), at the solution T_world_body:
// dx = -(J^T J)^-1 J^T B dA with J, B the image Jacobians in x and A.
// Zero when the information matrix is singular.
Mat6 led_survey_pose_covariance(const Sensor& sensor, const Rigid& T_world_body,
                                const std::vector<LedObservation>& leds,
                                const std::vector<double>& sigma_led_mm, double sigma_y_mm);

// The same for errors of the units' calibrated parameters: unit_covariance[i]
// is unit i's parameter covariance in internal units and the fit's order
// (UnitCalibration::covariance, calibration.hpp's parameter_gradient); an
// empty matrix, or a missing entry, adds nothing for that unit. Units are
// fitted independently, so their errors are uncorrelated:
// dx = -(J^T J)^-1 J^T D_i dp_i with D_i = dy_pred/dp_i / sigma_y_mm.
// Zero when the information matrix is singular. Precondition: each non-empty
// matrix is square with as many rows as its unit's model has parameters.
Mat6 calibration_pose_covariance(const Sensor& sensor, const Rigid& T_world_body,
                                 const std::vector<LedObservation>& leds,
                                 const std::vector<Eigen::MatrixXd>& unit_covariance,
                                 double sigma_y_mm);

// The covariance (mm^2, body frame) of a point reconstructed from the units
// that see p_body (reconstruction.hpp) caused by the same parameter errors:
// dp_body = (A^T A)^-1 A^T dy with A = image_jacobian and dy_i the reading
// error of unit i, var(dy_i) = g_i C_i g_i^T. Zero when A^T A is singular.
Mat3 calibration_point_covariance(const Sensor& sensor, const Vec3& p_body,
                                  const std::vector<Eigen::MatrixXd>& unit_covariance);

// Radius r with P(|e| <= r) = p for e ~ N(0, cov) (see the header comment).
// 0 for a zero covariance. Precondition: cov symmetric positive semi-definite.
double coverage_radius(const Mat3& cov, double p = kCoverageProbability);

// Both lengths' uncertainties from the contributions.
PoseErrorUncertainty pose_error_uncertainty(const std::vector<PoseErrorContribution>& sources);

// The uncertainty of a statistic over many samples, each with its budget
// (the same sources in the same order for every sample). First order:
// - max, min, p95: the statistic is one sample, so it has that sample's
//   budget (max, min: the sample that is the statistic; p95: the RMS budget
//   of the samples, since the sample at that rank is not kept — bounded memory);
// - mean: a systematic source's standard is the mean of the samples' (fully
//   correlated), a random one's sqrt(sum u^2) / n (independent);
// - rms: the same with weights v_i / (n · rms) (d rms / d v_i).
// The combined standard is the quadrature of the budget, U = k · u with k = 2.
// Bounded memory (per source: a handful of sums). Thread-compatible.
class StatisticUncertainty {
 public:
  void add(double value, const LengthUncertainty& u);
  // stat: "max", "min", "mean", "rms", "p95"; nullopt for no samples or a
  // statistic without uncertainty ("count").
  std::optional<LengthUncertainty> of(const std::string& stat) const;
  std::size_t count() const { return n_; }

 private:
  struct Source {
    std::string name{};
    bool systematic = false;
    double sum_u = 0, sum_u2 = 0;     // for mean
    double sum_vu = 0, sum_v2u2 = 0;  // for rms
  };
  std::vector<Source> sources_;
  std::size_t n_ = 0;
  double sum_v2_ = 0;
  double max_v_ = -1e300, min_v_ = 1e300;
  LengthUncertainty at_max_, at_min_;
};

// Decision rules (README "Decision rules"): ILAC-G8 simple acceptance, or
// ISO 14253-1 guarded acceptance with a guard band w = guard_band · U inside
// each tolerance limit (conformance proven: value inside the acceptance
// limits) and outside it (non-conformance proven: value beyond the tolerance
// limit by more than w); between the two the decision is inconclusive.
enum class DecisionRule { kSimple, kGuarded };
const char* to_string(DecisionRule r);

enum class Decision { kAccept, kReject, kInconclusive };
const char* to_string(Decision d);

struct Tolerance {  // a tolerance interval; an open end is nullopt
  std::optional<double> lower{}, upper{};
};

struct DecisionResult {
  Decision decision = Decision::kReject;
  Tolerance acceptance{};  // the acceptance limits the value was compared with
  // Specific probability that the true value lies outside the tolerance
  // interval given the measured value (JCGM 106, Gaussian with the standard
  // uncertainty); for an accepted value this is the probability of a false
  // accept. 0 with a zero uncertainty for a value inside, 1 outside.
  double pfa = 0;
};

// Precondition: lower <= upper where both exist; guard_band >= 0;
// standard >= 0, expanded >= 0. NaN values are rejected.
DecisionResult decide(DecisionRule rule, double guard_band, const Tolerance& tolerance,
                      double value, double standard, double expanded);

}  // namespace ypsrig::solver
