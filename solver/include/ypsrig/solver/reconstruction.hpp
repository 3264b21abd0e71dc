// Reconstruction of one point (an LED) in the body frame from the readings of
// N >= 3 units, with its covariance from the image noise.
//
// Each reading y_i (mm; undistorted first) constrains the point to the plane
// (L1 - y L5) X + (L2 - y L6) Y + (L3 - y L7) Z = y - L4 of the unit's dlt7.
// Three planes give the exact solution; more are solved by linear least
// squares, then refined by Gauss-Newton on the image residuals, so that the
// result is the maximum-likelihood estimate and the covariance is the
// Cramér–Rao bound sigma^2 (J^T J)^-1 at the solution.
#pragma once

#include <optional>
#include <vector>

#include "ypsrig/solver/sensor.hpp"

namespace ypsrig::solver {

enum class ReconstructionStatus {
  kOk,
  kMissingReading,  // fewer than three units read the point
  kIllConditioned,  // the planes (nearly) share a line: depth or a direction undetermined
  kBehind,          // the solution lies behind a lens (inconsistent readings)
};
const char* to_string(ReconstructionStatus s);

struct Reconstruction {
  ReconstructionStatus status = ReconstructionStatus::kMissingReading;
  Vec3 p_body = Vec3::Constant(std::nan(""));      // mm
  Mat3 covariance = Mat3::Constant(std::nan(""));  // mm^2, from sigma_y
  double condition = std::nan("");                 // 2-norm condition number of the image Jacobian
  double rms_residual_mm = std::nan("");           // image residual RMS, 0 for exactly 3 units
  int units_used = 0;
};

struct ReconstructionOptions {
  double sigma_y_mm = 0.0004;  // image noise per reading (0.05 px of a TCD1304)
  // Above this condition number of the Jacobian the verdict is kIllConditioned.
  // A well-posed Y at 2 m has ~1e2; 1e7 leaves a factor of 1e5 before results are noise.
  double max_condition = 1e7;
  int refine_iterations = 5;
};

// readings_mm[i]: unit i's measured reading (mm), nullopt when not seen.
// Precondition: readings_mm.size() == sensor.size().
Reconstruction reconstruct(const Sensor& sensor,
                           const std::vector<std::optional<double>>& readings_mm,
                           const ReconstructionOptions& options = {});

// Image Jacobian (rows dy_i/dp, 1/1) of the visible units at p_body; rows for
// units that do not see p are zero.
Eigen::MatrixXd image_jacobian(const Sensor& sensor, const Vec3& p_body);
// Cramér–Rao bound on the body-point covariance for i.i.d. image noise sigma_y.
std::optional<Mat3> point_crb(const Sensor& sensor, const Vec3& p_body, double sigma_y_mm);

}  // namespace ypsrig::solver
