// Statistics of static pose errors over a pose set, in the style of ASTM
// E2919 (static performance of pose-measurement systems): the translation
// error |t_solved - t_ref| and the rotation error (angle of
// R_ref^T R_solved), each as mean, standard deviation, max and 95th
// percentile (nearest rank), over the set and per depth band; relative-pose
// errors between consecutive poses (the change of the distance and of the
// rotation angle between two poses, which the base Y does not affect); and
// the repeatability per planned pose (the standard deviation of the solved
// position and attitude over its repeats).
//
// Millimetres and degrees. Pure functions; thread-safe.
#pragma once

#include <cstdint>
#include <vector>

#include "ypsrig/solver/geometry.hpp"

namespace ypsrig::solver {

struct ErrorSummary {
  int n = 0;
  double mean = 0, sd = 0, max = 0, p95 = 0;  // NaN-free; all 0 when n == 0
};

struct MeasuredPose {
  Rigid T_ref{};                // the reference (ground truth from the stage), T_world_body
  Rigid T_solved{};             // the sensor's answer
  std::int64_t plan_index = 0;  // which planned pose (repeats share it)
};

struct DepthBand {
  double z_from_mm = 0, z_to_mm = 0;  // [from, to) of the reference's world z
  ErrorSummary translation_mm{}, rotation_deg{};
};

struct PoseRepeatability {
  std::int64_t plan_index = 0;
  int n = 0;
  double position_sd_mm = 0;   // RMS distance of the solved positions from their mean
  double attitude_sd_deg = 0;  // RMS angle of the solved attitudes from the first one's mean
};

struct PoseErrorStatistics {
  ErrorSummary translation_mm, rotation_deg;
  std::vector<DepthBand> depth_bands;  // bands of band_mm from floor(min z), non-empty only
  ErrorSummary relative_distance_mm, relative_angle_deg;  // consecutive pairs
  std::vector<PoseRepeatability> repeatability;           // plan poses measured >= 2 times
};

ErrorSummary summarize(std::vector<double> values);

// Precondition: band_mm > 0.
PoseErrorStatistics pose_error_statistics(const std::vector<MeasuredPose>& poses,
                                          double band_mm = 50.0);

// The stage's repeatability as a sensor sees it (rig qualification): the
// errors of repeated poses scatter by the stage's repeatability and the
// image noise together, and the solver's covariance accounts for the image
// noise. Per planned pose, over its repeats: the sum of squared deviations of
// the 3-vector errors from their mean (`m2`, unit^2) and the sum over the
// repeats of the image-noise covariance's trace (`noise_trace_sum`, unit^2).
struct RepeatScatter {
  int n = 0;
  double m2 = 0;
  double noise_trace_sum = 0;
};

// Per-axis standard deviations (the unit of the inputs) pooled over the
// poses, with degrees of freedom dof = 3 sum(n - 1): `scatter` the observed
// one, `noise` the image noise's (mean trace / 3), `estimate` the stage's
// sqrt(max(0, scatter^2 - noise^2)), `upper` its one-sided upper confidence
// bound at `confidence` (the chi-square bound of scatter^2, less noise^2):
// what a golden sensor can vouch for. All 0 with dof 0.
struct StageRepeatability {
  int dof = 0;
  double scatter = 0, noise = 0, estimate = 0, upper = 0;
};
// Precondition: 0 < confidence < 1.
StageRepeatability stage_repeatability(const std::vector<RepeatScatter>& poses,
                                       double confidence = 0.95);

}  // namespace ypsrig::solver
