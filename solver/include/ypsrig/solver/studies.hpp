// The paper's parameter studies (Zheng Xue et al. 2020, section 3.2) as
// callable functions, for reports and for checking a sensor design.
//
// - Fig. 7: reconstruction error of one LED against its height. The paper
//   keeps X, Y = (549, 239) mm, samples Z from 1000 to 8000 mm (230 heights)
//   and rounds the readings to three decimals (of a millimetre: 1 µm).
// - Fig. 8: position error caused by attitude error. The true attitude
//   (yaw, pitch, roll) = (pi/3, pi/4, pi/6) is perturbed by normally
//   distributed errors N(mu, sigma^2) per angle (data 1: mu = 0.01,
//   sigma^2 = 0.02; data 2: sigma^2 = 0.06, rad and rad^2), and the position
//   t = A - R B is solved with the erroneous R.
//
// Frames: the sensor is level at the world origin for Fig. 7 (body = world);
// Fig. 8 works with a body point B and its world image A. mm and rad.
// Pure functions; every random draw comes from the seed in the options.
#pragma once

#include <cstdint>
#include <vector>

#include "ypsrig/solver/reconstruction.hpp"

namespace ypsrig::solver {

struct HeightStudyOptions {
  double led_x_mm = 549, led_y_mm = 239;
  double z_from_mm = 1000, z_to_mm = 8000;
  int samples = 230;           // heights, equally spaced, both ends included
  double rounding_mm = 0.001;  // each reading rounded to this quantum; 0 = exact
  double noise_sigma_mm = 0;   // additive Gaussian image noise before rounding
  int trials = 1;              // Monte Carlo draws per height (useful with noise)
  std::uint64_t seed = 7;
};

struct HeightStudyPoint {
  double z_mm = 0;
  // The readings come from the projection even beyond the CCD's ends (the
  // paper's figure ignores the CCD length); this says whether a real sensor
  // would see the LED on all units.
  bool visible_on_all = false;
  ReconstructionStatus status = ReconstructionStatus::kMissingReading;
  Vec3 error_mm = Vec3::Constant(std::nan(""));      // reconstructed - true, first trial
  Vec3 rms_error_mm = Vec3::Constant(std::nan(""));  // per axis, over the trials
  // Cramér–Rao std per axis for the combined reading noise
  // sqrt(noise_sigma^2 + rounding^2 / 12).
  Vec3 predicted_std_mm = Vec3::Constant(std::nan(""));
};

std::vector<HeightStudyPoint> reconstruction_error_vs_height(
    const Sensor& sensor, const HeightStudyOptions& options = {});

struct AttitudeStudyOptions {
  EulerZyx true_attitude{kPi / 3, kPi / 4, kPi / 6};
  double mean_rad = 0.01;
  double variance_rad2 = 0.02;              // the paper quotes sigma^2
  Vec3 led_body_mm = Vec3(549, 239, 2000);  // B; A = R_true B (t_true = 0)
  int trials = 100;
  std::uint64_t seed = 8;
};

struct AttitudeStudyTrial {
  EulerZyx attitude_error;                // rad, drawn per angle
  Vec3 position_error_mm = Vec3::Zero();  // t_hat - t_true = (R_true - R_hat) B
};

struct AttitudeStudy {
  std::vector<AttitudeStudyTrial> trials;
  Vec3 rms_error_mm = Vec3::Zero();  // per world axis
  double rms_norm_mm = 0, mean_norm_mm = 0, max_norm_mm = 0;
  // First-order prediction sqrt(|J mu|^2 + sigma^2 tr(J^T J)), J = d(R B)/d(angles):
  // good while sigma and mu are small (the paper's sigma ~ 8 deg is not).
  double predicted_rms_norm_mm = 0;
};

AttitudeStudy attitude_error_influence(const AttitudeStudyOptions& options = {});

}  // namespace ypsrig::solver
