// Calibration of a sensor's units from points with known body coordinates.
//
// Every unit is fitted on its own: the points fix the unit's pose in the body
// frame absolutely (no gauge freedom). Three model kinds (SENSOR_MODEL.md):
//   lcoef4   — paper eq. 3 with f known (taken from the nominal unit); linear
//              least squares on the image residuals (exact, the denominator
//              1 - Z/f does not depend on L).
//   dlt7     — linear DLT, then Gauss-Newton/LM (Ceres) on the image residuals.
//   physical — Ceres non-linear least squares over the 8 physical parameters
//              (distortion included) from the nominal unit, optional Huber loss.
// Each fit returns its parameters, the image residual RMS (px) and parameter
// uncertainties sigma = s (J^T J)^-1/2 with s = max(sigma option, a posteriori
// residual scale), so an unmodelled effect widens the uncertainties instead of
// hiding behind the nominal noise.
//
// Design check: parameter combinations the points cannot determine (J^T J
// rank-deficient in scaled coordinates) are named, and the parameter
// covariance is propagated to the reconstruction of probe points at heights
// around the calibration heights. Points all at one height leave f and h (or
// L3 and L4) undetermined, and a fit then extrapolates by millimetres to other
// heights: the check warns and quantifies it.
//
// Units: body frame mm; readings y in mm (CalibrationPoint), pixels only in
// reported RMS. Pure functions, thread-safe.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "ypsrig/foundation/result.hpp"
#include "ypsrig/solver/sensor.hpp"

