// Tracking in motion: a SCAAT extended Kalman filter (Welch & Bishop 1997,
// "SCAAT: Incremental Tracking with Incomplete Information") updated with
// each single flash — one LED read by the units that saw it.
//
// State (nominal): pose T_world_body (SENSOR_MODEL.md: p_W = R p_B + t, mm),
// linear velocity v (world frame, mm/s), angular velocity w (BODY frame,
// rad/s) and, for the constant-acceleration model, acceleration a (world,
// mm/s^2). The attitude is a unit quaternion; its error is the minimal
// 3-vector of pose.hpp (R = R_hat Exp(dtheta), dtheta body rad), so there is
// no Euler singularity anywhere and no constraint inside the filter.
//
// Error state x = [dtheta (3), dt (3), dv (3), dw (3), (da (3))] — the first
// six are pose.hpp's [omega, dt], so a PoseResult covariance seeds P
// directly. Dimension kCvStateDim or kCaStateDim.
//
// Process model between flashes dt apart (dt >= 0):
//   t += v dt (+ a dt^2/2), v += (a dt), R = R Exp(w dt), w constant (a constant).
// Process noise: white noise on the highest derivative of each part,
// spectral densities (TrackerOptions): linear acceleration q_a (mm^2/s^3) for
// constant velocity or linear jerk q_j (mm^2/s^5) for constant acceleration;
// angular acceleration q_w (rad^2/s^3), body frame, always. The discrete Q is
// the exact integral of that noise over dt (Bar-Shalom, "Estimation with
// Applications to Tracking", 6.2).
//
// Measurement of a flash of LED k at A_k (world mm): for each unit i that saw
// it, y_i = project_i(R^T (A_k - t)) (UnitModel::project_mm, distortion
// included) with i.i.d. noise sigma_y_mm. Analytic Jacobians.
//
// Lifecycle: create() (validates everything; no half-built tracker) →
// acquiring (buffers init_flashes flashes, solves one static pose over them
// with solve_pose_direct; on success the filter starts at the window's first
// flash and replays the window) → tracking → lost (too many rejected flashes
// in a row, a gap longer than max_gap_s, or a position sigma above
// max_position_sigma_mm) → acquiring again. Every flash returns a TrackUpdate
// whose status says what happened; nothing is thrown, nothing is dropped
// silently: gated readings and flashes are counted in the TrackerSummary.
//
// Optional SCAAT autocalibration (refine_leds): each LED position carries its
// own 3x3 covariance; during the update of LED k the state is augmented with
// its position error (world mm), updated jointly, and split again (the
// cross-covariance dropped, as in SCAAT).
//
// Thread safety: a ScaatTracker is not shared between threads; distinct
// trackers are independent. The free functions are pure and thread-safe.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ypsrig/solver/pose.hpp"
#include "ypsrig/foundation/result.hpp"
#include "ypsrig/solver/sensor.hpp"

namespace ypsrig::solver {

enum class MotionModel { kConstantVelocity, kConstantAcceleration };
const char* to_string(MotionModel m);

constexpr int kCvStateDim = 12;
constexpr int kCaStateDim = 15;
constexpr int kLedDim = 3;
// Offsets of the error-state blocks.
namespace track_state {
constexpr int kAttitude = 0, kPosition = 3, kVelocity = 6, kAngularVelocity = 9, kAcceleration = 12;
}
// Upper bounds that keep every matrix of an update on the stack.
constexpr int kMaxStateDim = kCaStateDim + kLedDim;
constexpr int kMaxTrackedUnits = 8;

using StateMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor,
                               kMaxStateDim, kMaxStateDim>;
using StateVec = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kMaxStateDim, 1>;

// Nominal state (see the header comment for frames and units). The attitude
// is a unit Hamilton quaternion, renormalised at every composition.
struct TrackState {
  Quat q_world_body = Quat::Identity();  // R_world_body = R(q)
  Vec3 t_world_mm = Vec3::Zero();        // body origin in the world frame
  Vec3 v_world_mm_s = Vec3::Zero();
  Vec3 w_body_rad_s = Vec3::Zero();
  Vec3 a_world_mm_s2 = Vec3::Zero();  // stays zero for kConstantVelocity

