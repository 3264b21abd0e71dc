#include <cmath>
#include <random>

#include "ypsrig/solver/calibration.hpp"

namespace ypsrig::solver {

Sensor as_built_sensor(const Sensor& nominal, const AsBuiltErrors& e, unsigned long long seed) {
  std::mt19937_64 rng(seed);
  std::bernoulli_distribution coin(0.5);
  const auto sign = [&] { return coin(rng) ? 1.0 : -1.0; };
  std::vector<PhysicalUnit> units;
  const double u_end = nominal.ccd.half_length_mm();
  for (const auto& m : nominal.units) {
    PhysicalUnit u = m.physical().value();
    u.theta_rad += sign() * deg2rad(e.azimuth_deg);
    u.alpha_rad += sign() * deg2rad(e.tilt_deg);
    u.beta_rad += sign() * deg2rad(e.tilt_deg);
    u.f_mm *= 1.0 + sign() * e.f_relative;
    u.c_mm += sign() * e.offset_mm;
    u.h_mm += sign() * e.offset_mm;
    u.y0_mm += sign() * e.offset_mm;
    u.k3_per_mm2 += sign() * e.distortion_end_mm / (u_end * u_end * u_end);
    units.push_back(u);
  }
  return sensor_from_physical(nominal.name + "-as-built", nominal.ccd, units);
}

std::vector<CalibrationPoint> synthetic_points(const Sensor& truth, const std::vector<Vec3>& p_body,
                                               double sigma_px, unsigned long long seed) {
  std::mt19937_64 rng(seed);
  // Scaled by hand: std::normal_distribution requires a positive deviation,
  // and noise-free points (sigma 0) are a common request.
  std::normal_distribution<double> z(0.0, 1.0);
  const double sigma_mm = sigma_px * truth.ccd.pitch_mm;
  std::vector<CalibrationPoint> out;
  for (const Vec3& p : p_body) {
    CalibrationPoint pt{p, {}};
    for (std::size_t i = 0; i < truth.size(); ++i) {
      auto y = truth.reading_mm(i, p);
      const double n = sigma_mm * z(rng);  // drawn always, so visibility does not shift the stream
      if (y && std::abs(*y + n) <= truth.ccd.usable_half_length_mm()) {
        pt.y_mm.push_back(*y + n);
      } else {
        pt.y_mm.push_back(std::nullopt);
      }
    }
    out.push_back(std::move(pt));
  }
  return out;
}

}  // namespace ypsrig::solver
