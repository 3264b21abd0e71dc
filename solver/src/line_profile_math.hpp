// Closed forms shared by the renderer's smeared path and the peak finder's
// profile fit: cumulatives of box * box * Gaussian kernels.
#pragma once

#include <array>
#include <cmath>
#include <numbers>

namespace ypsrig::solver::detail {

inline constexpr double kInvSqrt2Pi = 0.5 * std::numbers::inv_sqrtpi * std::numbers::sqrt2;

inline double phi_cdf(double t) {
  return 0.5 * std::erfc(-t / std::numbers::sqrt2);
}

// Antiderivative in x of Phi(x / sigma): sigma (t Phi(t) + phi(t)), t = x / sigma.
inline double phi_cdf_antiderivative(double x, double sigma) {
  const double t = x / sigma;
  return sigma * (t * phi_cdf(t) + kInvSqrt2Pi * std::exp(-0.5 * t * t));
}

// G(t) = ((t² + 1) Phi(t) + t phi(t)) / 2, the second antiderivative of Phi.
inline double phi_cdf_2nd_antiderivative(double t) {
  return 0.5 * ((t * t + 1.0) * phi_cdf(t) + t * kInvSqrt2Pi * std::exp(-0.5 * t * t));
}

// Cumulative at x of box(b) * box(l) * N(0, sigma²) (b, l > 0):
//   sigma² / (b l) · sum over the corners c = ±b/2 ± l/2 of ±G((x + c) / sigma).
// G grows like t²/2, so right of the centre the complement is summed instead
// (G(t) + G(-t) = (t² + 1)/2, whose second difference is b l / sigma²): every
// G then has a bounded argument and the sum loses no digits far out.
inline double two_box_cumulative(double x, double b, double l, double sigma) {
  const double hb = 0.5 * b, hl = 0.5 * l;
  const std::array<double, 4> corner{hb + hl, hb - hl, -hb + hl, -hb - hl};
  const std::array<double, 4> sign{1.0, -1.0, -1.0, 1.0};
  const double k = sigma * sigma / (b * l);
  double sum = 0;
  if (x <= 0) {
    for (std::size_t i = 0; i < 4; ++i)
      sum += sign[i] * phi_cdf_2nd_antiderivative((x + corner[i]) / sigma);
    return k * sum;
  }
  for (std::size_t i = 0; i < 4; ++i)
    sum += sign[i] * phi_cdf_2nd_antiderivative(-(x + corner[i]) / sigma);
  return 1.0 - k * sum;
}

// Cumulative of box(b) * box(l) * N(0, sigma²); a box narrower than
// kNarrowBox is dropped (its second moment < 1e-9).
inline constexpr double kNarrowBox = 1e-4;
inline double box_box_gauss_cumulative(double x, double b, double l, double sigma) {
  const bool nb = b < kNarrowBox, nl = l < kNarrowBox;
  if (nb && nl) return phi_cdf(x / sigma);
  if (nb || nl) {
    const double w = nb ? l : b;
    return (phi_cdf_antiderivative(x + 0.5 * w, sigma) -
            phi_cdf_antiderivative(x - 0.5 * w, sigma)) /
           w;
  }
  return two_box_cumulative(x, b, l, sigma);
}

}  // namespace ypsrig::solver::detail
