// Pose of the sensor from LEDs with known world coordinates (SENSOR_MODEL.md,
// "Pose from LEDs").
//
// Three estimators, one result type:
// - solve_pose_direct: maximum likelihood on the image readings. Minimises
//   sum_ik ((y_ik - project_i(R^T (A_k - t))) / sigma)^2 over the 6 pose
//   parameters by Levenberg–Marquardt with the analytic Jacobian. Uses every
//   reading of every LED (an LED seen by only some units still contributes).
//   Reaches the Cramér–Rao bound (pose_crb); its covariance is the inverse
//   information at the solution.
// - solve_pose_horn: reconstructs each LED in the body frame, then the
//   least-squares rigid transform A = R B + t (Horn 1987 / Umeyama 1991
//   without scale). Needs 3 non-collinear LEDs; also the direct method's
//   initial guess.
// - solve_pose_paper: the paper's baseline (Zheng Xue et al. 2020, eqs. 6–11):
//   two body vectors between reconstructed LEDs and their world counterparts
//   give R (TRIAD: the first vector exactly, the plane of both), then
//   t = A_0 - R B_0 from the anchor LED. The paper's helper points M_i only
//   produce such vector pairs (rotation preserves their lengths, eq. 9).
//
// Parameterisation of every 6x6 covariance here: x = [omega (3), dt (3)] with
// R = R_hat * Exp(omega) — omega a BODY-frame rotation vector, rad — and
// t = t_hat + dt — world frame, mm. The attitude error angle is |omega|.
//
// Verdicts are returned in PoseResult::status, never thrown. All functions
// are pure and thread-safe.
#pragma once

#include <optional>
#include <vector>

#include <Eigen/Core>

#include "ypsrig/solver/sensor.hpp"

namespace ypsrig::solver {

using Mat6 = Eigen::Matrix<double, 6, 6>;

// One LED lit at a known world position and what each unit read.
struct LedObservation {
  Vec3 p_world_mm = Vec3::Zero();
  // y_mm[i]: unit i's measured reading (mm, distortion included, as
  // CcdGeometry::y_from_u gives it); nullopt or non-finite when not seen.
  // Precondition: y_mm.size() == sensor.size().
  std::vector<std::optional<double>> y_mm;
};

enum class PoseStatus {
  kOk,
  kTooFewLeds,      // direct: < 2 LEDs seen or < 6 readings; horn/paper: < 3 LEDs reconstructed
  kCollinear,       // horn/paper: the reconstructed LEDs (nearly) lie on one line
  kIllConditioned,  // direct: the information matrix is (nearly) singular, e.g. 2 LEDs
                    // without an attitude prior (rotation about their baseline is unseen)
  kNotConverged,    // direct: the iteration limit was reached before the step tolerance
};
const char* to_string(PoseStatus s);

struct PoseResult {
  PoseStatus status = PoseStatus::kTooFewLeds;
  Rigid T_world_body;  // meaningful when status == kOk (else the last estimate)
  // [omega body rad, dt world mm] (see the header comment). Direct: inverse
  // information, sigma included. Horn/paper: not estimated (NaN).
  Mat6 covariance = Mat6::Constant(std::nan(""));
  double rms_px = std::nan("");  // image residual RMS of all used readings at the result
  int n_leds = 0;                // LEDs that contributed at least one reading
  int n_readings = 0;            // image readings used
  int iterations = 0;            // direct only
  // Direct: 2-norm condition number of the whitened Jacobian with its rotation
  // columns scaled by the RMS LED distance (so both blocks are in mm).
  double condition = std::nan("");
};

// Optional Gaussian prior on the attitude, e.g. from the stage when only two
// LEDs are visible: residual Log(R_prior^T R) / sigma (first-order Jacobian).
struct AttitudePrior {
  Mat3 R_world_body = Mat3::Identity();
  double sigma_rad = 1e-3;
};

struct PoseOptions {
  double sigma_y_mm = 0.0004;  // image noise per reading (0.05 px of a TCD1304)
  int max_iterations = 30;
  // Converged when the step is below this (rad for omega, mm / 1000 mm for dt).
  double step_tolerance = 1e-12;
  // Above this condition number the verdict is kIllConditioned. A well-posed
  // 3-LED pose at 2 m has ~1e2..1e3; an exactly singular one gives >1e10.
  double max_condition = 1e7;
  // Horn/paper: the LED spread's second singular value over its first below
  // this is kCollinear (1e-3 = 1 mm off a line over 1 m).
  double collinear_ratio = 1e-3;
  // Direct: the starting estimate. Without it: Horn (>= 3 LEDs), else the two
  // reconstructed LEDs with the body Z axis along the prior's (or world +Z).
  std::optional<Rigid> initial_T_world_body;
  std::optional<AttitudePrior> attitude_prior;
};

PoseResult solve_pose_direct(const Sensor& sensor, const std::vector<LedObservation>& leds,
                             const PoseOptions& options = {});
PoseResult solve_pose_horn(const Sensor& sensor, const std::vector<LedObservation>& leds,
                           const PoseOptions& options = {});
PoseResult solve_pose_paper(const Sensor& sensor, const std::vector<LedObservation>& leds,
                            const PoseOptions& options = {});

// A pose as the CSV and reports write it (SENSOR_MODEL.md conventions):
// position mm, Hamilton quaternion with w >= 0, Z-Y'-X'' Euler angles in
// degrees with yaw in (-180, 180].
struct PoseReport {
  Vec3 xyz_mm = Vec3::Zero();
  Quat q = Quat::Identity();
  double yaw_deg = 0, pitch_deg = 0, roll_deg = 0;
};
PoseReport report_pose(const Rigid& T_world_body);

// Least-squares rigid transform with A_k ≈ R B_k + t (Horn/Umeyama), nullopt
// for fewer than 3 points or a collinear set (collinear_ratio as above).
std::optional<Rigid> fit_rigid(const std::vector<Vec3>& B, const std::vector<Vec3>& A,
                               double collinear_ratio = 1e-3);

// Cramér–Rao bound on the pose for i.i.d. image noise sigma_y_mm: inverse of
// the information of every reading of every LED visible on a unit
// (Sensor::reading_mm) at the true pose. Parameterisation as above. nullopt
// when the information matrix is singular.
std::optional<Mat6> pose_crb(const Sensor& sensor, const Rigid& T_world_body,
                             const std::vector<Vec3>& leds_world, double sigma_y_mm);

// Whitened image Jacobian (rows d(y_ik)/dx / sigma, x as above) of every
// finite reading in leds at T_world_body; rows of readings behind a lens are
// zero. For tests and for callers building their own information matrix.
Eigen::MatrixXd pose_jacobian(const Sensor& sensor, const Rigid& T_world_body,
                              const std::vector<LedObservation>& leds, double sigma_y_mm);

}  // namespace ypsrig::solver
