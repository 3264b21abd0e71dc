// Mount/base registration of a stage-carried sensor (robot–world / hand–eye
// calibration, AX = ZB form): X = T_flange_body (mount) and
// Y = T_world_base (base) from poses where the stage's flange pose
// K_i = T_base_flange(q_i) is known and the sensor's pose
// S_i = T_world_body is measured, S_i ≈ Y · K_i · X.
//
// The fit minimises over (X, Y)
//   sum_i |r_i|^2 + w · (L^2 |Log(R_X0^T R_X)|^2 + |t_X - t_X0|^2 + same for Y)
// with r_i = [L · Log(R_Ei), t_Ei], E_i = S_i^-1 · Y · K_i · X: the rotation
// residual in mm at the lever arm L (RegistrationOptions::lever_mm), the
// translation residual in mm. The weak prior (w = prior_weight) pulls the
// combinations the poses cannot see to the nominal X0, Y0 — e.g. X and Y
// shifted together along the axis of a stage that only yaws — without
// biasing the ones they can. Solved by Ceres (Levenberg–Marquardt, automatic
// derivatives) in exponential coordinates about X0, Y0.
//
// Parameterisation of the 12x12 covariance: [X: omega (3), dt (3); Y: omega
// (3), dt (3)], right perturbations R = R_hat · Exp(omega) (rad) and
// t = t_hat + dt (mm), at the solution: s^2 (J^T J + P)^-1, J the residuals'
// Jacobian, P the prior's information, s^2 = sum |r_i|^2 / max(6n - 12, 1).
//
// Verdicts are in RegistrationSummary (Ceres' Solver::Summary shape), never
// thrown. Pure and thread-safe.
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ypsrig/solver/geometry.hpp"

namespace ypsrig::solver {

using Mat12 = Eigen::Matrix<double, 12, 12>;

struct RegistrationOptions {
  // Rotation residuals are scaled to mm at this lever arm (about the LED
  // distance, so a rotation error weighs as the point error it causes).
  double lever_mm = 1000.0;
  // Weight of the prior towards X0, Y0 relative to the residuals.
  double prior_weight = 1e-4;
  int max_iterations = 50;
  // Directions of [X, Y] (scaled: rotation at lever_mm, translation in mm)
  // whose data information is below this fraction of the largest count as
  // unobservable (left to the prior).
  double unobservable_tolerance = 1e-9;
  // Unobservable directions a usable registration may have: rotations about
  // one axis leave the shift of X and Y together along it to the prior, which
  // changes no pose of that kind (Y · K · X is the same).
  int max_unobservable = 1;

  // What is wrong with the options, naming the field and the value; ""
  // when they are valid.
  std::string invalid() const;
};

enum class RegistrationTermination {
  kConverged,      // a Ceres tolerance was met
  kNoConvergence,  // max_iterations reached first
  kFailure,        // numerical failure (non-finite residuals, a singular step)
  kInvalidInput,   // too few poses, mismatched lists, invalid options: not solved
};
const char* to_string(RegistrationTermination t);

struct RegistrationSummary {
  RegistrationTermination termination = RegistrationTermination::kInvalidInput;
  std::string message;  // why it ended, and what makes it unusable
  int iterations = 0;
  // Ceres' cost: 0.5 · (sum |r_i|^2 + prior), mm^2.
  double initial_cost = 0, final_cost = 0;
  int poses = 0;
  int unobservable = 0;          // directions left to the prior (see the options)
  double rotation_span_rad = 0;  // largest rotation between two flange poses K_i
  double rms_position_mm = 0;    // sqrt(mean |t_Ei|^2) at the solution
  double rms_rotation_rad = 0;   // sqrt(mean |Log(R_Ei)|^2) at the solution
  // Converged, at least 3 poses and at most max_unobservable directions
  // left to the prior: X and Y (and the covariance) may be used.
  bool usable = false;
};

struct RegistrationResult {
  Rigid T_flange_body;                               // X, mount (X0 when not solved)
  Rigid T_world_base;                                // Y, base (Y0 when not solved)
  Mat12 covariance = Mat12::Constant(std::nan(""));  // see the header; NaN when not solved
  RegistrationSummary summary;
};

// The largest rotation angle between any two of `poses` (rad, [0, pi]).
double rotation_span_rad(const std::vector<Rigid>& poses);

// X and Y from the flange poses K_i = T_base_flange (nominal kinematics at
// the actual axis positions) and the measured sensor poses S_i =
// T_world_body, starting at (and with the prior at) X0, Y0.
// Precondition-free: mismatched or short lists give kInvalidInput.
RegistrationResult register_mount_base(const std::vector<Rigid>& T_base_flange,
                                       const std::vector<Rigid>& T_world_body,
                                       const Rigid& T_flange_body_0, const Rigid& T_world_base_0,
                                       const RegistrationOptions& options = {});

}  // namespace ypsrig::solver