namespace ypsrig::solver {

// One calibration point: body coordinates and each unit's reading (mm, as
// measured, distortion included), nullopt when the unit did not see it.
struct CalibrationPoint {
  Vec3 p_body_mm = Vec3::Zero();
  std::vector<std::optional<double>> y_mm;
};

// A fitted parameter in file units; `name` is the calibration-file key
// (theta_deg, c_mm, ..., L1..L7). sigma is +inf when not identifiable.
struct ParameterEstimate {
  std::string name;
  double value = 0;
  double sigma = 0;
  std::string unit;  // "deg", "mm", "1/mm", "1/mm^2", "1"
};

struct UnitCalibration {
  UnitModel model;
  double rms_px = 0;  // image residual RMS over the points used
  std::vector<ParameterEstimate> parameters;
  int points_used = 0;
  // Names of parameters involved in combinations the points cannot determine.
  std::vector<std::string> not_identifiable;
  // Covariance of the fitted parameters in internal units (rad, mm, ...), in
  // the order of the first covariance.rows() entries of `parameters` (lcoef4's
  // known f_mm is not fitted). Pseudo-inverse: free combinations excluded.
  Eigen::MatrixXd covariance;
  // Columns: parameter directions (internal units) the points do not constrain.
  Eigen::MatrixXd null_space;
};

enum class DesignVerdict { kOk, kWarning, kInsufficient };
const char* to_string(DesignVerdict v);

// Reconstruction uncertainty at one probe height caused by the calibration's
// parameter uncertainty, next to that of the image noise alone.
struct DesignProbe {
  double height_mm = 0;
  double calibration_std_mm =
      0;                    // RMS over probe points of sqrt(trace(cov_p)); inf if undetermined
  double noise_std_mm = 0;  // same for the image noise alone (CRB)
  int points = 0;           // probe points visible on every unit
};

struct DesignCheck {
  DesignVerdict verdict = DesignVerdict::kOk;
  std::string message;  // one line per finding; "" when ok
  std::vector<DesignProbe> probes;
  double worst_ratio = 0;  // max over probes of calibration_std / noise_std
  double height_span_mm = 0;
};

struct CalibrationOptions {
  double sigma_px = 0.05;  // image noise per reading
  double huber_px = 0;     // > 0: Huber loss with this scale (physical, dlt7)
  int max_iterations = 100;
  // Probe heights for the design check: mean calibration height times these.
  std::vector<double> probe_height_factors = {0.8, 0.9, 1.0, 1.1, 1.2};
  // Warn when calibration uncertainty exceeds this multiple of the noise-only
  // reconstruction std at a probe height: the calibration then dominates.
  double max_extrapolation_ratio = 1.0;
  // Warn when a unit's residual RMS exceeds this multiple of sigma_px: the
  // model does not describe the unit (e.g. lcoef4 on a tilted unit).
  double max_rms_ratio = 3.0;
  // Relative eigenvalue of the column-scaled J^T J below which a combination is
  // taken as undetermined (round-off level for double with ~1e2 residuals).
  double rank_tolerance = 1e-12;
};

struct SensorCalibration {
  Sensor sensor;  // same name and ccd as the nominal; units of the fitted kind
  UnitModelKind kind = UnitModelKind::kPhysical;
  std::vector<UnitCalibration> units;
  DesignCheck design;
  double sigma_px = 0.05;
  int points = 0;
};

// Per-kind fits of unit `unit` of `nominal` (its ccd gives the pixel pitch; its
// physical or lcoef4 model gives f for lcoef4 and the start for physical).
// Errors: kInvalidArgument (fewer readings than parameters), kNotConverged.
Result<UnitCalibration> calibrate_lcoef4(const Sensor& nominal, std::size_t unit,
                                         const std::vector<CalibrationPoint>& points,
                                         const CalibrationOptions& options = {});
Result<UnitCalibration> calibrate_dlt7(const Sensor& nominal, std::size_t unit,
                                       const std::vector<CalibrationPoint>& points,
                                       const CalibrationOptions& options = {});
Result<UnitCalibration> calibrate_physical(const Sensor& nominal, std::size_t unit,
                                           const std::vector<CalibrationPoint>& points,
                                           const CalibrationOptions& options = {});

// All units of the nominal sensor (N >= 3), then the design check.
// Errors: kInvalidArgument (points with the wrong number of readings, a unit
// with fewer readings than parameters), kNotConverged from a fit.
Result<SensorCalibration> calibrate_sensor(const Sensor& nominal,
                                           const std::vector<CalibrationPoint>& points,
                                           UnitModelKind kind,
                                           const CalibrationOptions& options = {});

// dy/dparams of unit model m at body point p (1/mm per internal unit): the
// parameters in the order of UnitCalibration::covariance (physical: the 8 of
// PhysicalParam; dlt7: L1..L7; lcoef4: L1..L4, f known), distortion included.
Eigen::RowVectorXd parameter_gradient(const UnitModel& m, const Vec3& p_body);

// The design check alone (calibrate_sensor runs it).
DesignCheck check_design(const Sensor& calibrated, const std::vector<UnitCalibration>& units,
                         const std::vector<CalibrationPoint>& points,
                         const CalibrationOptions& options);

// --- Synthetic data (tests, bench/paper_tables, fixture generation) ---------

// Manufacturing errors of an as-built unit: each unit gets each error with this
// magnitude and a random sign, so every unit is off by the stated amount.
struct AsBuiltErrors {
  double tilt_deg = 0.3;            // alpha and beta
  double azimuth_deg = 0.3;         // theta
  double f_relative = 0.01;         // f *= 1 +- this
  double offset_mm = 0.2;           // c, h and y0
  double distortion_end_mm = 0.01;  // k3 u^3 at the CCD ends
};
// Physical units of `nominal` (must be physical) with errors drawn from `seed`.
Sensor as_built_sensor(const Sensor& nominal, const AsBuiltErrors& errors, unsigned long long seed);
// Readings of `truth` at p_body with i.i.d. Gaussian noise sigma_px (pixels),
// nullopt where a unit does not see the point (also when noise pushes it out).
std::vector<CalibrationPoint> synthetic_points(const Sensor& truth, const std::vector<Vec3>& p_body,
                                               double sigma_px, unsigned long long seed);

}  // namespace ypsrig::solver