  Rigid T_world_body() const { return {q_world_body.toRotationMatrix(), t_world_mm}; }
};

int state_dim(MotionModel m);
// The process model over dt seconds (dt >= 0).
TrackState propagate(const TrackState& x, double dt_s, MotionModel m);
// Its error-state Jacobian F (state_dim x state_dim): x_err(t+dt) ≈ F x_err(t).
StateMat transition_jacobian(const TrackState& x, double dt_s, MotionModel m);
// x ⊞ delta with the error-state layout above (delta.size() == state_dim(m)).
TrackState retract(const TrackState& x, const StateVec& delta, MotionModel m);

// Predicted reading (mm) of the LED at led_world_mm on `unit` at pose T and
// its Jacobian row: d y / d[dtheta (body rad), dt (world mm), dA (world mm)].
// nullopt when the LED is behind the lens.
struct ReadingPrediction {
  double y_mm = 0;
  Eigen::Matrix<double, 1, 9> jacobian = Eigen::Matrix<double, 1, 9>::Zero();
};
std::optional<ReadingPrediction> predict_reading(const UnitModel& unit, const Rigid& T_world_body,
                                                 const Vec3& led_world_mm);

struct TrackerOptions {
  // Constant acceleration by default: on a 150 mm arc at 190 mm/s (240 mm/s^2
  // centripetal) constant velocity stays 1.5-1.7x the static CRB whatever its
  // q_accel, constant acceleration within 1.2x (tests/unit/solver/test_tracking.cpp).
  MotionModel motion = MotionModel::kConstantAcceleration;
  double sigma_y_mm = 0.0004;  // image noise per reading (0.05 px of a TCD1304)
  // Process noise spectral densities (header comment), tuned on the tests'
  // scenarios (190 mm/s, 0.5 rad/s, 200 flashes/s, sigma 0.05 px): larger
  // values follow harder manoeuvres at the price of noise.
  double q_accel_mm2_s3 = 2.0e3;    // kConstantVelocity: 45 mm/s^2 per sqrt(s)
  double q_jerk_mm2_s5 = 1.0e5;     // kConstantAcceleration: 316 mm/s^3 per sqrt(s)
  double q_angular_rad2_s3 = 5e-3;  // angular acceleration: 0.07 rad/s^2 per sqrt(s)
  // Acquisition: flashes in the static window (>= 2; 3+ distinct LEDs needed).
  int init_flashes = 4;
  // Prior sigmas at initialisation. The pose block is the one-shot solve's
  // covariance plus these (the window's motion biases a static solve).
  double init_sigma_position_mm = 50.0;
  double init_sigma_attitude_rad = 0.03;
  double init_sigma_velocity_mm_s = 1000.0;
  double init_sigma_angular_rad_s = 1.0;
  double init_sigma_accel_mm_s2 = 3000.0;  // kConstantAcceleration only
  // Innovation gate: a flash (or, after the joint test failed, a single
  // reading) is rejected when its squared Mahalanobis distance exceeds the
  // chi-square quantile of this probability (degrees of freedom = readings).
  double gate_probability = 0.9999;
  // Flashes in a row that are not kTracking (gated, partly gated, coasting) → lost.
  int max_consecutive_rejected = 10;
  double max_gap_s = 0.25;  // a longer gap between flashes → lost
  double max_position_sigma_mm = 50.0;
  // SCAAT autocalibration of the LED positions.
  bool refine_leds = false;
  double led_sigma_mm = 0.5;  // prior sigma per axis of each surveyed LED position

