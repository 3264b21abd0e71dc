// Joint re-survey of the ceiling LEDs (rig qualification): the LED world
// positions P_j, the base Y = T_world_base and (optionally) the mount
// X = T_flange_body from the image readings of a calibrated ("golden")
// sensor carried by the stage through known flange poses K_i = T_base_flange.
//
// Model (SENSOR_MODEL.md, "Stage, mount and world"): at pose i the body pose
// is T_world_body = Y · K_i · X, so LED j is at p_body = (Y K_i X)^-1 P_j and
// unit u reads project_u(p_body) (its UnitModel, distortion included). The
// fit minimises over (P, Y, X)
//   sum_iju ((y_iju - project_u(p_body)) / (sigma_px · pitch))^2
//   + sum_j |(P_j - P_j0) / sigma_j|^2          (the survey, per axis)
//   + |Log(R_Y0^T R_Y)| ^2 / sigma_rad^2 + |t_Y - t_Y0|^2 / sigma_mm^2 (same for X).
// The LED priors fix the gauge (moving the world frame with every LED and Y
// changes no reading); the X and Y priors fix what the stage's motion cannot
// see (an X-Y-Z-yaw stage leaves the shift of X and Y together along the yaw
// axis to them). Y's prior weighs on the gauge too (a world shift or tilt
// moves Y): give it a sigma well above Y's expected error, so that the LEDs'
// priors, not Y's nominal, set the world frame. Solved by Ceres
// (Levenberg–Marquardt, automatic derivatives, the LEDs eliminated by a
// Schur complement), Y and X in exponential coordinates about their priors.
//
// Covariance: with the KNOWN noise, not rescaled by the residuals: (J^T J)^-1
// of the whitened residuals (readings and priors) at the solution. The
// summary's chi2_per_dof says whether sigma_px was right; multiply by it for
// the registration convention (a posteriori scale). Parameter order of the
// full matrix: [P_0 (3), ..., P_{n-1} (3), Y: omega (3), dt (3), X: omega (3),
// dt (3)], mm and rad, with right perturbations R = R_hat · Exp(omega) and
// t = t_hat + dt (as registration.hpp).
//
// LEDs seen from fewer than min_poses_per_led poses (or by fewer than 3
// readings) are not re-surveyed: their readings are left out, they keep the
// prior position and covariance, and they are flagged per LED.
//
// Frames: world W (the survey's), base, flange, body B. mm, rad; readings in
// mm on the CCD (as LedObservation::y_mm), residuals reported in pixels.
// Errors: kInvalidArgument for inputs outside the documented domain (the
// message names the field and its value). Numerical verdicts (no convergence,
// a failed evaluation, readings that do not fit) are in LedSurveySummary,
// never thrown. Pure and thread-safe.
#pragma once

#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ypsrig/foundation/result.hpp"
#include "ypsrig/solver/geometry.hpp"
#include "ypsrig/solver/sensor.hpp"

namespace ypsrig::solver {

using Mat6 = Eigen::Matrix<double, 6, 6>;

// One stage pose and what the sensor read there.
struct LedSurveyPose {
  Rigid T_base_flange;  // K_i: the stage's flange pose at its axis positions (known)
  // y_mm[j][u]: unit u's reading of LED j (mm, distortion included, as
  // CcdGeometry::y_from_u gives it); nullopt or NaN when not seen. y_mm.size()
  // is the number of LEDs; y_mm[j] is empty (LED j not lit here) or has one
  // entry per unit.
  std::vector<std::vector<std::optional<double>>> y_mm;
};

// A Gaussian prior on a rigid transform: residual [Log(R0^T R) / sigma_rad,
// (t - t0) / sigma_mm].
struct RigidPrior {
  Rigid nominal;
  double sigma_rad = 0.01;
  double sigma_mm = 5.0;
};

struct LedSurveyPrior {
  std::vector<Vec3> leds_world_mm;  // P_j0: the survey (CMM or drawing), world frame
  std::vector<Vec3> leds_sigma_mm;  // its standard uncertainty per world axis, > 0
  RigidPrior T_world_base;          // Y; also the starting value
  RigidPrior T_flange_body;         // X; the fixed value when the mount is not solved
};

struct LedSurveyOptions {
  double sigma_px = 0.05;   // image noise per reading (pixels)
  bool solve_mount = true;  // false: X is held at its prior's nominal (covariance 0)
  // An LED needs readings from at least this many poses (and 3 readings) to
  // be re-surveyed: one pose's readings triangulate over the sensor's short
  // baseline only.
  int min_poses_per_led = 2;
  int max_iterations = 100;
  // Usable only if the reading RMS is at most this multiple of sigma_px:
  // beyond it the model (sensor, kinematics) does not describe the readings.
  double max_rms_ratio = 3.0;

