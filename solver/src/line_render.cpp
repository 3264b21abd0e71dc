#include "ypsrig/solver/line_render.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <numbers>
#include <string>

namespace ypsrig::solver {
namespace {

constexpr double kMinIntegrationS = 10e-6;  // TCD1304 minimum (HARDWARE.md)
// Above this mean a Poisson draw is replaced by its Gaussian approximation
// (relative skew error < 3 %, far below anything a peak finder sees).
constexpr double kPoissonGaussianAboveE = 1000.0;

double phi_cdf(double t) {
  return 0.5 * std::erfc(-t / std::numbers::sqrt2);
}

// Antiderivative in x of Phi(x / sigma): sigma (t Phi(t) + phi(t)), t = x / sigma.
double psi(double x, double sigma) {
  const double t = x / sigma;
  const double pdf = std::exp(-0.5 * t * t) * 0.5 * std::numbers::inv_sqrtpi * std::numbers::sqrt2;
  return sigma * (t * phi_cdf(t) + pdf);
}

double image_distance_mm(const UnitModel& unit, const LensOptics& optics) {
  if (optics.image_distance_mm) return *optics.image_distance_mm;
  if (unit.physical()) return unit.physical()->f_mm;
  if (unit.lcoef4()) return unit.lcoef4()->f_mm;
  const double l7 = unit.linear().L[6];
  return l7 < 0 ? -1.0 / l7 : 38.0;
}

// Depth along the optical axis and distance from the lens principal point.
struct Sight {
  double depth_mm, range_mm;
};

std::optional<Sight> sight(const UnitModel& unit, const Vec3& p, double f_mm, double y_mm) {
  if (unit.physical()) {
    const UnitFrame fr = unit_frame(*unit.physical());
    const Vec3 d = p - fr.C;
    const double depth = fr.e_z.dot(d);
    if (!(depth > 0)) return std::nullopt;
    return Sight{depth, d.norm()};
  }
  // Linear models: the dlt7 denominator is -depth / (e_z·C) with e_z·C ~ f;
  // the obliquity is taken in the measuring plane only.
  const auto& L = unit.linear().L;
  const double den = L[4] * p.x() + L[5] * p.y() + L[6] * p.z() + 1.0;
  if (!(den < 0)) return std::nullopt;
  const double depth = -den * f_mm;
  const double tan_a = y_mm / f_mm;
  return Sight{depth, depth * std::sqrt(1.0 + tan_a * tan_a)};
}

Error bad(const std::string& where, const std::string& message) {
  return Error{ErrorCode::kInvalidArgument, message, false, {}, where};
}

}  // namespace

Result<void> validate_render_inputs(const CcdGeometry& ccd, const RenderConditions& c,
                                    const Tcd1304Electronics& e) {
  auto num = [](double v) { return std::to_string(v); };
  if (ccd.effective_pixels < 1 || ccd.leading_elements + ccd.effective_pixels > ccd.raw_elements ||
      ccd.shielded_first < 0 || ccd.shielded_last < ccd.shielded_first ||
      ccd.shielded_last >= ccd.leading_elements)
    return fail(bad("ccd",
                    "raw line layout is inconsistent (effective pixels, leading and "
                    "shielded elements must fit in raw_elements)"));
  if (!(c.integration_s >= kMinIntegrationS))
    return fail(bad("integration_s", "integration time " + num(c.integration_s) +
                                         " s is below the TCD1304 minimum of 10 µs"));
  if (!(c.ambient_e_per_px_per_s >= 0))
    return fail(bad("ambient_e_per_px_per_s",
                    "ambient must be >= 0, got " + num(c.ambient_e_per_px_per_s)));
  if (!(c.optics.psf_sigma_px > 0))
    return fail(bad("psf_sigma_px",
                    "point spread sigma must be > 0 px, got " + num(c.optics.psf_sigma_px)));
  if (!(c.optics.aperture_mm >= 0) || !(c.optics.focus_distance_mm > 0))
    return fail(bad("optics", "aperture must be >= 0 and focus distance > 0"));
  if (c.optics.image_distance_mm && !(*c.optics.image_distance_mm > 0))
    return fail(bad("image_distance_mm", "lens-to-CCD distance must be > 0"));
  if (c.stray && (!(c.stray->fraction >= 0) || !(c.stray->extra_sigma_px >= 0)))
    return fail(bad("stray", "reflection fraction and extra blur must be >= 0"));
  if (e.adc_bits < 8 || e.adc_bits > 16)
    return fail(bad("adc_bits", "ADC bits must be 8..16, got " + std::to_string(e.adc_bits)));
  if (!(e.gain_e_per_adu > 0) || !(e.full_well_e > 0) || !(e.read_noise_e >= 0) ||
      !(e.dark_current_e_per_s >= 0) || !(e.prnu_rms >= 0) || !(e.dsnu_rms >= 0) ||
      !(e.nonlinearity >= 0 && e.nonlinearity < 0.5))
    return fail(bad("electronics",
                    "gain and full well must be > 0; noise, dark current, "
                    "fixed pattern >= 0; non-linearity in [0, 0.5)"));
  if (!(e.dark_level_adu >= 0 && e.dark_level_adu <= e.adc_max()))
    return fail(bad("dark_level_adu", "dark level " + num(e.dark_level_adu) +
                                          " is outside the ADC range 0.." +
                                          std::to_string(e.adc_max())));
  return {};
}

std::optional<LineImage> line_image(const UnitModel& unit, const CcdGeometry& ccd,
                                    const LineEmitter& emitter, const RenderConditions& c) {
  const auto y = unit.project_mm(emitter.p_body_mm);
  if (!y) return std::nullopt;
  const double f = image_distance_mm(unit, c.optics);
  const auto s = sight(unit, emitter.p_body_mm, f, *y);
  if (!s) return std::nullopt;
  const double D = s->depth_mm;
  const double Df = c.optics.focus_distance_mm;
  const double F = f * Df / (f + Df);  // focuses Df at f: F·Df/(Df - F) = f
  LineImage img;
  img.u_px = ccd.u_from_y(*y);
  img.emitter_width_px = emitter.diameter_mm * f / D / ccd.pitch_mm;
  img.blur_px = c.optics.aperture_mm * std::abs(1.0 - f / F + f / D) / ccd.pitch_mm;
  img.psf_sigma_px = c.optics.psf_sigma_px;
  const double cos_obliquity = D / s->range_mm;
  const double r_m = s->range_mm / 1000.0;
  img.electrons = emitter.intensity_e_per_s * c.integration_s * cos_obliquity / (r_m * r_m);
  return img;
}

void add_line_profile_e(const LineImage& img, std::span<double> out) {
  const int n = static_cast<int>(out.size());
  if (!(img.electrons > 0) || n == 0) return;
  const double sigma = img.psf_sigma_px, b = img.blur_px, re = 0.5 * img.emitter_width_px;
  const double reach = re + 0.5 * b + 8.0 * sigma + 1.0;
  const int lo = std::max(0, static_cast<int>(std::floor(img.u_px - reach)));
  const int hi = std::min(n - 1, static_cast<int>(std::ceil(img.u_px + reach)));
  if (lo > hi) return;
  // Gauss–Chebyshev (second kind) nodes for the semi-ellipse, spaced well
  // below the smoothing width so the quadrature ripple is negligible.
  const double smooth = std::sqrt(sigma * sigma + b * b / 12.0);
  const int nodes =
      re > 0 ? std::clamp(static_cast<int>(std::ceil(4.0 * re / smooth)) + 1, 1, 512) : 1;
  double wsum = 0;
  for (int k = 1; k <= nodes; ++k) {
    const double s = std::sin(k * std::numbers::pi / (nodes + 1));
    wsum += s * s;
  }
  const bool tiny_blur = b < 1e-4;
  for (int k = 1; k <= nodes; ++k) {
    const double ang = k * std::numbers::pi / (nodes + 1);
    const double w = std::sin(ang) * std::sin(ang) / wsum * img.electrons;
    const double centre = img.u_px + (re > 0 ? re * std::cos(ang) : 0.0);
    // Pixel j spans [j - 0.5, j + 0.5]; F(x) is the kernel's cumulative.
    auto cumulative = [&](double x) {
      if (tiny_blur) return phi_cdf(x / sigma);
      return (psi(x + 0.5 * b, sigma) - psi(x - 0.5 * b, sigma)) / b;
    };
    double prev = cumulative(lo - 0.5 - centre);
    for (int j = lo; j <= hi; ++j) {
      const double next = cumulative(j + 0.5 - centre);
      out[static_cast<std::size_t>(j)] += w * (next - prev);
      prev = next;
    }
  }
}

namespace {

std::vector<double> fixed_pattern(std::uint64_t seed, std::size_t n, double rms) {
  std::vector<double> g(n, 1.0);
  if (rms <= 0) return g;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> z(0.0, 1.0);
  for (auto& v : g) v = std::max(0.0, 1.0 + rms * z(rng));
  return g;
}

}  // namespace

std::vector<double> expected_electrons(const UnitModel& unit, const CcdGeometry& ccd,
                                       std::span<const LineEmitter> emitters,
                                       const RenderConditions& c, const Tcd1304Electronics& e) {
  const auto n = static_cast<std::size_t>(ccd.effective_pixels);
  std::vector<double> light(n, c.ambient_e_per_px_per_s * c.integration_s);
  for (const auto& em : emitters) {
    const auto img = line_image(unit, ccd, em, c);
    if (!img) continue;
    add_line_profile_e(*img, light);
    if (c.stray && c.stray->fraction > 0) {
      LineImage ghost = *img;
      ghost.u_px += c.stray->shift_px;
      ghost.electrons *= c.stray->fraction;
      ghost.psf_sigma_px = std::hypot(img->psf_sigma_px, c.stray->extra_sigma_px);
      add_line_profile_e(ghost, light);
    }
  }
  // PRNU and DSNU come from distinct streams of the chip's seed.
  const auto prnu = fixed_pattern(e.fixed_pattern_seed, n, e.prnu_rms);
  const auto dsnu = fixed_pattern(~e.fixed_pattern_seed, n, e.dsnu_rms);
  const double dark = e.dark_current_e_per_s * c.integration_s;
  for (std::size_t j = 0; j < n; ++j) light[j] = light[j] * prnu[j] + dark * dsnu[j];
  return light;
}

double pixel_variance_e2(double mean_e, const Tcd1304Electronics& e) {
  return std::max(0.0, mean_e) + e.read_noise_e * e.read_noise_e +
         e.gain_e_per_adu * e.gain_e_per_adu / 12.0;
}

void render_raw_line_from_expected(std::span<const double> expected_e, const CcdGeometry& ccd,
                                   const RenderConditions& c, const Tcd1304Electronics& e,
                                   std::mt19937_64& rng, std::span<std::uint16_t> raw) {
  if (const auto ok = validate_render_inputs(ccd, c, e); !ok) {
    std::cerr << "render_raw_line: " << ok.error().describe() << "\n";
    std::abort();
  }
  if (expected_e.size() != static_cast<std::size_t>(ccd.effective_pixels) ||
      raw.size() != static_cast<std::size_t>(ccd.raw_elements)) {
    std::cerr << "render_raw_line: buffer sizes do not match the CCD layout\n";
    std::abort();
  }
  std::normal_distribution<double> z(0.0, 1.0);
  const double adc_max = e.adc_max();
  auto charge = [&](double mean) {
    if (mean <= 0) return 0.0;
    if (mean > kPoissonGaussianAboveE) return std::max(0.0, mean + std::sqrt(mean) * z(rng));
    std::poisson_distribution<long> p(mean);
    return static_cast<double>(p(rng));
  };
  auto to_counts = [&](double electrons) {
    electrons = std::min(electrons, e.full_well_e);
    if (e.nonlinearity > 0) electrons *= 1.0 - e.nonlinearity * electrons / e.full_well_e;
    const double read = e.read_noise_e * z(rng);
    const double v = std::round(e.dark_level_adu - (electrons + read) / e.gain_e_per_adu);
    return static_cast<std::uint16_t>(std::clamp(v, 0.0, adc_max));
  };
  const double dark = e.dark_current_e_per_s * c.integration_s;
  for (int i = 0; i < ccd.raw_elements; ++i) {
    double mean = 0;
    const int j = i - ccd.leading_elements;
    if (j >= 0 && j < ccd.effective_pixels)
      mean = expected_e[static_cast<std::size_t>(j)];
    else if (i >= ccd.shielded_first && i <= ccd.shielded_last)
      mean = dark;
    raw[static_cast<std::size_t>(i)] = to_counts(charge(mean));
  }
}

std::vector<std::uint16_t> render_raw_line(const UnitModel& unit, const CcdGeometry& ccd,
                                           std::span<const LineEmitter> emitters,
                                           const RenderConditions& c, const Tcd1304Electronics& e,
                                           std::mt19937_64& rng) {
  const auto expected = expected_electrons(unit, ccd, emitters, c, e);
  std::vector<std::uint16_t> raw(static_cast<std::size_t>(ccd.raw_elements));
  render_raw_line_from_expected(expected, ccd, c, e, rng, raw);
  return raw;
}

}  // namespace ypsrig::solver