  bool IsValid(std::string* error) const;
};

enum class TrackStatus {
  kAcquiring,    // collecting the static window; no estimate
  kInit,         // this flash completed the window: filter started (estimate valid)
  kTracking,     // updated with every reading of this flash
  kPartlyGated,  // updated; some readings were rejected by the gate
  kGated,        // every reading rejected: the pose is the prediction
  kCoasting,     // no reading in the flash (or LED behind every lens): prediction
  kLost,         // the filter gave up (summary says why) and is acquiring again
  kBadInput,     // non-finite or decreasing time, unknown LED: flash ignored
};
const char* to_string(TrackStatus s);
// True when TrackUpdate's pose and covariance are meaningful.
bool has_estimate(TrackStatus s);

// One flash: mid-exposure time, the LED (index into the tracker's LEDs) and
// each unit's reading (mm as CcdGeometry::y_from_u gives it; nullopt or
// non-finite = not seen). y_mm.size() must be the sensor's unit count.
struct Flash {
  double t_s = 0;
  std::size_t led = 0;
  std::vector<std::optional<double>> y_mm;
};

// The result of one flash.
struct TrackUpdate {
  TrackStatus status = TrackStatus::kAcquiring;
  double t_s = 0;
  Rigid T_world_body;                                     // after this flash (when has_estimate)
  Mat6 pose_covariance = Mat6::Constant(std::nan(""));    // [dtheta body rad, dt world mm]
  Vec3 sigma_position_mm = Vec3::Constant(std::nan(""));  // sqrt of the dt diagonal
  int readings_used = 0;
  int readings_gated = 0;
  double mahalanobis_sq = std::nan("");  // of the readings used (or of the rejected flash)
  std::string message;                   // why, for kLost / kBadInput / a failed init
};

struct TrackerSummary {
  std::int64_t flashes = 0;
  std::int64_t updates = 0;          // kInit + kTracking + kPartlyGated
  std::int64_t gated_flashes = 0;    // kGated
  std::int64_t gated_readings = 0;   // every rejected reading, in kGated and kPartlyGated
  std::int64_t coasted_flashes = 0;  // kCoasting
  std::int64_t lost = 0;             // times the filter gave up
  std::int64_t bad_input = 0;
  std::int64_t init_failures = 0;  // windows whose static solve failed (slid by one flash)
};

class ScaatTracker final {
 public:
  // Errors (kInvalidArgument): options not IsValid, a sensor with fewer than 3
  // or more than kMaxTrackedUnits units, no LEDs or a non-finite LED position.
  static Result<ScaatTracker> create(Sensor sensor, std::vector<Vec3> leds_world_mm,
                                     const TrackerOptions& options = {});

  // Processes one flash (O(1), no heap use once tracking, except the window).
  TrackUpdate update(const Flash& flash);

  const TrackerSummary& summary() const { return summary_; }
  const TrackerOptions& options() const { return options_; }
  bool tracking() const { return tracking_; }
  // Valid when tracking(): the state at the last flash and its covariance.
  const TrackState& state() const { return x_; }
  const StateMat& covariance() const { return P_; }
  // The LED positions in use (refined when refine_leds) and their sigmas.
  const std::vector<Vec3>& leds_world_mm() const { return leds_; }
  Vec3 led_sigma_mm(std::size_t led) const;

 private:
  ScaatTracker(Sensor sensor, std::vector<Vec3> leds, const TrackerOptions& options);
  TrackUpdate acquire(const Flash& flash);
  void predict(double dt_s);
  // Kalman update with the flash's readings; fills u's status and counts it.
  void correct(const Flash& flash, TrackUpdate& u, bool gate);
  void correct_readings(const Flash& flash, TrackUpdate& u, bool gate);
  void fill_estimate(TrackUpdate& u) const;
  TrackUpdate lose(TrackUpdate u, std::string why);

  Sensor sensor_;
  std::vector<Vec3> leds_;
  std::vector<Mat3> led_cov_;
  TrackerOptions options_;
  int n_ = kCvStateDim;
  double gate_[kMaxTrackedUnits + 1] = {};  // chi-square quantile per degrees of freedom
  std::vector<Flash> window_;
  bool tracking_ = false;
  bool have_time_ = false;
  double t_last_ = 0;
  int rejected_in_row_ = 0;
  TrackState x_;
  StateMat P_;
  TrackerSummary summary_;
};

}  // namespace ypsrig::solver