  // What is wrong with the options, naming the field and the value; "" when
  // they are valid.
  std::string invalid() const;
};

enum class LedSurveyTermination {
  kConverged,      // a Ceres tolerance was met
  kNoConvergence,  // max_iterations reached first
  kFailure,        // numerical failure (non-finite residuals, an LED behind a lens)
};
const char* to_string(LedSurveyTermination t);

struct LedSurveySummary {
  LedSurveyTermination termination = LedSurveyTermination::kFailure;
  std::string message;  // why it ended, and what makes it unusable (LEDs named)
  int iterations = 0;
  // Ceres' cost: 0.5 · the sum of the squared whitened residuals (1).
  double initial_cost = 0, final_cost = 0;
  int poses = 0;
  int readings = 0;         // image readings used
  int leds_resurveyed = 0;  // LEDs fitted from readings
  int leds_kept_prior = 0;  // LEDs left at their prior (see LedSurveyLed::resurveyed)
  double rms_px = 0;        // reading residual RMS at the solution (pixels)
  // Sum of the squared whitened residuals (priors included) over the degrees
  // of freedom, which are the readings used (every parameter has its own
  // prior residual); ~1 when sigma_px and the priors are right.
  double chi2_per_dof = 0;
  // Converged, finite covariance, every LED re-surveyed and rms_px within
  // max_rms_ratio · sigma_px.
  bool usable = false;
};

struct LedSurveyLed {
  Vec3 p_world_mm = Vec3::Zero();  // re-surveyed (the prior when !resurveyed)
  Mat3 covariance = Mat3::Zero();  // mm^2, world axes (see the header)
  bool resurveyed = false;
  int poses_seen = 0;  // poses with at least one reading of this LED
  int readings = 0;
  double rms_px = std::nan("");  // this LED's reading residual RMS (NaN when not re-surveyed)
};

struct LedSurveyResult {
  std::vector<LedSurveyLed> leds;  // in the prior's order
  Rigid T_world_base;              // Y
  Mat6 base_covariance = Mat6::Zero();
  Rigid T_flange_body;  // X (the prior's nominal when not solved)
  Mat6 mount_covariance = Mat6::Zero();
  Eigen::MatrixXd covariance;  // full, 3n + 12, order in the header (X rows 0 if not solved)
  LedSurveySummary summary;
};

// The re-survey from the golden sensor's readings at the given stage poses,
// starting at the prior. Errors: kInvalidArgument (invalid options, no LEDs
// or poses, mismatched sizes, non-finite values, sigmas <= 0, infinite
// readings).
Result<LedSurveyResult> resurvey_leds(const Sensor& golden, const std::vector<LedSurveyPose>& poses,
                                      const LedSurveyPrior& prior,
                                      const LedSurveyOptions& options = {});

// Each LED's standard uncertainty (mm, its largest axis) RELATIVE TO THE
// OTHER re-surveyed LEDs: the covariance of the re-surveyed LEDs with the
// constellation's rigid-body motions projected out (an S-transformation to
// the inner-constraint datum: P C P with P = I - G (G^T G)^-1 G^T, G the six
// rigid motions at the LEDs' positions about their centroid). A later run
// that registers Y absorbs the common error the fit shares among all LEDs
// (the gauge the priors set), so this, not the marginal covariance, is what
// the LEDs add to its poses. LEDs not re-surveyed keep their prior's
// (largest axis). With fewer than 3 re-surveyed LEDs: the marginal ones.
std::vector<double> led_shape_sigma_mm(const LedSurveyResult& r);

}  // namespace ypsrig::solver
